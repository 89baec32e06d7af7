"""The PD part of the controller around the linearised plant: L, S, T and margins.

The PD part of eq (17) is ``tau = Kv (edot + lambda e)`` per axis with ``e = q_d - q``.
The controller measures ``dq``, so with the reference held it is the static gain
``tau = -K_y (q, dq)``, ``K_y = [Kv lambda, Kv]``, and the loop broken at the plant
input is the proper 3x3 ``L = K_y P`` (``P: tau -> (q, dq)``). An excitation added to
the commanded torque (the controller FMUs' ``tau_ext_*``) enters exactly there.

Per axis the loop is taken *loop-at-a-time*: axis ``i`` broken at its torque input,
the other two PD loops closed. This is the loop a torque excitation of one axis
measures, and, with the azimuth and canted-level axes coupled through the mass
matrix (``M_12 = 0.57 kg.m2`` at 45 deg elevation), it is not the diagonal ``L_ii``.
``J_eff``, ``b_eff`` are the inertia and viscous damping of that loop's plant at
crossover, ``1 / P_i(j w_c) = -J_eff w_c^2 + j b_eff w_c``: a PD on
``J_eff s^2 + b_eff s`` has the same crossover and phase margin (exact for the
decoupled elevation axis).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np
from scipy.optimize import minimize_scalar

from .linearize import JOINTS, LinearPlant, linearize, OperatingPoint

__all__ = ["PAPER_KV", "PAPER_LAMBDA", "pd_gain", "loop_transfer", "loop_at_a_time",
           "siso_margins", "Margins", "AxisLoop", "LoopAnalysis", "analyze_loops",
           "pd_on_inertia", "default_omega"]

#: Paper Sec. IV: Kv = diag(20, 20), lambda = diag(5, 5); used on all three axes.
PAPER_KV = (20.0, 20.0, 20.0)
PAPER_LAMBDA = (5.0, 5.0, 5.0)


def default_omega(n: int = 600) -> np.ndarray:
    """Frequency grid for responses [rad/s]: 0.01-10^4, log spaced."""
    return np.logspace(-2, 4, n)


def pd_gain(Kv=PAPER_KV, lam=PAPER_LAMBDA) -> control.StateSpace:
    """``K_y``: ``(q, dq) -> tau_pd = Kv (lambda q + dq)``, the PD acting on the plant output.

    With the reference held the commanded torque is ``-tau_pd``; the sign is left out
    here so that ``L = K_y P`` is the loop for negative feedback.
    """
    Kv, lam = np.broadcast_to(Kv, 3).astype(float), np.broadcast_to(lam, 3).astype(float)
    D = np.hstack([np.diag(Kv * lam), np.diag(Kv)])
    return control.ss([], [], [], D,
                      inputs=[f"q_{j}" for j in JOINTS] + [f"dq_{j}" for j in JOINTS],
                      outputs=[f"tau_pd_{j}" for j in JOINTS], name="PD")


def loop_transfer(plant: LinearPlant, Kv=PAPER_KV, lam=PAPER_LAMBDA) -> control.StateSpace:
    """3x3 MIMO loop ``L = K_y P`` broken at the plant's torque input."""
    return control.series(plant.torque_plant, pd_gain(Kv, lam))


def loop_at_a_time(L: control.StateSpace, i: int) -> control.StateSpace:
    """SISO loop of channel ``i`` with the other channels closed (negative feedback)."""
    n = L.ninputs
    mask = np.diag([0.0 if j == i else 1.0 for j in range(n)])
    closed = control.feedback(L, control.ss([], [], [], mask), sign=-1)
    # not reduced: minreal needs slycot, and six states cost nothing
    return control.ss(*control.ssdata(closed[i, i]), inputs=[f"u_{i}"],
                      outputs=[f"y_{i}"], name=f"L_{i}")


