"""The paper's Figs. 3-6 from a results folder: equivalent az-el paths and pointing error.

One PNG per controller, 2 x 2: without base disturbance (Figs. 3 and 4) on top, with it
(Figs. 5 and 6) below; paths on the left, pointing error against time on the right,
with the 0.2 deg limit. Runs are grouped by the ``controller`` and ``disturbance``
entries that the ``pointing`` metric writes into ``summary.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["plot_paper_figures", "SAT_MARKER"]

#: Where the beacon maximum is drawn (the paper's az 160.6 deg, el 40.7 deg).
SAT_MARKER = (160.6, 40.7)


def _runs(results_dir: Path):
    summary = json.loads((results_dir / "summary.json").read_text())
    for run in summary["runs"]:
        if run.get("file") and "controller" in run:
            yield run["name"], run, results_dir / run["file"]


def plot_paper_figures(results_dir, out_dir=None, sat=SAT_MARKER) -> list[Path]:
    """Write ``<controller>_figs3-6.png`` for every controller found; return the paths.

    Parameters
    ----------
    results_dir : path
        Folder with ``summary.json`` and the run files (``cosim run --out``).
    out_dir : path, optional
        Where to write the PNGs (default: ``results_dir``).
    sat : (float, float)
        Satellite azimuth and elevation [deg] to mark.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cosim.results import read_results

    results_dir = Path(results_dir)
    out_dir = Path(out_dir) if out_dir else results_dir
    groups: dict[str, list] = {}
    for name, metrics, path in _runs(results_dir):
        groups.setdefault(metrics["controller"], []).append((name, metrics, path))
    written = []
    for controller, runs in sorted(groups.items()):
        fig, axes = plt.subplots(2, 2, figsize=(12, 9))
        for row, moving in enumerate((False, True)):
            ax_path, ax_err = axes[row]
            for name, metrics, path in runs:
                if bool(metrics.get("disturbance")) != moving:
                    continue
                df, _ = read_results(path)
                az, el = np.degrees(df["gimbal.az_eq"]), np.degrees(df["gimbal.el_eq"])
                line, = ax_path.plot(az, el, lw=0.8, label=name)
                ax_path.plot(az.iloc[0], el.iloc[0], "o", color=line.get_color())
                ax_err.plot(df["time"], np.degrees(df["beacon.pointing_error"]), lw=0.8,
                            color=line.get_color(), label=name)
            ax_path.plot(*sat, "k*", ms=12, label="beacon maximum")
            ax_path.set(xlabel="equivalent azimuth [deg]", ylabel="equivalent elevation [deg]",
                        title=f"Fig. {3 + 2 * row}: equivalent az-el, "
                              f"{'with' if moving else 'without'} base disturbance")
            ax_err.axhline(0.2, color="k", ls="--", lw=0.8, label="0.2 deg")
            ax_err.set(xlabel="time [s]", ylabel="pointing error [deg]", yscale="log",
                       title=f"Fig. {4 + 2 * row}: pointing error, "
                             f"{'with' if moving else 'without'} base disturbance")
            for ax in (ax_path, ax_err):
                ax.grid(True, which="both", alpha=0.3)
                ax.legend(fontsize=7)
        fig.suptitle(f"{controller}: the paper's Figs. 3-6")
        fig.tight_layout()
        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / f"{controller}_figs3-6.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
