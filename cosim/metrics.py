"""Pluggable per-run metrics for ``summary.json``.

A metric is a function ``(data, info) -> dict`` registered under a name; a
scenario lists the names it wants (``metrics = ["final_values", "pointing"]``).
``data`` is the run's DataFrame (``time`` and ``comp.var`` columns), ``info`` a dict
with the run's name, status, steps, wall_s and the RunResult's ``info`` entries.
Metrics must not raise on a failed or empty run; if one does, its error is put
into the summary instead of losing the run. A metric is found by its registered
name (modules in :data:`PLUGIN_MODULES` are imported first, so their
``@register`` calls have run) or as ``"package.module:function"``.

Example::

    from cosim.metrics import register

    @register("pointing")
    def pointing(data, info):
        err = data["beacon.pointing_error"]
        return {"final_error_deg": float(np.degrees(err.iloc[-1]))}
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .errors import ScenarioError, did_you_mean

__all__ = ["register", "get", "available", "evaluate", "METRICS", "PLUGIN_MODULES"]

#: name -> function(data, info) -> dict
METRICS: dict[str, Callable] = {}


def register(name: str, func: Callable | None = None):
    """Register ``func`` as metric ``name``; usable as a decorator.

    Parameters
    ----------
    name : str
        Name scenarios use in ``metrics = [...]``.
    func : callable, optional
        ``func(data, info) -> dict`` of JSON-serialisable values.
    """
    def deco(f):
        METRICS[name] = f
        return f
    return deco(func) if func is not None else deco


def get(name: str) -> Callable:
    """The metric called ``name``; ScenarioError with suggestions otherwise.

    ``"package.module:function"`` imports the module and registers the function
    under that name, so a scenario can use metrics defined anywhere.
    """
    if ":" in name and name not in METRICS:
        import importlib
        mod, _, attr = name.partition(":")
        try:
            register(name, getattr(importlib.import_module(mod), attr))
        except (ImportError, AttributeError) as e:
            raise ScenarioError(f"metric {name!r}: {e}") from None
    _load_plugins()
    if name not in METRICS:
        raise ScenarioError(did_you_mean(name, METRICS, "metric"))
    return METRICS[name]


def available() -> list[str]:
    """Names of the registered metrics."""
    _load_plugins()
    return sorted(METRICS)


#: Modules imported before a metric is looked up; importing them registers their
#: metrics (scenario-specific ones live outside cosim). Missing modules are skipped.
PLUGIN_MODULES = ["analysis.metrics"]


def _load_plugins():
    import importlib
    for mod in PLUGIN_MODULES:
        try:
            importlib.import_module(mod)
        except ImportError:
            pass


def evaluate(result, names) -> dict:
    """Evaluate the metrics ``names`` on a RunResult and store them in ``result.metrics``.

    Returns
    -------
    dict
        ``{key: value}`` merged over all metrics; a metric that raised gives
        ``{"<name>_error": message}``.
    """
    info = dict(result.info, name=result.name, status=result.status,
                steps=result.steps, wall_s=result.wall_s)
    out = {}
    for name in names:
        f = get(name)
        try:
            out.update(f(result.data, info) or {})
        except Exception as e:  # noqa: BLE001 - a metric must not lose the run
            out[f"{name}_error"] = f"{type(e).__name__}: {e}"
    result.metrics = out
    return out


@register("final_values")
def final_values(data, info) -> dict:
    """Last recorded value of every column: ``{"final.<comp.var>": value}``."""
    if len(data) == 0:
        return {}
    last = data.iloc[-1]
    return {f"final.{k}": _py(last[k]) for k in data.columns if k != "time"}


@register("extrema")
def extrema(data, info) -> dict:
    """Minimum and maximum of every column: ``{"min.<col>": .., "max.<col>": ..}``."""
    out = {}
    for k in data.columns:
        if k == "time" or len(data) == 0:
            continue
        out[f"min.{k}"] = _py(data[k].min())
        out[f"max.{k}"] = _py(data[k].max())
    return out


def _py(v):
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    return float(v)
