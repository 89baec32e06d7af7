"""``cosim report [SCENARIO] [--out DIR]``: the self-contained HTML analysis report.

From a scenario (default: the package's default, the paper's closed loop once it
exists) the report takes the operating point (the controller's look direction
through the inverse kinematics at a level vehicle, or the gimbal's start pose), the
gimbal's parameter overrides and the controller's PD gains, and writes into
``DIR`` (default ``results/<scenario>/report``):

* ``report.html``: operating point and plant parameters; how Coulomb friction is
  treated; Bode of L, S, T; Nyquist; the margins table (both friction views); the
  MIMO loop; measured vs linear FRF (stepped sine through the master); base-motion
  rejection; margins over the workspace; the controller as configured (its
  robustifying term is a PD gain too); the scenario's time responses (the paper's
  Figs. 3-6) when its results exist. Images are embedded as base64 PNG: no network,
  no external reference.
* ``analysis.json``: ``{"axes": [{axis, J_eff, b_eff, Kv, lambda, phase_margin_deg,
  gain_margin_db, crossover_rad_s, bandwidth_rad_s, ms, frf_max_mag_err_db,
  frf_max_phase_err_deg}, ...], ...}`` on the sliding view, with more context.

Module-level imports are light so that the ``cosim`` CLI can register the command
cheaply; the analysis is imported when the command runs.
"""

from __future__ import annotations

import argparse
import base64
import html
import io
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["main", "setup_parser", "add_subparser", "build_report", "Report",
           "SECTIONS", "scenario_context"]

#: (id, title) of every report section, in order.
SECTIONS = (
    ("operating-point", "Operating point and plant parameters"),
    ("friction", "Coulomb friction in the linearisation"),
    ("margins", "Margins"),
    ("bode", "Bode: L, S and T"),
    ("nyquist", "Nyquist"),
    ("mimo", "The 3x3 MIMO loop"),
    ("measured-frf", "Measured vs linear frequency response"),
    ("base-motion", "Base-motion rejection"),
    ("workspace", "Margins over the workspace"),
    ("controller", "The controller as configured"),
    ("time-responses", "Scenario time responses (paper Figs. 3-6)"),
)

_CONTROLLERS = ("NnController", "PdStepTrack")


# -- inputs from the scenario ------------------------------------------------------------

@dataclass
class ScenarioContext:
    """What the report reads from a scenario."""

    name: str
    path: Path | None
    op: object
    Kv: tuple
    lam: tuple
    controller: dict = field(default_factory=dict)   # SI parameter values
    controller_model: str | None = None
    step: float = 1e-3
    notes: list = field(default_factory=list)


