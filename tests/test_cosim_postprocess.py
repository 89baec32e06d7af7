"""Scenario ``table`` columns and ``postprocess`` hooks of ``cosim run``."""

import subprocess
import sys

import pytest

import cosim
from cosim.errors import ScenarioError

SCENARIO = """
name = "lag"
metrics = ["final_values"]
table = ["final.lag.y"]
postprocess = [{hooks}]
[experiment]
stop = 0.3
step = 0.1
[components.lag]
fmu = "@FirstOrderLag@"
parameters = {{ T = 0.1, y0 = 2.0 }}
"""


def write_hook(tmp_path):
    (tmp_path / "myhooks.py").write_text(
        "from pathlib import Path\n"
        "def note(out):\n"
        "    p = Path(out) / 'note.txt'\n"
        "    p.write_text('seen ' + ' '.join(sorted(f.name for f in Path(out).iterdir())))\n"
        "    return [p]\n"
        "def broken(out):\n"
        "    raise RuntimeError('boom')\n")


def test_hook_runs_after_results_are_written(tmp_path, write_scenario, monkeypatch):
    write_hook(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    path = write_scenario(SCENARIO.format(hooks='"myhooks:note"'))
    cosim.run_scenario(path, out=tmp_path / "out")
    assert (tmp_path / "out" / "note.txt").read_text() == "seen default.parquet summary.json"


def test_failing_hook_warns_and_keeps_results(tmp_path, write_scenario, monkeypatch, capsys):
    write_hook(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    path = write_scenario(SCENARIO.format(hooks='"myhooks:broken", "myhooks:note"'))
    cosim.run_scenario(path, out=tmp_path / "out")
    assert "postprocess myhooks:broken failed: RuntimeError: boom" in capsys.readouterr().err
    assert (tmp_path / "out" / "note.txt").exists()  # the next hook still ran


def test_unknown_hook_fails_before_any_run(tmp_path, write_scenario):
    path = write_scenario(SCENARIO.format(hooks='"myhooks_nowhere:note"'))
    with pytest.raises(ScenarioError, match="myhooks_nowhere"):
        cosim.run_scenario(path, out=tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_hook_must_name_module_and_function(write_scenario):
    with pytest.raises(ScenarioError, match="module:function"):
        cosim.load_scenario(write_scenario(SCENARIO.format(hooks='"justaname"')))


def test_cli_table_shows_the_scenario_columns(tmp_path, write_scenario):
    path = write_scenario(SCENARIO.format(hooks=""))
    p = subprocess.run([sys.executable, "-m", "cosim.cli", "run", str(path), "--out",
                        str(tmp_path / "o"), "--no-progress"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    head, row = p.stdout.splitlines()[:2]
    assert head.split()[-1] == "final.lag.y"
    # y0 = 2 decays with T = 0.1 for 0.3 s: 2 exp(-3) = 0.09957
    assert row.split()[-1] == "0.09957"
