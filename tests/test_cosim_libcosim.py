"""The master in Jacobi mode against libcosim (an independent C++ master) on the same
FMUs, parameters and steps. libcosimpy needs Debian's libtbb12."""

import numpy as np
import pytest

from cosim.libcosim import available, run_libcosim
from cosim.master import Master
from cosim.scenario import find_scenario, load_scenario
from cosim.system import bind

pytestmark = pytest.mark.skipif(available() is not None, reason=str(available()))

CHAIN = """
name = "toys"
connections = ["src.y -> g.u", "g.y -> lag.u", "lag.y -> lag2.u", "lag2.y -> g2.u",
               "g2.y -> lag3.u"]
[experiment]
stop = 0.5
step = "10 ms"
algorithm = "jacobi"
[components.src]
fmu = "@SineSource@"
parameters = { A = 2.0, w = 3.0 }
[components.g]
fmu = "@Gain@"
parameters = { k = 0.5 }
[components.lag]
fmu = "@FirstOrderLag@"
parameters = { T = 0.05, y0 = 0.3 }
[components.lag2]
fmu = "@FirstOrderLag@"
parameters = { T = 0.02 }
[components.g2]
fmu = "@Gain@"
parameters = { k = 3.0 }
[components.lag3]
fmu = "@FirstOrderLag@"
parameters = { T = 0.2, k = -1 }
"""


def compare(system, atol):
    ref, _ = run_libcosim(system)
    r = Master(system).run()
    assert r.ok, r.error
    assert list(ref.columns) == list(r.data.columns)
    np.testing.assert_allclose(r.data["time"], ref["time"], atol=1e-12)
    np.testing.assert_allclose(r.data.drop(columns="time").to_numpy(),
                               ref.drop(columns="time").to_numpy(), rtol=0, atol=atol)
    return r.data


def test_toy_chain_equals_libcosim(write_scenario):
    data = compare(bind(load_scenario(write_scenario(CHAIN))), atol=1e-15)
    assert data["lag3.y"].abs().max() > 0.05  # the signal went all the way through


def test_open_loop_demo_equals_libcosim(built_fmus):
    sc = load_scenario(find_scenario("open_loop_demo")).with_experiment(
        stop=1.0, algorithm="jacobi")
    paths = {"base": built_fmus["BaseMotion"], "gimbal": built_fmus["SotmGimbal"],
             "beacon": built_fmus["RfBeacon"]}
    for case in ("moving_base", "still_base"):
        # the times differ in the last bit (libcosim counts integer nanoseconds),
        # hence a few ulps of an angle
        compare(bind(sc, case, fmu_paths=paths), atol=1e-12)