def scenario_context(scenario=None) -> ScenarioContext:
    """Operating point, gains and controller settings of a scenario (None: default)."""
    import numpy as np

    from analysis.linearize import OperatingPoint
    from analysis.loops import PAPER_KV, PAPER_LAMBDA
    from cosim.scenario import find_scenario, load_scenario
    from cosim.system import bind
    from models import kinematics as kin

    path = find_scenario(scenario)
    sc = load_scenario(path)
    system = bind(sc, None)
    gimbal, ctrl, ctrl_model, beacon = {}, {}, None, None
    for c in system.components.values():
        if c.md.modelName == "SotmGimbal":
            gimbal = dict(c.values)
        elif c.md.modelName in _CONTROLLERS and ctrl_model is None:
            ctrl, ctrl_model = dict(c.values), c.md.modelName
        elif c.md.modelName == "RfBeacon":
            from models.parameters import BEACON
            beacon = {**{v.name: v.start for v in BEACON}, **c.values}
    notes = []
    from models.parameters import GIMBAL
    names = {v.name for v in GIMBAL}
    overrides = {k: float(v) for k, v in gimbal.items()
                 if k in names and not k.startswith("q0_")}
    if ctrl_model:
        from models.catalog import get_block
        defaults = {v.name: v.start for v in get_block(ctrl_model).parameters}
        P = {**defaults, **ctrl}
        # the loop operates on the satellite once locked; before, at the believed look
        if beacon is not None:
            look = (beacon["sat_az"], beacon["sat_el"])
            what = "the satellite (RfBeacon sat_az, sat_el)"
        else:
            look, what = (P["ref_az"], P["ref_el"]), f"{ctrl_model}'s look (ref_az, ref_el)"
        R = kin.look_rotation(look[0], look[1])
        q_az, q_el, _ = kin.inverse_kinematics(R)
        q = (float(q_az), 0.0, float(q_el))
        Kv = tuple(float(P[f"kv_{j}"]) for j in ("az", "cl", "el"))
        lam = tuple(float(P[f"lambda_{j}"]) for j in ("az", "cl", "el"))
        ctrl = P
        notes.append(f"Pose: the direction of {what} = ({math.degrees(look[0]):.2f}, "
                     f"{math.degrees(look[1]):.2f}) deg, by eqs (4)-(6), vehicle level and "
                     f"at rest. Controller of the first case: {ctrl_model}.")
    else:
        from models.parameters import by_name
        g = by_name(GIMBAL)
        q = tuple(float(gimbal.get(f"q0_{j}", g[f"q0_{j}"].start)) for j in ("az", "cl", "el"))
        Kv, lam = PAPER_KV, PAPER_LAMBDA
        notes.append("No controller in the scenario: pose from the gimbal's start angles, "
                     "the paper's PD gains Kv = 20, lambda = 5.")
    op = OperatingPoint(q=tuple(np.asarray(q, float)), parameters=overrides)
    return ScenarioContext(sc.name, Path(path), op, Kv, lam, ctrl, ctrl_model,
                           sc.experiment.step, notes)


# -- HTML helpers ---------------------------------------------------------------------------

def _png(fig) -> str:
    """``<img>`` of a matplotlib figure, base64 PNG (no software URL in the metadata)."""
    import matplotlib.pyplot as plt
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, metadata={"Software": None})
    plt.close(fig)
    data = base64.b64encode(buf.getvalue()).decode("ascii")
    return f'<img alt="figure" src="data:image/png;base64,{data}">'


def _table(header, rows) -> str:
    h = "".join(f"<th>{html.escape(str(c))}</th>" for c in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(c))}</td>" for c in r) + "</tr>"
                   for r in rows)
    return f"<table><tr>{h}</tr>{body}</table>"


def _fmt(v) -> str:
    import numpy as np
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if math.isinf(v):
            return "inf"
        if math.isnan(v):
            return "n/a"
        return f"{v:.4g}"
    return str(v)


def _p(text) -> str:
    return f"<p>{html.escape(text)}</p>"


_CSS = """body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em;color:#222}
table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:2px 8px;
font-size:90%;text-align:right}th{background:#eee}img{max-width:100%}
h2{border-bottom:1px solid #ccc;margin-top:1.6em}.note{color:#555;font-size:90%}"""


# -- the report -------------------------------------------------------------------------------

@dataclass
class Report:
    """A built report: HTML sections and the JSON summary."""

    sections: dict
    summary: dict
    title: str

    def html(self) -> str:
        toc = "".join(f'<li><a href="#{i}">{html.escape(t)}</a></li>' for i, t in SECTIONS)
        body = "".join(f'<h2 id="{i}">{html.escape(t)}</h2>{self.sections.get(i, "")}'
                       for i, t in SECTIONS)
        return (f"<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>"
                f"{html.escape(self.title)}</title><style>{_CSS}</style></head><body>"
                f"<h1>{html.escape(self.title)}</h1><ul>{toc}</ul>{body}</body></html>")

    def write(self, out_dir) -> tuple[Path, Path]:
        """Write ``report.html`` and ``analysis.json`` into ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        page, js = out / "report.html", out / "analysis.json"
        page.write_text(self.html(), encoding="utf-8")
        js.write_text(json.dumps(_finite(self.summary), indent=2, default=_json_default,
                                 allow_nan=False), encoding="utf-8")
        return page, js


def _finite(obj):
    """JSON has no inf/nan: None for them, recursively."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _json_default(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return str(v)


