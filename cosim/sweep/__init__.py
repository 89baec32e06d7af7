"""Monte Carlo sweeps of a scenario on Dask, with pointing-compliance statistics.

``cosim sweep SCENARIO --samples N [--seed S] [--workers K] [--scheduler ADDRESS]
[--out DIR] [--resume] [--case NAME] [--stop-time T]`` draws the uncertain
quantities the scenario's ``[sweep]`` table declares, runs each sample as a Dask
task through the same master as ``cosim run`` and writes ``DIR/samples.parquet``
(a row per sample), ``summary.json`` and PNG plots. As a library call::

    from cosim.sweep import run_sweep
    r = run_sweep("paper_sweep", samples=64, seed=1, workers=2, out="results/sweep")
    r.table, r.summary

The ``[sweep]`` table (every key optional)::

    [sweep]
    seed = 1                  # default --seed
    samples = 200             # default --samples
    case = "nn"               # base case the samples start from (default: the first)
    noise_seeds = ["beacon.seed"]   # default: every Integer parameter called `seed`

    [sweep.start_offset]      # derived: start at radius/direction around the satellite
    radius = { dist = "uniform", low = "0.2 deg", high = "1.0 deg" }
    direction = { dist = "uniform", low = "0 deg", high = "360 deg" }

    [sweep.components]        # FMU swaps
    controller = { dist = "choice", values = ["NnController", "PdStepTrack"] }

    [sweep.parameters]        # "comp.var" = distribution
    "beacon.noise_rms" = { dist = "uniform", low = "0 V", high = "0.05 V" }
    "beacon.sat_az" = { dist = "normal", mean = "0 deg", sd = "0.05 deg", mode = "offset" }
    "gimbal.I3_y" = { dist = "uniform", low = "-10 %", high = "10 %", mode = "scale" }
    "base.roll_frequency" = { dist = "choice", values = [0.5, 0.63, 0.8] }

    [sweep.compliance]        # the defaults
    pointing_limit = "0.2 deg"
    mute_threshold = "0.5 deg"
    mute_within = "100 ms"
    acquire_within = "5 s"
    error = "beacon.pointing_error"
    tx = "controller.tx_enable"

Distributions: ``uniform`` (low, high), ``normal`` (mean, sd), ``choice`` (values,
optional weights). Numbers carry units (``high`` in the unit of ``low``); ``mode``
makes the drawn ``x`` the value (``absolute``), ``nominal + x`` (``offset``) or
``nominal * (1 + x)`` (``scale``), nominal being the base case's value, else the
component table's, else the FMU's start. ``start_offset`` sets ``gimbal.q0_az/q0_el``
and ``controller.ref_az/ref_el`` to ``az = sat_az + r cos(d) / cos(sat_el)``,
``el = sat_el + r sin(d)`` around the *nominal* ``beacon.sat_az/sat_el`` (the
satellite the pointing computer believes in), so an ``offset`` on
``beacon.sat_*`` is the satellite direction error; it assumes a level base at
t = 0 (joint angles = look direction), as the paper scenario does. Explicit
``parameters`` win over the start offset.

Determinism: every value of sample ``i`` comes from
``SeedSequence(seed, spawn_key=(i, crc32(name)))`` (:mod:`~cosim.sweep.sampling`),
including the beacon noise seed, so a seed gives the same samples and results
whatever the number of workers and the order they finish in.

Transmit muting (``tx_enable``): the controllers compute it themselves, from what
the terminal knows, never from the true pointing error
(``models.controllers.common.transmit_enable``)::

    tx_enable = 1  iff  rf >= rf_max - tx_drop                      (beacon within 0.25 V,
                                                                     i.e. 0.5 dB, of its max)
                   and  max_j |q_d,j - q_j| <= tx_tracking_error    (joints track within 0.1 deg)

The sweep compares that decision with the true error ``beacon.pointing_error``
(:mod:`~cosim.sweep.compliance`): every excursion above 0.5 deg and whether
``tx_enable`` was 0 within 100 ms of its start, and the time transmitting above
0.2 deg.

On a real cluster: ``dask scheduler`` on one host, ``dask worker tcp://HOST:8786
--nworkers K --nthreads 1`` on each worker host (same Python environment with this
package installed), then ``cosim sweep SCENARIO --scheduler tcp://HOST:8786``. The
driver builds the FMUs and sends their paths; a worker that does not see those
files (no shared filesystem) builds its own built-ins once (``fmus.build``, needs a
C compiler; or run ``cosim build`` on each host beforehand, or point
``SOTM_COSIM_FMU_DIR`` at a shared folder). FMUs given by path must exist at the
same path on every worker. Results are written by the driver only.

Modules: :mod:`~cosim.sweep.spec` (the table), :mod:`~cosim.sweep.sampling`,
:mod:`~cosim.sweep.runner` (Dask), :mod:`~cosim.sweep.store` (Parquet parts,
resume), :mod:`~cosim.sweep.compliance`, :mod:`~cosim.sweep.stats`,
:mod:`~cosim.sweep.plots`, :mod:`~cosim.sweep.cli`.
"""

from .compliance import Excursion, compliance, excursions, run_metrics
from .runner import SweepResult, make_client, run_sample, run_sweep
from .sampling import Sample, SampleContext, draw
from .spec import Compliance, Distribution, SweepSpec, load_sweep, parse_sweep
from .stats import format_summary, summarize

__all__ = ["run_sweep", "SweepResult", "make_client", "run_sample", "load_sweep",
           "parse_sweep", "SweepSpec", "Distribution", "Compliance", "Sample",
           "SampleContext", "draw", "compliance", "excursions", "Excursion", "run_metrics",
           "summarize", "format_summary"]