@dataclass(frozen=True)
class Margins:
    """Classical and disk margins of one SISO loop.

    Attributes
    ----------
    gain_margin_db : float
        ``inf`` when the phase never crosses -180 deg.
    phase_margin_deg, crossover_rad_s : float
        At the (lowest) gain crossover.
    phase_crossover_rad_s : float
        ``nan`` when none.
    stability_margin : float
        Smallest distance of the Nyquist curve to -1, ``1 / Ms``.
    ms, ms_rad_s : float
        Peak sensitivity ``||S||_inf`` and where it occurs (``inf`` when the
        supremum is the high-frequency limit 1, approached from below).
    bandwidth_rad_s : float
        Closed-loop bandwidth: where ``|T|`` first falls 3 dB (``10^(-3/20)``, the
        ``control.bandwidth`` convention) below its DC value.
    disk_margin, disk_gain_margin_db, disk_phase_margin_deg : float
        Balanced (skew 0) disk margins.
    """

    gain_margin_db: float
    phase_margin_deg: float
    crossover_rad_s: float
    phase_crossover_rad_s: float
    stability_margin: float
    ms: float
    ms_rad_s: float
    bandwidth_rad_s: float
    disk_margin: float
    disk_gain_margin_db: float
    disk_phase_margin_deg: float


def _peak(sys, omega):
    """``max |sys(jw)|`` on the grid, refined by a bounded search around the grid peak."""
    mag = np.abs(sys(1j * omega)).ravel()
    k = int(np.argmax(mag))
    # the supremum may be the high-frequency limit |D| (|S| -> 1 for a strictly
    # proper loop), approached from below: then it is reached at w = inf
    limit = float(np.max(np.abs(np.asarray(control.ss(sys).D)))) if sys.nstates else 0.0
    if limit >= mag[k] and mag[-1] >= mag[k] * (1 - 1e-6):
        return limit, float("inf")
    lo, hi = np.log(omega[max(k - 1, 0)]), np.log(omega[min(k + 1, len(omega) - 1)])
    if hi <= lo:
        return float(mag[k]), float(omega[k])
    res = minimize_scalar(lambda lw: -abs(complex(sys(1j * np.exp(lw)))), bounds=(lo, hi),
                          method="bounded", options={"xatol": 1e-10})
    if -res.fun > mag[k]:
        return float(-res.fun), float(np.exp(res.x))
    return float(mag[k]), float(omega[k])


def siso_margins(L, omega=None) -> Margins:
    """Margins of a SISO loop ``L`` (negative feedback).

    Parameters
    ----------
    L : control.StateSpace or control.TransferFunction
    omega : array, optional
        Grid for ``Ms`` and the disk margins (refined around the peak).
    """
    omega = default_omega() if omega is None else np.asarray(omega, float)
    # sm is not used: the poly method reports inf for these loops; 1 / Ms instead
    gm, pm, _, wpc, wgc, _ = control.stability_margins(L)
    S = control.feedback(1, L)
    T = control.feedback(L, 1)
    ms, w_ms = _peak(S, omega)
    try:
        bw = float(control.bandwidth(T))
    except Exception:  # no -3 dB point (e.g. T flat to the end of the grid)
        bw = float("nan")
    # the balanced disk margin is 1 / max |S - 1/2|: grid it densely around that peak,
    # which is sharp on lightly damped loops (a coarse grid overstates the margin)
    _, w_dm = _peak(S - 0.5, omega)
    band = w_dm * np.logspace(-0.02, 0.02, 401) if np.isfinite(w_dm) else np.empty(0)
    omega_dm = np.union1d(omega, band[(band >= omega[0]) & (band <= omega[-1])])
    dm, dgm, dpm = control.disk_margins(L, omega_dm, skew=0.0)
    return Margins(
        gain_margin_db=float(20 * np.log10(gm)) if np.isfinite(gm) else float("inf"),
        phase_margin_deg=float(pm), crossover_rad_s=float(wgc),
        phase_crossover_rad_s=float(wpc) if np.isfinite(wpc) else float("nan"),
        stability_margin=1.0 / ms, ms=ms, ms_rad_s=w_ms, bandwidth_rad_s=bw,
        disk_margin=float(dm), disk_gain_margin_db=float(dgm),
        disk_phase_margin_deg=float(dpm))


def pd_on_inertia(J: float, b: float, Kv: float, lam: float) -> control.TransferFunction:
    """``Kv (s + lambda) / (J s^2 + b s)``: the textbook per-axis loop."""
    return control.tf([Kv, Kv * lam], [J, b, 0])