def _json_num(v):
    """JSON has no inf/nan: None for them."""
    return None if v is None or not math.isfinite(v) else float(v)


def build_report(scenario=None, results_dir=None, measure: bool = True,
                 frf_points: int = 7, fmus: dict | None = None, progress=None) -> Report:
    """Compute everything the report shows.

    Parameters
    ----------
    scenario : str or Path, optional
        Scenario file or built-in name (default: ``cosim``'s default scenario).
    results_dir : path, optional
        Where the scenario's results are (default ``results/<scenario name>``).
    measure : bool
        Run the stepped-sine measurement through the master (3 axes, ~15 s).
    frf_points : int
        Frequencies per axis, log-spaced from 0.1x to 3x crossover.
    fmus : dict, optional
        ``{model name: .fmu path}`` for the measurement (default: built-in names).
    progress : callable, optional
        ``progress(message)`` before each stage (the CLI prints them: ~25 s in all).
    """
    import matplotlib
    matplotlib.use("Agg")
    import numpy as np

    from analysis.linearize import FRICTION_VIEWS, JOINTS
    from analysis.loops import analyze_loops
    from analysis.rejection import PAPER_FREQUENCIES, base_motion_rejection
    from analysis.workspace import workspace_sweep

    say = progress or (lambda message: None)
    say("linearising the plant and closing the PD loops")
    ctx = scenario_context(scenario)
    sec = {}
    loops = {v: analyze_loops(ctx.op, v, ctx.Kv, ctx.lam) for v in FRICTION_VIEWS}
    la = loops["sliding"]
    plant = la.plant

    # operating point and parameters
    from models.parameters import GIMBAL
    rows = [(v.name, ctx.op.parameters.get(v.name, v.start), v.unit, v.description)
            for v in GIMBAL if not v.name.startswith("q0_")]
    sec["operating-point"] = (
        _p(f"Scenario: {ctx.name} ({ctx.path.name if ctx.path else ''}).")
        + "".join(_p(n) for n in ctx.notes)
        + _p(f"Operating point: {ctx.op.describe()}; joint rates zero; trim torque "
             f"{np.round(plant.tau0, 4).tolist()} N.m (holds the imbalance against gravity).")
        + _p(f"PD part: Kv = {list(ctx.Kv)}, lambda = {list(ctx.lam)} (tau = Kv (edot + "
             "lambda e), e = q_d - q).")
        + _p("Mass matrix M(q0) [kg.m2]: " + str(np.round(plant.M, 4).tolist()))
        + _table(("parameter", "value (SI)", "unit", "description"), rows))

    g = {v.name: ctx.op.parameters.get(v.name, v.start) for v in GIMBAL}
    slopes = [g[f"fc_{j}"] / g["v_coulomb"] for j in JOINTS]
    sec["friction"] = (
        _p("Coulomb friction is smoothed as fc tanh(dq / v_coulomb) with v_coulomb = "
           f"{g['v_coulomb']:g} rad/s. Its slope at zero speed, fc / v_coulomb = "
           f"{', '.join(f'{s:.0f}' for s in slopes)} N.m.s/rad (az, cl, el), is 200-300 "
           "times the viscous damping. Two linear views are therefore computed:")
        + "<ul><li><b>sliding</b> (primary, used for the JSON and the measurement): the "
          "Coulomb slope is dropped, only viscous damping remains. Exact for fc = 0, and "
          "the small-signal plant of a motion well above v_coulomb, where Coulomb "
          "friction adds a describing-function damping 4 fc / (pi V) at speed amplitude "
          "V that this view ignores (at V = 0.02 rad/s that is ~19 N.m.s/rad: the "
          "sliding view is only good for large motions or for fc = 0).</li>"
          "<li><b>sticking</b>: the slope is kept as a damping, the plant of a "
          "micro-motion well below v_coulomb.</li></ul>"
        + _p("The measured FRF below (and in analysis.json) is taken with fc = 0 in the "
             "measurement scenario, so that it checks the sliding view; a second "
             "measurement with Coulomb friction on checks the sticking view at a "
             "micro-motion amplitude and shows where neither view applies."))

    # margins table
    hdr = ("view", "axis", "J_eff", "b_eff", "PM [deg]", "GM [dB]", "w_c [rad/s]",
           "BW [rad/s]", "Ms", "disk margin", "disk GM [dB]", "disk PM [deg]")
    rows = []
    for v, l in loops.items():
        for a in l.axes:
            m = a.margins
            rows.append((v, a.axis, a.J_eff, a.b_eff, m.phase_margin_deg, m.gain_margin_db,
                         m.crossover_rad_s, m.bandwidth_rad_s,
                         f"{m.ms:.5f}" + (" (w = inf)" if math.isinf(m.ms_rad_s) else
                                          f" @ {m.ms_rad_s:.3g} rad/s"), m.disk_margin,
                         m.disk_gain_margin_db, m.disk_phase_margin_deg))
    sec["margins"] = (
        _p("Per axis loop-at-a-time: the axis broken at its torque input, the other two "
           "PD loops closed (what a torque excitation of that axis measures). J_eff and "
           "b_eff: the inertia and viscous damping of that loop's plant at crossover, "
           "1/P(j w_c) = -J_eff w_c^2 + j b_eff w_c (the imbalance stiffness is lumped "
           "into J_eff); PD on J_eff s^2 + b_eff s has the same crossover and phase "
           "margin. GM = inf: the phase never reaches -180 deg. Bandwidth: |T| 3 dB "
           "below DC. Ms = ||S||inf; when it reads 1 (w = inf), |S| < 1 at every finite "
           "frequency and tends to 1 from below: the single-loop Nyquist curve never "
           "enters the unit disc around -1 (the MIMO singular value below does). Disk "
           "margins: balanced (skew 0), SISO per axis.")
        + _table(hdr, rows))
    sec["bode"] = _png(la.plot()) + _png(loops["sticking"].plot())
    sec["nyquist"] = _png(la.nyquist_plot())

    sig = la.mimo_sigma()
    sec["mimo"] = (
        _p("Closed-loop poles of the 3x3 loop (sliding view): "
           + ", ".join(f"{p.real:.3f}{p.imag:+.3f}j" for p in la.closed_loop_poles)
           + f" (stable: {la.stable}).")
        + _p(f"Peak of the largest singular value of S = (I + L)^-1: {sig.max():.4f} at "
             f"{la.omega[int(np.argmax(sig))]:.3g} rad/s.")
        + _p("MIMO disk margin: " + (f"{la.mimo_disk_margin:.4f}" if la.mimo_disk_margin
                                     is not None else "not computed. " + " ".join(la.notes)))
        + _png(la.mimo_plot()))

    # measured FRF
    frf_err = {j: (None, None) for j in JOINTS}
    if measure:
        from analysis.frf import measure_loop_frf
        parts, rows = [], []
        for a in la.axes:
            wc = a.margins.crossover_rad_s
            say(f"measuring the {a.axis} loop on the FMUs ({frf_points} frequencies)")
            m = measure_loop_frf(a.axis, (0.1 * wc, 3 * wc, frf_points), amplitude=0.5,
                                 op=ctx.op, step=ctx.step, Kv=ctx.Kv, lam=ctx.lam, fmus=fmus)
            c = m.compare(a.L)
            mag, ph = c.max_errors()
            mag_c, ph_c = (float(np.max(np.abs(c.mag_err_db_continuous))),
                           float(np.max(np.abs(c.phase_err_deg_continuous))))
            frf_err[a.axis] = (mag, ph)
            rows.append((a.axis, f"{m.omega[0]:.3g}-{m.omega[-1]:.3g}", len(m.omega), mag, ph,
                         mag_c, ph_c, m.peak_speed))
            parts.append(_png(m.plot(a.L)))
        sec["measured-frf"] = (
            _p("Stepped sine (0.5 N.m, 2 whole periods per step after >= 1.5 s settling) "
               "from the Excitation FMU into the controller's tau_ext of one axis; "
               "NnController with adapt = 0, rf_enable = 0 and Kz = 0 (PD part only); "
               "SotmGimbal with fc = 0; co-simulated by the master at the scenario's step "
               f"h = {ctx.step:g} s. L = (d - u) / u from Fourier correlation over whole "
               "periods. The prediction is the continuous loop times exp(-j w h/2) (the "
               "zero-order hold of a sampled loop); errors without that factor are given "
               "too. Target: 0.5 dB, 3 deg from 0.1x to 3x crossover.")
            + _table(("axis", "band [rad/s]", "points", "max |mag err| [dB]",
                      "max |phase err| [deg]", "mag err, no ZOH [dB]",
                      "phase err, no ZOH [deg]", "peak joint speed [rad/s]"), rows)
            + "".join(parts)
            + _coulomb_measurement(ctx, loops, fmus, say))
    else:
        sec["measured-frf"] = _p("Not measured in this run (--no-measure).")

    # base motion
    rej = base_motion_rejection(ctx.op, "sliding", ctx.Kv, ctx.lam)
    held = base_motion_rejection(ctx.op, "sliding", ctx.Kv, ctx.lam, compensate=False)
    rrows = []
    for r, label in ((rej, "reference follows vehicle (IK)"), (held, "reference held")):
        for ax, eul in zip(("wx", "wy", "wz"), ("roll", "pitch", "yaw")):
            rrows.append((label, ax, *r.rate_db(ax, PAPER_FREQUENCIES),
                          *r.attitude_db(eul, PAPER_FREQUENCIES)))
    paper = rej.paper_error_deg()
    sec["base-motion"] = (
        _p("Vehicle body rate -> pointing error (angle between the boresight and its "
           "target direction) of the linearised PD loop, at the paper's disturbance "
           "frequencies. Rate-based: |error| / |rate| in dB re 1 rad/(rad/s); "
           "attitude-based: |error| / |Euler angle| in dB (0 dB: no stabilisation).")
        + _table(("reference", "rate axis", "rate dB @0.63", "rate dB @0.75",
                  "attitude dB @0.63", "attitude dB @0.75"), rrows)
        + _p("Predicted pointing-error amplitude under the paper's q_N (PD part only, "
             "reference following the vehicle): "
             + ", ".join(f"{v:.4f} deg at {w:g} rad/s" for w, v in paper.items())
             + f"; the peak is at most {sum(paper.values()):.4f} deg.")
        + (_base_motion_measurement(ctx, rej, fmus, say) if measure else "")
        + _png(rej.plot()) + _png(held.plot()))

    say("margins over the workspace")
    el = workspace_sweep("el", base=ctx.op, Kv=ctx.Kv, lam=ctx.lam)
    tilt = ctx.op.with_(attitude=(math.radians(6.0), math.radians(5.0), 0.0))
    az = workspace_sweep("az", base=tilt, Kv=ctx.Kv, lam=ctx.lam)
    sec["workspace"] = (
        _p("Elevation 0-90 deg at the operating point's azimuth and canted-level angle. "
           "On a level vehicle the azimuth angle changes nothing the loops see (M "
           "depends on q_cl and q_el, gravity on q_el); with the vehicle tilted by the "
           "paper's peak roll 6 deg and pitch 5 deg it matters only through the "
           "imbalance stiffness: over a full azimuth turn the phase margin varies by "
           + ", ".join(f"{s:.3f}" for s in az.span("phase_margin_deg"))
           + " deg (az, cl, el).")
        + _p(f"Closed loop stable over the elevation sweep: {bool(el.stable.all())}.")
        + _png(el.plot()) + _png(az.plot()))

    sec["controller"] = _controller_section(ctx, la)
    sec["time-responses"] = _time_responses(ctx, results_dir)

    axes = []
    for a in la.axes:
        row = a.row()
        axes.append({"axis": a.axis, "J_eff": row["J_eff"], "b_eff": row["b_eff"],
                     "Kv": row["Kv"], "lambda": row["lambda"],
                     "phase_margin_deg": _json_num(row["phase_margin_deg"]),
                     "gain_margin_db": _json_num(row["gain_margin_db"]),
                     "crossover_rad_s": _json_num(row["crossover_rad_s"]),
                     "bandwidth_rad_s": _json_num(row["bandwidth_rad_s"]),
                     "ms": _json_num(row["ms"]),
                     "frf_max_mag_err_db": frf_err[a.axis][0],
                     "frf_max_phase_err_deg": frf_err[a.axis][1],
                     "disk_margin": _json_num(row["disk_margin"])})
    summary = {
        "scenario": ctx.name, "friction_view": "sliding",
        "operating_point": {"q_rad": list(ctx.op.q), "attitude_rad": list(ctx.op.attitude),
                            "w_rad_s": list(ctx.op.w)},
        "gain_margin_note": "null gain margin = infinite (no phase crossover)",
        "axes": axes,
        "sticking_view": [a.row() for a in loops["sticking"].axes],
        "base_motion_rejection_db": {
            ax: {str(w): float(v) for w, v in zip(PAPER_FREQUENCIES,
                                                  rej.rate_db(ax, PAPER_FREQUENCIES))}
            for ax in ("wx", "wy", "wz")},
        "paper_disturbance_error_deg": {str(w): v for w, v in paper.items()},
    }
    return Report(sec, summary, f"sotm-cosim frequency-response report: {ctx.name}")


