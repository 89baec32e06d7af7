"""A bound system runs the FMU it checked, even if the file is rebuilt on disk meanwhile."""

import shutil

import numpy as np

from cosim.master import Master
from cosim.scenario import load_scenario
from cosim.system import bind

SCENARIO = """
name = "one_lag"
[experiment]
stop = 0.5
step = 0.1
[components.lag]
fmu = "{path}"
parameters = {{ T = 0.2, y0 = 1.0 }}
"""


def test_fmu_replaced_after_binding_does_not_reach_the_master(tmp_path, built_fmus):
    fmu = tmp_path / "Lag.fmu"
    shutil.copy(built_fmus["FirstOrderLag"], fmu)
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.format(path=fmu.as_posix()))
    system = bind(load_scenario(path))
    # another process "rebuilds" it into something else (another GUID, other variables)
    shutil.copy(built_fmus["Gain"], fmu)
    r = Master(system).run()
    assert r.ok, r.error
    y = r.data["lag.y"].to_numpy()
    np.testing.assert_allclose(y, np.exp(-r.data["time"].to_numpy() / 0.2), rtol=1e-12)