@dataclass
class AxisLoop:
    """One axis' loop-at-a-time and its margins.

    Attributes
    ----------
    axis : str
    L, S, T : control.StateSpace
        Loop, sensitivity ``1 / (1 + L)``, complementary ``L / (1 + L)``.
    margins : Margins
    J_eff, b_eff : float
        Inertia [kg.m2] and viscous damping [N.m.s/rad] seen at crossover (module
        docstring).
    Kv, lam : float
    """

    axis: str
    L: control.StateSpace
    S: control.StateSpace
    T: control.StateSpace
    margins: Margins
    J_eff: float
    b_eff: float
    Kv: float
    lam: float

    def row(self) -> dict:
        """The ``analysis.json`` fields this object knows."""
        m = self.margins
        return {"axis": self.axis, "J_eff": self.J_eff, "b_eff": self.b_eff,
                "Kv": self.Kv, "lambda": self.lam,
                "phase_margin_deg": m.phase_margin_deg,
                "gain_margin_db": m.gain_margin_db,
                "crossover_rad_s": m.crossover_rad_s,
                "bandwidth_rad_s": m.bandwidth_rad_s, "ms": m.ms,
                "disk_margin": m.disk_margin,
                "disk_gain_margin_db": m.disk_gain_margin_db,
                "disk_phase_margin_deg": m.disk_phase_margin_deg}