def _coulomb_measurement(ctx, loops, fmus, say, amplitudes=(0.002, 0.5, 5.0)) -> str:
    """The elevation loop measured with Coulomb friction on, against both linear views."""
    from analysis.frf import measure_loop_frf

    say("measuring the elevation loop with Coulomb friction on")
    el = {v: l.axes[2] for v, l in loops.items()}
    wc = el["sliding"].margins.crossover_rad_s
    rows = []
    for amp in amplitudes:
        # settle 8 s: the sticking view's slowest closed-loop pole is at ~0.46 rad/s
        m = measure_loop_frf("el", (0.1 * wc, 3 * wc, 5), amplitude=amp, op=ctx.op,
                             step=ctx.step, Kv=ctx.Kv, lam=ctx.lam, coulomb=True,
                             settle=8.0, fmus=fmus)
        errs = [m.compare(el[v].L).max_errors() for v in ("sliding", "sticking")]
        rows.append((amp, m.peak_speed, *errs[0], *errs[1]))
    from models.parameters import GIMBAL
    g = {**{v.name: v.start for v in GIMBAL}, **ctx.op.parameters}
    return (_p("Coulomb friction on (fc as in the parameter table), elevation axis, same "
               f"band, settling 8 s; v_coulomb = {g['v_coulomb']:g} rad/s. Max errors "
               "against the sliding and the sticking view. The sticking view holds when the "
               "joint speed stays far below v_coulomb (the tanh is linear there); at "
               "speeds of a few v_coulomb neither view holds (Coulomb acts as a "
               "describing-function damping 4 fc / (pi V)); far above, the sliding view "
               "holds near and above crossover only, since at low frequency the speed "
               "amplitude, and with it the describing function, changes.")
            + _table(("amplitude [N.m]", "peak joint speed [rad/s]", "sliding: mag [dB]",
                      "sliding: phase [deg]", "sticking: mag [dB]", "sticking: phase [deg]"),
                     rows))


