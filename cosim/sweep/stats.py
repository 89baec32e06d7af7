"""Statistics of a sweep table: acquisition, pointing error, compliance, per group.

Samples are grouped by their sampled FMU choices (``fmu.<component>`` columns,
e.g. the controller), with an ``all`` row when there is more than one group.
Pointing-error percentiles pool every recorded sample after acquisition of every
run of the group (from the per-run histograms: bin centres, +-0.001 deg).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .compliance import HIST_EDGES_DEG
from .spec import SweepSpec

__all__ = ["group_columns", "groups", "acquisition_cdf", "pooled_percentiles",
           "summarize", "format_summary"]


def group_columns(table: pd.DataFrame) -> list[str]:
    """The ``fmu.<component>`` columns of a table."""
    return [c for c in table.columns if c.startswith("fmu.")]


def groups(table: pd.DataFrame):
    """``[(label, sub-table)]``: one per FMU combination, then ``all`` if several."""
    cols = group_columns(table)
    if not cols or len(table) == 0:
        return [("all", table)]
    out = [(" ".join(str(v) for v in (k if isinstance(k, tuple) else (k,))), g)
           for k, g in table.groupby(cols if len(cols) > 1 else cols[0], sort=True)]
    return out + [("all", table)] if len(out) > 1 else out


def _ok(table):
    return table[table["status"] == "ok"] if "status" in table else table


def acquisition_cdf(table: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Sorted acquisition times of the ok runs and the fraction acquired by each.

    Runs that never acquire count in the denominator, so the curve ends below 1.
    """
    ok = _ok(table)
    t = ok["t_acquire_s"].to_numpy(float) if "t_acquire_s" in ok else np.array([])
    t = np.sort(t[np.isfinite(t)])
    return t, np.arange(1, len(t) + 1) / max(len(ok), 1)


def pooled_percentiles(table: pd.DataFrame, q=(50, 95, 99)) -> list:
    """Percentiles [deg] of the pooled post-acquisition error (None without data)."""
    ok = _ok(table)
    if "err_hist" not in ok:
        return [None] * len(q)
    hists = [np.asarray(h, np.int64) for h in ok["err_hist"] if h is not None]
    total = np.sum(hists, axis=0) if hists else np.zeros(len(HIST_EDGES_DEG) - 1)
    if total.sum() == 0:
        return [None] * len(q)
    cum = np.cumsum(total) / total.sum()
    centres = 0.5 * (HIST_EDGES_DEG[1:] + HIST_EDGES_DEG[:-1])  # within half a bin
    return [float(centres[np.searchsorted(cum, p / 100.0)]) for p in q]


def _col(table, name):
    return table[name].to_numpy(float) if name in table else np.array([])


def _nan_to_none(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


def summarize(table: pd.DataFrame, spec: SweepSpec) -> pd.DataFrame:
    """One row of statistics per group (see the module docstring).

    Columns: ``group, samples, ok, failed, acquired_within_frac`` (of all samples of
    the group; failed ones have not acquired), ``t_acquire_p50_s``,
    ``t_acquire_p95_s`` (None if fewer acquire), ``err_p50/p95/p99_deg`` (pooled after
    acquisition), ``frac_above_limit_mean``, ``excursions``, ``excursions_muted``,
    ``muted_in_time_frac``, ``max_mute_delay_s``, ``tx_above_limit_s`` (total),
    ``tx_above_limit_mean_s``, ``early_resumes``.
    """
    lim = spec.compliance
    rows = []
    for label, g in groups(table):
        ok = _ok(g)
        n = len(g)
        acq = _col(ok, "t_acquire_s")
        acq_sorted = np.sort(np.where(np.isfinite(acq), acq, np.inf))
        within = float(np.sum(acq <= lim.acquire_within + 1e-9)) / n if n else 0.0

        def quantile(p):
            if not len(acq_sorted):
                return None
            v = acq_sorted[min(len(acq_sorted) - 1, math.ceil(p * len(acq_sorted)) - 1)]
            return _nan_to_none(float(v))
        exc, muted = _col(ok, "excursions"), _col(ok, "excursions_muted")
        tx = _col(ok, "tx_above_limit_s")
        p50, p95, p99 = pooled_percentiles(g)
        rows.append({
            "group": label, "samples": n, "ok": len(ok), "failed": n - len(ok),
            "acquired_within_frac": within, "t_acquire_p50_s": quantile(0.5),
            "t_acquire_p95_s": quantile(0.95), "err_p50_deg": p50, "err_p95_deg": p95,
            "err_p99_deg": p99,
            "frac_above_limit_mean": _nan_to_none(float(np.mean(_col(ok, "frac_above_limit"))))
            if len(ok) else None,
            "excursions": int(np.nansum(exc)), "excursions_muted": int(np.nansum(muted)),
            "muted_in_time_frac": (float(np.nansum(muted) / np.nansum(exc))
                                   if np.nansum(exc) else None),
            "max_mute_delay_s": _nan_to_none(float(np.nanmax(_col(ok, "max_mute_delay_s"))))
            if np.isfinite(_col(ok, "max_mute_delay_s")).any() else None,
            "tx_above_limit_s": float(np.nansum(tx)),
            "tx_above_limit_mean_s": float(np.nanmean(tx)) if len(tx) else None,
            "early_resumes": int(np.nansum(_col(ok, "early_resumes"))),
        })
    return pd.DataFrame(rows)


_SHOW = [("group", "group", "{}"), ("samples", "n", "{}"), ("failed", "failed", "{}"),
         ("acquired_within_frac", "acq<=T", "{:.1%}"), ("t_acquire_p50_s", "t_acq p50", "{:.2f} s"),
         ("t_acquire_p95_s", "p95", "{:.2f} s"), ("err_p50_deg", "err p50", "{:.3f}"),
         ("err_p95_deg", "p95", "{:.3f}"), ("err_p99_deg", "p99 deg", "{:.3f}"),
         ("frac_above_limit_mean", ">limit", "{:.1%}"), ("excursions", "exc", "{}"),
         ("muted_in_time_frac", "muted<=win", "{:.1%}"),
         ("max_mute_delay_s", "max delay", "{:.3f} s"),
         ("tx_above_limit_s", "tx>limit", "{:.2f} s"), ("early_resumes", "resumes", "{}")]


def format_summary(summary: pd.DataFrame, spec: SweepSpec) -> str:
    """The summary as an aligned text table with the limits in its title."""
    lim = spec.compliance
    head = (f"limit {math.degrees(lim.pointing_limit):g} deg, mute above "
            f"{math.degrees(lim.mute_threshold):g} deg within {lim.mute_within * 1e3:g} ms, "
            f"T = {lim.acquire_within:g} s")
    table = [[h for _, h, _ in _SHOW]]
    for r in summary.to_dict(orient="records"):
        table.append(["-" if r.get(k) is None or (isinstance(r.get(k), float)
                                                  and not math.isfinite(r[k]))
                      else f.format(r[k]) for k, _, f in _SHOW])
    widths = [max(len(row[i]) for row in table) for i in range(len(_SHOW))]
    lines = ["  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in
                       enumerate(zip(row, widths))) for row in table]
    return "\n".join([head] + lines)
