"""The HTML report: every section, self-contained, numbers equal to the analysis."""

import json
import re

import numpy as np
import pytest

from analysis.loops import analyze_loops
from analysis.report import SECTIONS, build_report, main, scenario_context

JSON_KEYS = {"axis", "J_eff", "b_eff", "Kv", "lambda", "phase_margin_deg", "gain_margin_db",
             "crossover_rad_s", "bandwidth_rad_s", "ms", "frf_max_mag_err_db",
             "frf_max_phase_err_deg"}


@pytest.fixture(scope="module")
def paper_results(tmp_path_factory):
    """Two of the paper's runs, 5 s long, written the way `cosim run` writes them."""
    import cosim
    out = tmp_path_factory.mktemp("results")
    cosim.run_scenario("paper", cases=["nn_q1_still", "nn_q1_moving"], out=out, stop=5.0)
    return out


@pytest.fixture(scope="module")
def report(built_fmus, paper_results, tmp_path_factory):
    fmus = {k: str(v) for k, v in built_fmus.items()}
    if "NnController" not in fmus:
        from fmus.build import build_fmu
        from models.controllers.nn_controller import nn_controller_block
        fmus["NnController"] = str(build_fmu(nn_controller_block(),
                                             tmp_path_factory.mktemp("ctrl")))
    rep = build_report("paper", paper_results, measure=True, frf_points=3, fmus=fmus)
    out = tmp_path_factory.mktemp("report")
    page, js = rep.write(out)
    return page.read_text(), json.loads(js.read_text())


def test_report_has_every_section_and_no_external_reference(report):
    page, _ = report
    for sid, title in SECTIONS:
        assert f'id="{sid}"' in page, sid
    # ':' is not in the base64 alphabet, so this cannot hit inside an image
    assert "http:" not in page and "https:" not in page
    srcs = re.findall(r'src="([^"]*)"', page)
    assert len(srcs) >= 9 and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "<script" not in page and "<link" not in page
    # the measured parts ran: loop FRF per axis and base motion in co-simulation
    assert "max |mag err| [dB]" in page and "extrapolated h -&gt; 0" in page


def test_report_json_matches_the_analysis(report):
    _, js = report
    assert [a["axis"] for a in js["axes"]] == ["az", "cl", "el"]
    ctx = scenario_context("paper")
    la = analyze_loops(ctx.op)
    for row, ax in zip(js["axes"], la.axes):
        assert JSON_KEYS <= set(row)
        assert row["phase_margin_deg"] == pytest.approx(ax.margins.phase_margin_deg, abs=1e-9)
        assert row["J_eff"] == pytest.approx(ax.J_eff, rel=1e-12)
        assert row["gain_margin_db"] is None  # infinite: no phase crossover
        assert row["Kv"] == 20.0 and row["lambda"] == 5.0
        # the measurement ran and met its targets
        assert row["frf_max_mag_err_db"] < 0.5 and row["frf_max_phase_err_deg"] < 3.0
    assert set(js["base_motion_rejection_db"]) == {"wx", "wy", "wz"}


def test_report_reads_time_responses(report, paper_results):
    from cosim.results import read_results
    page, _ = report
    sec = page.split('id="time-responses"')[1]
    assert "nn_q1_still" in sec and "data:image/png" in sec
    # the acquisition time in the table is when the error last leaves 0.2 deg
    df, _ = read_results(paper_results / "nn_q1_still.parquet")
    t, e = df["time"].to_numpy(), np.degrees(df["beacon.pointing_error"].to_numpy())
    above = np.nonzero(e >= 0.2)[0]
    cells = re.findall(r"<td>([^<]*)</td>", sec)
    i = cells.index("nn_q1_still")
    assert cells[i + 1] == "ok" and cells[i + 2] == "NnController"
    if len(above) and above[-1] + 1 == len(t):   # still above at the end: never acquired
        assert cells[i + 5] == "None"
    else:
        expect = t[above[-1] + 1] if len(above) else t[0]
        assert float(cells[i + 5]) == pytest.approx(expect, abs=1e-9)


def test_report_says_when_results_are_missing(tmp_path, capsys):
    rc = main(["open_loop_demo", "--no-measure", "--results", str(tmp_path / "none"),
               "--out", str(tmp_path / "out")])
    assert rc == 0
    page = (tmp_path / "out" / "report.html").read_text()
    assert "No results found" in page and "Not measured" in page
    js = json.loads((tmp_path / "out" / "analysis.json").read_text())
    assert all(a["frf_max_mag_err_db"] is None for a in js["axes"])
