"""Measured loop FRF of the FMUs in co-simulation against the linear prediction.

Stepped sine through the master (Excitation -> NnController.tau_ext, PD part only,
SotmGimbal with fc = 0: the sliding view), 0.1x to 3x crossover, 0.5 N.m. Target:
0.5 dB and 3 deg. The estimator itself is checked on a synthetic signal first.
"""

import numpy as np
import pytest

from analysis.frf import fourier_coefficient, measure_loop_frf
from analysis.loops import analyze_loops


def test_fourier_coefficient_recovers_a_sine_with_offset_and_harmonic():
    rng = np.random.default_rng(3)
    w, h = 7.3, 1e-3
    t = np.arange(0, 10, h)
    x = 0.4 + 1.7 * np.cos(w * t + 0.6) + 0.3 * np.sin(3 * w * t) + 1e-3 * rng.standard_normal(len(t))
    period = 2 * np.pi / w
    X = fourier_coefficient(t, x, w, 1.0, 1.0 + 5 * period)
    assert abs(X) == pytest.approx(1.7, rel=2e-3)
    assert np.angle(X) == pytest.approx(0.6, abs=2e-3)


@pytest.fixture(scope="module")
def fmu_paths(built_fmus, tmp_path_factory):
    paths = dict(built_fmus)
    if "NnController" not in paths:  # not yet in the catalog: build it here
        from fmus.build import build_fmu
        from models.controllers.nn_controller import nn_controller_block
        paths["NnController"] = build_fmu(nn_controller_block(),
                                          tmp_path_factory.mktemp("ctrl"))
    return {k: str(v) for k, v in paths.items()}


@pytest.mark.parametrize("axis", ["el", "az"])
def test_measured_loop_matches_linear(fmu_paths, axis):
    la = analyze_loops()
    loop = la.axes[["az", "cl", "el"].index(axis)]
    wc = loop.margins.crossover_rad_s
    m = measure_loop_frf(axis, omega=(0.1 * wc, 3 * wc, 4), amplitude=0.5, cycles=2,
                         settle=1.5, fmus=fmu_paths)
    cmp = m.compare(loop.L)
    mag, phase = cmp.max_errors()
    assert mag < 0.5 and phase < 3.0, (cmp.mag_err_db, cmp.phase_err_deg)
    # the measurement spans the loop: |L| from well above to well below 1
    Lm = np.abs(m.L.frdata[0, 0, :])
    assert Lm[0] > 5 and Lm[-1] < 0.5
