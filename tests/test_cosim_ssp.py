"""SSP export: the archive validates against the SSP 1.0 schemas (fmpy's reader) and
running it gives bit-identical results to the TOML scenario."""

import zipfile

import numpy as np
import pytest

from cosim.errors import ScenarioError
from cosim.master import Master
from cosim.scenario import find_scenario, load_scenario
from cosim.ssp import export_ssp, read_ssp
from cosim.system import bind

LOOP = """
name = "ssp_loop"
description = "two gains and a lag, one delayed connection, a slow component"
metrics = ["final_values"]
connections = ["src.y -> g1.u", "g1.y -> lag.u", "lag.y -> g2.u [delay]"]
[experiment]
stop = 0.4
step = "10 ms"
algorithm = "gauss-seidel"
[components.src]
fmu = "@SineSource@"
parameters = { A = "50 %", w = "2 Hz" }
[components.g1]
fmu = "@Gain@"
parameters = { k = -2.5 }
[components.lag]
fmu = "@FirstOrderLag@"
rate = 2
parameters = { T = "30 ms", y0 = 0.25 }
[components.g2]
fmu = "@Gain@"
start = { u = 7.0 }
[record]
variables = ["*.y"]
interval = "20 ms"
[[cases]]
name = "first"
[[cases]]
name = "second"
parameters = { "g1.k" = 4.0 }
"""


def test_w_in_hz_is_refused_for_rad_per_s(write_scenario):
    with pytest.raises(ScenarioError, match="Hz"):
        bind(load_scenario(write_scenario(LOOP)))


@pytest.fixture
def loop_scenario(write_scenario):
    return load_scenario(write_scenario(LOOP.replace('"2 Hz"', '"120 deg/s"')))


@pytest.mark.parametrize("case", ["first", "second"])
def test_ssp_round_trip_is_identical(loop_scenario, tmp_path, case):
    ssp = export_ssp(loop_scenario, tmp_path / "loop.ssp", case=case)
    back = read_ssp(ssp)
    a = Master(bind(loop_scenario, case)).run()
    b = Master(bind(back)).run()
    assert a.ok and b.ok
    assert back.cases[0].name == case and back.components["lag"].rate == 2
    assert [str(c) for c in back.connections][-1] == "lag.y -> g2.u [delay]"
    assert list(a.data.columns) == list(b.data.columns)
    assert np.array_equal(a.data.to_numpy(), b.data.to_numpy())
    assert a.data["g1.y"].abs().max() > 0.1


def test_fmpy_reads_and_validates_the_archive(loop_scenario, tmp_path):
    from fmpy.ssp.ssd import read_ssd
    ssp = export_ssp(loop_scenario, tmp_path / "loop.ssp")
    ssd = read_ssd(str(ssp), validate=True)  # raises on a schema violation
    names = [c.name for c in ssd.system.elements]
    assert names == ["src", "g1", "lag", "g2"]
    conns = {(c.startElement, c.startConnector, c.endElement, c.endConnector)
             for c in ssd.system.connections}
    assert ("lag", "y", "g2", "u") in conns and len(conns) == 3
    g1 = ssd.system.elements[1]
    (pset,) = g1.parameterBindings[0].parameterValues
    assert [(p.name, float(p.value)) for p in pset.parameters] == [("k", -2.5)]
    src = ssd.system.elements[0]
    values = {p.name: float(p.value) for p in src.parameterBindings[0].parameterValues[0].parameters}
    assert values == pytest.approx({"A": 0.5, "w": 2 * np.pi / 3})
    with zipfile.ZipFile(ssp) as zf:
        names = set(zf.namelist())
    assert {"SystemStructure.ssd", "resources/SineSource.fmu", "resources/Gain.fmu",
            "resources/FirstOrderLag.fmu", "resources/g1.ssv"} <= names


def test_open_loop_demo_round_trip(built_fmus, tmp_path):
    sc = load_scenario(find_scenario("open_loop_demo")).with_experiment(stop=0.2)
    paths = {"base": built_fmus["BaseMotion"], "gimbal": built_fmus["SotmGimbal"],
             "beacon": built_fmus["RfBeacon"]}
    for name, spec in sc.components.items():
        spec.fmu = str(paths[name])
    ssp = export_ssp(sc, tmp_path / "demo.ssp", case="moving_base")
    a = Master(bind(sc, "moving_base")).run()
    b = Master(bind(load_scenario(ssp))).run()
    assert np.array_equal(a.data.to_numpy(), b.data.to_numpy())
    assert a.data["gimbal.q_az"].iloc[-1] != a.data["gimbal.q_az"].iloc[0]


def test_not_an_ssp(tmp_path):
    bad = tmp_path / "bad.ssp"
    bad.write_text("not a zip")
    with pytest.raises(ScenarioError, match="not an SSP archive"):
        read_ssp(bad)