def _base_motion_measurement(ctx, rej, fmus, say) -> str:
    """The paper's q_N components one at a time in co-simulation, against the prediction."""
    import numpy as np

    say("measuring base-motion rejection in co-simulation")

    from analysis.frf import measure_base_motion
    from analysis.rejection import PAPER_DISTURBANCE
    h = ctx.step
    rows = []
    for k, (euler, (amp, w)) in enumerate(PAPER_DISTURBANCE.items()):
        pred = rej.peak_error(np.deg2rad(amp) * np.eye(3)[k], w)
        m = [measure_base_motion(euler, amp, w, op=ctx.op, step=hh, Kv=ctx.Kv, lam=ctx.lam,
                                 fmus=fmus) for hh in (h, h / 4)]
        richardson = m[1] + (m[1] - m[0]) / 3  # the error is first order in h
        rows.append((f"{euler} {amp:g} deg @ {w:g} rad/s", *np.rad2deg([pred, m[0], m[1],
                                                                         richardson])))
    return (_p("Measured in co-simulation (BaseMotion -> SotmGimbal with fc = 0 and the "
               "controller's IMU inputs; NnController PD part only, trim torque as a "
               "constant tau_ext; RfBeacon at the operating direction), peak pointing "
               "error over a whole period after settling. The error is a residual ~40 dB "
               "below the vehicle motion, so the master's sampling shows at first order "
               "in the step: the run is repeated at h/4 and extrapolated to h -> 0.")
            + _table(("motion", "linear [deg]", f"measured, h = {h:g} s [deg]",
                      "measured, h/4 [deg]", "extrapolated h -> 0 [deg]"), rows))


