"""PNG plots of a sweep (matplotlib Agg): acquisition CDF, pointing error, compliance."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .compliance import HIST_EDGES_DEG
from .spec import SweepSpec
from .stats import acquisition_cdf, groups, pooled_percentiles

__all__ = ["write_plots", "PLOTS"]

PLOTS = ("acquisition_cdf.png", "pointing_error.png", "compliance.png")


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path: Path) -> Path:
    from .store import atomic_write
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, dpi=110, format="png"))
    return path


def _acquisition(plt, table, spec, path):
    fig, ax = plt.subplots(figsize=(7, 4))
    t_all = table["t_acquire_s"].to_numpy(float) if "t_acquire_s" in table else np.array([])
    stop = max([spec.compliance.acquire_within, *t_all[np.isfinite(t_all)]])
    for label, g in groups(table):
        t, frac = acquisition_cdf(g)
        ax.step(np.concatenate([[0.0], t, [stop]]),
                np.concatenate([[0.0], frac, [frac[-1] if len(frac) else 0.0]]),
                where="post", label=f"{label} ({len(g)})")
    ax.axvline(spec.compliance.acquire_within, color="k", ls=":", lw=1,
               label=f"T = {spec.compliance.acquire_within:g} s")
    ax.set(xlabel="acquisition time [s]", ylabel="fraction of samples acquired",
           title="Acquisition time (error stays below "
                 f"{math.degrees(spec.compliance.pointing_limit):g} deg)", ylim=(0, 1.02))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def _pointing(plt, table, spec, path):
    fig, ax = plt.subplots(figsize=(7, 4))
    upper = HIST_EDGES_DEG[1:]
    for label, g in groups(table):
        hists = [np.asarray(h) for h in g.get("err_hist", []) if h is not None]
        total = np.sum(hists, axis=0) if hists else np.zeros(len(upper))
        if total.sum():
            line, = ax.plot(upper, np.cumsum(total) / total.sum(), label=label)
            for p in pooled_percentiles(g):
                ax.plot([p], [np.interp(p, upper, np.cumsum(total) / total.sum())], "o",
                        color=line.get_color(), ms=4)
    ax.axvline(math.degrees(spec.compliance.pointing_limit), color="k", ls=":", lw=1)
    ax.set(xlabel="pointing error after acquisition [deg]", ylabel="fraction of time",
           title="Pointing error after acquisition (dots: p50, p95, p99)", xlim=(0, 0.3))
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:  # nothing acquired: no curve
        ax.legend(fontsize=8)
    return _save(fig, path)


def _compliance(plt, table, spec, path):
    lim = spec.compliance
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    parts = groups(table)
    parts = parts[:-1] if len(parts) > 1 else parts  # histograms: the groups, not "all"
    tx_all = _col_values(table, "tx_above_limit_s")
    delay_bins = np.linspace(0.0, 1.5e3 * lim.mute_within, 31)
    tx_bins = np.linspace(0.0, max(1e-3, float(tx_all.max()) if len(tx_all) else 1.0), 21)
    for label, g in parts:
        delays = [e["mute_delay"] for js in g.get("excursions_json", []) if isinstance(js, str)
                  for e in json.loads(js)]
        never = sum(d is None for d in delays)
        # a delay past the plotted range (or none at all) lands in the last bin
        shown = [min(1e3 * d, delay_bins[-1]) if d is not None else delay_bins[-1]
                 for d in delays]
        if shown:
            a1.hist(shown, bins=delay_bins, histtype="step", lw=1.5,
                    label=f"{label}: {len(delays)} exc., {never} never muted")
        tx = _col_values(g, "tx_above_limit_s")
        if len(tx):
            a2.hist(tx, bins=tx_bins, histtype="step", lw=1.5, label=label)
    a1.axvline(lim.mute_within * 1e3, color="r", ls="--", lw=1)
    a1.set(xlabel=f"mute delay after exceeding {math.degrees(lim.mute_threshold):g} deg [ms]",
           ylabel="excursions", title="Transmit muting (red: limit; last bin: later or never)")
    a2.set(xlabel=f"time transmitting above {math.degrees(lim.pointing_limit):g} deg [s]",
           ylabel="samples", title="Transmission while off-pointed")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=8)
    return _save(fig, path)


def _col_values(table, name) -> np.ndarray:
    v = table[name].to_numpy(float) if name in table else np.array([])
    return v[np.isfinite(v)]


def write_plots(table, spec: SweepSpec, out) -> list[Path]:
    """Write :data:`PLOTS` into ``out``; returns their paths (none for an empty table)."""
    if len(table) == 0:
        return []
    plt = _pyplot()
    out = Path(out)
    files = []
    for name, fn in zip(PLOTS, (_acquisition, _pointing, _compliance)):
        files.append(fn(plt, table, spec, out / name))
        plt.close("all")
    return files
