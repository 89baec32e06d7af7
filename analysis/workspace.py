"""Margins and bandwidth over the workspace: elevation 0-90 deg, and azimuth where it matters.

On a level vehicle at rest the azimuth joint changes nothing the loops see: the
mass matrix depends on the canted-level and elevation angles only and gravity on
the elevation only, so an azimuth sweep is flat (the sweep shows it). A tilted
vehicle makes gravity, hence the imbalance stiffness, depend on azimuth; that
effect is small (the imbalance torque is 0.3 N.m at most), and
:func:`workspace_sweep` computes it for a given tilt.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .linearize import JOINTS, OperatingPoint
from .loops import PAPER_KV, PAPER_LAMBDA, analyze_loops, default_omega

__all__ = ["WorkspaceSweep", "workspace_sweep", "QUANTITIES"]

#: Per-axis quantities swept, with their labels.
QUANTITIES = {"phase_margin_deg": "phase margin [deg]",
              "crossover_rad_s": "crossover [rad/s]",
              "bandwidth_rad_s": "bandwidth [rad/s]",
              "ms": "Ms [-]",
              "disk_margin": "disk margin [-]",
              "J_eff": "J_eff [kg.m2]"}


@dataclass
class WorkspaceSweep:
    """Per-axis loop quantities along a joint sweep.

    Attributes
    ----------
    joint : str
        Swept joint (``"el"`` or ``"az"``).
    angles_deg : ndarray
    values : dict
        ``{quantity: array (n_angles, 3)}`` for the keys of :data:`QUANTITIES`.
    base : OperatingPoint
        The operating point the other coordinates come from.
    stable : ndarray of bool
        MIMO closed-loop stability at each angle.
    """

    joint: str
    angles_deg: np.ndarray
    values: dict
    base: OperatingPoint
    stable: np.ndarray
    notes: list = field(default_factory=list)

    def span(self, quantity: str) -> np.ndarray:
        """``max - min`` of ``quantity`` over the sweep, per axis."""
        v = self.values[quantity]
        return v.max(axis=0) - v.min(axis=0)

    def plot(self, fig=None, quantities=("phase_margin_deg", "crossover_rad_s",
                                          "bandwidth_rad_s", "disk_margin")):
        """One panel per quantity, one line per axis."""
        import matplotlib.pyplot as plt
        fig = fig or plt.figure(figsize=(10, 6))
        axs = np.atleast_1d(fig.subplots(2, (len(quantities) + 1) // 2, sharex=True)).ravel()
        for ax, q in zip(axs, quantities):
            for i, j in enumerate(JOINTS):
                ax.plot(self.angles_deg, self.values[q][:, i], color=f"C{i}", label=j)
            ax.set_ylabel(QUANTITIES[q])
            ax.grid(True, alpha=0.3)
        for ax in axs[-2:]:
            ax.set_xlabel(f"{self.joint} joint angle [deg]")
        axs[0].legend(fontsize=8)
        fig.suptitle(f"PD loop over the workspace ({self.joint} sweep; "
                     f"{self.base.describe()})", fontsize=9)
        fig.tight_layout()
        return fig


def workspace_sweep(joint: str = "el", angles_deg=None, base: OperatingPoint | None = None,
                    friction: str = "sliding", Kv=PAPER_KV, lam=PAPER_LAMBDA,
                    omega=None) -> WorkspaceSweep:
    """Margins, crossover, bandwidth and Ms per axis along a sweep of one joint.

    Parameters
    ----------
    joint : {"el", "az", "cl"}
    angles_deg : array, optional
        Default 0-90 deg in 5 deg steps (elevation) or -180-180 deg in 20 deg (azimuth).
    base : OperatingPoint, optional
        Supplies the other joints, the vehicle attitude and the parameters.
    """
    base = base or OperatingPoint()
    if angles_deg is None:
        angles_deg = np.arange(0, 91, 5.0) if joint != "az" else np.arange(-180, 181, 20.0)
    angles_deg = np.asarray(angles_deg, float)
    idx = JOINTS.index(joint)
    omega = default_omega(300) if omega is None else omega
    values = {q: np.zeros((len(angles_deg), 3)) for q in QUANTITIES}
    stable = np.zeros(len(angles_deg), bool)
    for k, a in enumerate(angles_deg):
        q = list(base.q)
        q[idx] = np.deg2rad(a)
        la = analyze_loops(base.with_(q=tuple(q)), friction, Kv, lam, omega)
        stable[k] = la.stable
        for i, ax in enumerate(la.axes):
            row = ax.row()
            for name in QUANTITIES:
                values[name][k, i] = row[name]
    return WorkspaceSweep(joint, angles_deg, values, base, stable)