def _controller_section(ctx, la) -> str:
    """The NnController's robustifying term v = -Kz (|Z| + Zm) r is a PD gain as well."""
    import numpy as np

    from analysis.loops import analyze_loops
    if ctx.controller_model != "NnController":
        return _p(f"Controller: {ctx.controller_model or 'none'}; its PD part is the loop "
                  "analysed above.")
    from models.controllers import neural as nn
    P = ctx.controller
    z0 = float(np.linalg.norm(nn.initial_weights()))
    kz, zm = float(P.get("Kz", 0.0)), float(P.get("Zm", 0.0))
    extra = kz * (z0 + zm)
    capped = ""
    if int(P.get("variant", 1)) == 1 and extra > float(P["kd_max"]) - ctx.Kv[0]:
        # the default variant caps Kv + Kz (|Z| + Zm) at kd_max (sampled-loop stability)
        extra = max(float(P["kd_max"]) - ctx.Kv[0], 0.0)
        capped = (f" The default variant caps Kv + Kz (|Z| + Zm) at kd_max = "
                  f"{float(P['kd_max']):g} N.m.s/rad, so the extra gain is {extra:.4g}.")
    text = _p(f"NnController: eq (17) tau = W^T sigma(V^T x) + Kv r - v - v_rf with eq (20) "
              f"v = -Kz (|Z| + Zm) r, i.e. -v adds Kz (|Z| + Zm) to Kv. With Kz = {kz:g}, "
              f"Zm = {zm:g} and the initial weights (|Z0| = {z0:.3f}) that is "
              f"{kz * (z0 + zm):.4g}.{capped} The PD gain on r is Kv + {extra:.4g}; the "
              "margins above (Kz = 0) are those of the paper's Kv alone.")
    if extra <= 0:
        return text
    Kv_eff = tuple(k + extra for k in ctx.Kv)
    le = analyze_loops(ctx.op, "sliding", Kv_eff, ctx.lam, np.logspace(-1, 5, 800))
    rows = []
    for a in le.axes:
        wc = a.margins.crossover_rad_s
        zoh = math.degrees(wc * ctx.step / 2)  # phase of exp(-j w h / 2) at crossover
        rows.append((a.axis, Kv_eff[0], wc, a.margins.phase_margin_deg,
                     a.margins.phase_margin_deg - zoh, wc * ctx.step))
    from analysis.rejection import base_motion_rejection
    paper = base_motion_rejection(ctx.op, "sliding", Kv_eff, ctx.lam).paper_error_deg()
    return text + _table(("axis", "effective Kv", "w_c [rad/s]", "PM continuous [deg]",
                          "PM with ZOH at h [deg]", "w_c h [rad]"), rows) + _p(
        "With w_c h approaching 1 the loop is no longer a continuous one: the ZOH "
        "estimate above is first-order only, and the co-simulation's own result is "
        "what counts there. At the paper's base-motion frequencies, far below that, the "
        "effective gain predicts a pointing-error amplitude of "
        + ", ".join(f"{v:.2g} deg at {w:g} rad/s" for w, v in paper.items())
        + " (PD part alone: see Base-motion rejection).")