@dataclass
class LoopAnalysis:
    """Loops of the three axes at one operating point, and the MIMO loop.

    Attributes
    ----------
    plant : LinearPlant
    L : control.StateSpace
        3x3 MIMO loop at the plant input.
    axes : list of AxisLoop
    closed_loop_poles : ndarray
        Poles of the MIMO closed loop (all must have negative real part).
    mimo_disk_margin : float or None
        MIMO balanced disk margin (needs slycot); ``None`` when unavailable.
    notes : list of str
    omega : ndarray
    """

    plant: LinearPlant
    L: control.StateSpace
    axes: list
    closed_loop_poles: np.ndarray
    mimo_disk_margin: float | None
    notes: list = field(default_factory=list)
    omega: np.ndarray = field(default_factory=default_omega)

    @property
    def stable(self) -> bool:
        """All closed-loop poles in the open left half plane."""
        return bool(np.all(self.closed_loop_poles.real < 0))

    def mimo_singular_values(self, omega=None) -> dict:
        """``{"L", "S", "T": (n, 3) singular values}`` of the 3x3 loop over ``omega``."""
        omega = self.omega if omega is None else np.asarray(omega, float)
        Lj = np.moveaxis(self.L(1j * omega), -1, 0)       # (n, 3, 3)
        S = np.linalg.inv(np.eye(3) + Lj)
        return {"L": np.linalg.svd(Lj, compute_uv=False),
                "S": np.linalg.svd(S, compute_uv=False),
                "T": np.linalg.svd(np.eye(3) - S, compute_uv=False)}

    def mimo_sigma(self, omega=None):
        """Largest singular value of the MIMO ``S = (I + L)^-1`` over ``omega``."""
        return self.mimo_singular_values(omega)["S"][:, 0]

    def mimo_plot(self, fig=None):
        """Singular values of the 3x3 L, and the largest of S and T, over frequency."""
        import matplotlib.pyplot as plt
        fig = fig or plt.figure(figsize=(8, 4.5))
        ax = fig.subplots()
        w = self.omega
        sv = self.mimo_singular_values(w)
        for k in range(3):
            ax.semilogx(w, 20 * np.log10(sv["L"][:, k]), color="C0", lw=1,
                        label="sigma_i(L)" if k == 0 else None)
        ax.semilogx(w, 20 * np.log10(sv["S"][:, 0]), color="C1", label="sigma_max(S)")
        ax.semilogx(w, 20 * np.log10(sv["T"][:, 0]), color="C2", label="sigma_max(T)")
        ax.set_ylim(-60, 60)
        ax.set_xlabel("frequency [rad/s]")
        ax.set_ylabel("singular value [dB]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title("3x3 loop at the plant input")
        return fig

    def plot(self, fig=None):
        """Bode magnitude and phase of L, S and T for every axis (one figure)."""
        import matplotlib.pyplot as plt
        fig = fig or plt.figure(figsize=(10, 7))
        ax_m, ax_p = fig.subplots(2, 1, sharex=True)
        w = self.omega
        styles = {"L": "-", "S": "--", "T": ":"}
        for k, a in enumerate(self.axes):
            c = f"C{k}"
            for name in ("L", "S", "T"):
                h = getattr(a, name)(1j * w).ravel()
                ax_m.semilogx(w, 20 * np.log10(np.abs(h)), styles[name], color=c,
                              label=f"{name} {a.axis}")
                ax_p.semilogx(w, np.rad2deg(np.unwrap(np.angle(h))), styles[name], color=c)
            ax_m.axvline(a.margins.crossover_rad_s, color=c, lw=0.5)
        ax_m.set_ylim(-60, 60)
        ax_m.set_ylabel("magnitude [dB]")
        ax_p.set_ylabel("phase [deg]")
        ax_p.set_xlabel("frequency [rad/s]")
        ax_m.legend(ncol=3, fontsize=8)
        ax_m.grid(True, which="both", alpha=0.3)
        ax_p.grid(True, which="both", alpha=0.3)
        fig.suptitle(f"Loop-at-a-time L, S, T ({self.plant.friction} friction view)")
        return fig

    def nyquist_plot(self, fig=None):
        """Nyquist curves of the three axes' loops near -1, with the Ms circles."""
        import matplotlib.pyplot as plt
        fig = fig or plt.figure(figsize=(6, 6))
        ax = fig.subplots()
        w = np.logspace(-1, 3, 2000)
        for k, a in enumerate(self.axes):
            h = a.L(1j * w).ravel()
            ax.plot(h.real, h.imag, color=f"C{k}", label=f"L {a.axis}")
            ax.plot(h.real, -h.imag, color=f"C{k}", ls=":", lw=0.7)
            r = 1 / a.margins.ms
            t = np.linspace(0, 2 * np.pi, 200)
            ax.plot(-1 + r * np.cos(t), r * np.sin(t), color=f"C{k}", lw=0.5, ls="--")
        ax.plot([-1], [0], "k+", ms=12)
        ax.set_xlim(-3, 1)
        ax.set_ylim(-3, 1)
        ax.set_aspect("equal")
        ax.set_xlabel("Re L")
        ax.set_ylabel("Im L")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title("Nyquist (dashed circles: radius 1/Ms around -1)")
        return fig


def analyze_loops(op: OperatingPoint | None = None, friction: str = "sliding",
                  Kv=PAPER_KV, lam=PAPER_LAMBDA, omega=None) -> LoopAnalysis:
    """Linearise at ``op``, close the PD part and compute every axis' margins.

    Parameters
    ----------
    op : OperatingPoint, optional
    friction : {"sliding", "sticking"}
        Coulomb view (:mod:`analysis.linearize`).
    Kv, lam : float or 3-sequence
        PD gains per axis.
    omega : array, optional
        Frequency grid [rad/s].
    """
    omega = default_omega() if omega is None else np.asarray(omega, float)
    plant = linearize(op, friction)
    Kv3, lam3 = np.broadcast_to(Kv, 3).astype(float), np.broadcast_to(lam, 3).astype(float)
    L = loop_transfer(plant, Kv3, lam3)
    axes = []
    for i, j in enumerate(JOINTS):
        Li = loop_at_a_time(L, i)
        m = siso_margins(Li, omega)
        wc = m.crossover_rad_s
        # plant seen by the axis = L_i / (Kv (s + lambda)), read at crossover
        inv_p = Kv3[i] * (1j * wc + lam3[i]) / complex(Li(1j * wc))
        axes.append(AxisLoop(axis=j, L=Li, S=control.feedback(1, Li),
                             T=control.feedback(Li, 1), margins=m,
                             J_eff=float(-inv_p.real / wc**2), b_eff=float(inv_p.imag / wc),
                             Kv=float(Kv3[i]), lam=float(lam3[i])))
    poles = control.feedback(L, np.eye(3)).poles()
    notes = []
    try:
        mimo_dm = float(control.disk_margins(L, omega, skew=0.0)[0])
    except Exception as e:  # python-control needs slycot (ab13md) for the MIMO case
        mimo_dm = None
        notes.append(f"MIMO disk margin skipped: {type(e).__name__}: {e}".strip())
    return LoopAnalysis(plant=plant, L=L, axes=axes, closed_loop_poles=np.asarray(poles),
                        mimo_disk_margin=mimo_dm, notes=notes, omega=omega)