def _png_file(path) -> str:
    """``<img>`` of a PNG file, re-encoded without its text chunks (no software URL)."""
    from PIL import Image
    buf = io.BytesIO()
    with Image.open(path) as im:
        im.save(buf, format="PNG")  # metadata is not carried over unless asked for
    data = base64.b64encode(buf.getvalue()).decode("ascii")
    return f'<img alt="figure" src="data:image/png;base64,{data}">'


def _time_responses(ctx, results_dir) -> str:
    """The paper's Figs. 3-6 and pointing numbers from the scenario's results folder.

    Reads what ``cosim run`` writes: ``summary.json`` with the ``pointing`` metrics
    (:mod:`analysis.metrics`) and the run files; the figures are
    :func:`analysis.paper_figures.plot_paper_figures`.
    """
    import tempfile

    from analysis.paper_figures import plot_paper_figures
    folder = Path(results_dir) if results_dir else Path("results") / ctx.name
    summary = folder / "summary.json"
    if not summary.is_file():
        return _p(f"No results found in {folder} (no summary.json): run `cosim run "
                  f"{ctx.name}` first; the time responses are not shown.")
    runs = json.loads(summary.read_text()).get("runs", [])
    keys = ("controller", "disturbance", "initial_error_deg", "t_acquire_s",
            "final_error_deg", "max_error_after_acquire_deg", "peak_torque_Nm")
    rows = [(r["name"], r.get("status"), *(r.get(k) for k in keys))
            for r in runs]
    with tempfile.TemporaryDirectory(prefix="report-figs-") as tmp:
        figs = "".join(_png_file(p) for p in plot_paper_figures(folder, tmp))
    if not figs:
        figs = _p("The runs carry no pointing metrics (controller, disturbance): no "
                  "figures. Scenarios with metrics = [\"pointing\"] get them.")
    return (_p(f"{len(runs)} runs read from {folder}. t_acquire: time after which the "
               "pointing error stays below 0.2 deg (None: never).")
            + _table(("run", "status", *keys), rows) + figs)


# -- command line ---------------------------------------------------------------------------

def setup_parser(p: argparse.ArgumentParser):
    """Fill a (sub)parser with the report's arguments; returns the handler ``(args) -> int``."""
    p.add_argument("scenario", nargs="?", default=None,
                   help="scenario file or built-in name (default: cosim's default)")
    p.add_argument("--out", default=None,
                   help="output folder (default: results/<scenario>/report)")
    p.add_argument("--results", default=None,
                   help="folder of the scenario's results (default: results/<scenario>)")
    p.add_argument("--no-measure", action="store_true",
                   help="skip the stepped-sine measurement through the master")
    p.add_argument("--frf-points", type=int, default=7, help="frequencies per axis")
    p.add_argument("--fmu-dir", default=None,
                   help="take <DIR>/<model>.fmu for the measurement where present "
                        "(default: the built-in FMUs, built on demand)")
    return _run


def add_subparser(subparsers):
    """Register ``report`` on an argparse ``add_subparsers()`` object."""
    p = subparsers.add_parser("report", help="Write the HTML frequency-response report.")
    p.set_defaults(_handler=setup_parser(p))
    return p


def _run(args) -> int:
    fmus = None
    if args.fmu_dir:
        fmus = {p.stem: str(p) for p in Path(args.fmu_dir).glob("*.fmu")}
    rep = build_report(args.scenario, args.results, measure=not args.no_measure,
                       frf_points=args.frf_points, fmus=fmus,
                       progress=lambda message: print(f"report: {message} ...",
                                                      file=sys.stderr, flush=True))
    out = Path(args.out) if args.out else Path("results") / rep.summary["scenario"] / "report"
    page, js = rep.write(out)
    print(f"wrote {page}")
    print(f"wrote {js}")
    return 0


def main(argv=None) -> int:
    """``python -m analysis.report [SCENARIO] [--out DIR]``."""
    ap = argparse.ArgumentParser(prog="cosim report", description=__doc__.split("\n")[0])
    handler = setup_parser(ap)
    return handler(ap.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
