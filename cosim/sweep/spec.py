"""The ``[sweep]`` table of a scenario file: distributions, derived quantities, limits.

This module only reads and checks the table's shape (like :mod:`cosim.scenario`
for the rest of the file); :mod:`cosim.sweep.sampling` draws from it.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ScenarioError, UnitError
from ..scenario import Scenario, load_scenario, split_ref
from ..units import UnitTable, parse_quantity, to_seconds

__all__ = ["Distribution", "StartOffset", "Compliance", "SweepSpec", "parse_sweep",
           "load_sweep", "DISTRIBUTIONS", "MODES"]

DISTRIBUTIONS = ("uniform", "normal", "choice")
#: How a drawn number ``x`` becomes the parameter value.
MODES = ("absolute", "offset", "scale")  # x, nominal + x, nominal * (1 + x)
_UNITS = UnitTable()
_KEYS = {"uniform": {"low", "high"}, "normal": {"mean", "sd"}, "choice": {"values"}}


@dataclass(frozen=True)
class Distribution:
    """One uncertain quantity.

    Attributes
    ----------
    name : str
        ``"comp.var"``, a component name (FMU choice) or ``"start_offset.radius"``.
    kind : {"uniform", "normal", "choice"}
    args : tuple
        ``(low, high)`` or ``(mean, sd)`` as numbers in ``unit``; the values of a choice.
    unit : str or None
        Unit of the drawn number (that of ``low``/``mean``); None for a bare number.
    mode : {"absolute", "offset", "scale"}
    weights : tuple or None
        Choice probabilities (normalised).
    """

    name: str
    kind: str
    args: tuple
    unit: str | None = None
    mode: str = "absolute"
    weights: tuple | None = None


@dataclass(frozen=True)
class StartOffset:
    """Derived quantity: the start look direction at ``radius`` around the satellite.

    With the satellite at (sat_az, sat_el) of the beacon, the start is
    ``az = sat_az + radius cos(direction) / cos(sat_el)``, ``el = sat_el + radius
    sin(direction)`` (the paper scenario's four starts), set as the gimbal's
    ``q0_az/q0_el`` and the controller's ``ref_az/ref_el``.
    """

    radius: Distribution
    direction: Distribution
    gimbal: str = "gimbal"
    controller: str = "controller"
    beacon: str = "beacon"


@dataclass(frozen=True)
class Compliance:
    """Limits of the pointing statistics (SI: rad and s)."""

    pointing_limit: float = math.radians(0.2)
    mute_threshold: float = math.radians(0.5)
    mute_within: float = 0.1
    acquire_within: float = 5.0
    error: str = "beacon.pointing_error"
    tx: str = "controller.tx_enable"


@dataclass
class SweepSpec:
    """A whole ``[sweep]`` table.

    Attributes
    ----------
    parameters : list of Distribution
        Over ``"comp.var"`` parameters.
    components : list of Distribution
        Choices of a component's FMU.
    start_offset : StartOffset or None
    seed, samples : int or None
        Defaults for the CLI's ``--seed`` and ``--samples``.
    case : str or None
        Case the samples start from (default: the first).
    noise_seeds : list of str or None
        ``"comp.var"`` integer seeds drawn per sample; None: every ``seed``
        parameter of the scenario's FMUs.
    compliance : Compliance
    raw : dict
        The table as written (its hash identifies the sweep on ``--resume``).
    """

    parameters: list = field(default_factory=list)
    components: list = field(default_factory=list)
    start_offset: StartOffset | None = None
    seed: int | None = None
    samples: int | None = None
    case: str | None = None
    noise_seeds: list | None = None
    compliance: Compliance = field(default_factory=Compliance)
    raw: dict = field(default_factory=dict)

    def distributions(self) -> list[Distribution]:
        """Every distribution, in the order values are reported."""
        derived = [self.start_offset.radius, self.start_offset.direction] if self.start_offset else []
        return [*self.components, *derived, *self.parameters]

    def digest(self) -> str:
        """Short hash of the table as written."""
        text = json.dumps(self.raw, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _number(raw, unit, where):
    """``raw`` (number or quantity string) as a number in ``unit``."""
    try:
        x, u = parse_quantity(raw)
        return _UNITS.convert(x, u, unit) if u is not None and unit is not None else x
    except UnitError as e:
        raise UnitError(f"{where}: {e}") from None


def _distribution(name: str, raw, where: str, mode_allowed=True) -> Distribution:
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where}: expected a table like {{ dist = \"uniform\", "
                            f"low = \"0 deg\", high = \"1 deg\" }}, got {raw!r}")
    kind = raw.get("dist")
    if kind not in DISTRIBUTIONS:
        raise ScenarioError(f"{where}: dist must be one of {DISTRIBUTIONS}, got {kind!r}")
    allowed = _KEYS[kind] | {"dist"} | ({"mode"} if mode_allowed else set()) | (
        {"weights"} if kind == "choice" else set())
    extra = set(raw) - allowed
    missing = _KEYS[kind] - set(raw)
    if extra or missing:
        raise ScenarioError(f"{where}: a {kind} distribution takes {sorted(allowed)}; "
                            + (f"unknown {sorted(extra)}" if extra else f"missing {sorted(missing)}"))
    mode = raw.get("mode", "absolute")
    if mode not in MODES:
        raise ScenarioError(f"{where}: mode must be one of {MODES}, got {mode!r}")
    if kind == "choice":
        values = raw["values"]
        if not isinstance(values, list) or not values:
            raise ScenarioError(f"{where}: values must be a non-empty array")
        weights = raw.get("weights")
        if weights is not None:
            if (not isinstance(weights, list) or len(weights) != len(values)
                    or any(not isinstance(w, (int, float)) or w < 0 for w in weights)
                    or sum(weights) <= 0):
                raise ScenarioError(f"{where}: weights must be {len(values)} numbers >= 0")
            weights = tuple(w / sum(weights) for w in weights)
        if mode != "absolute":
            raise ScenarioError(f"{where}: a choice is absolute (no mode)")
        return Distribution(name, kind, tuple(values), None, mode, weights)
    first, second = sorted(_KEYS[kind], key=("low", "mean", "high", "sd").index)
    unit = parse_quantity(raw[first])[1]
    if unit is None and isinstance(raw[second], str):
        unit = parse_quantity(raw[second])[1]  # "0" and "5 deg": both in deg
    a, b = _number(raw[first], unit, f"{where}.{first}"), _number(raw[second], unit,
                                                                  f"{where}.{second}")
    if kind == "uniform" and not b >= a:
        raise ScenarioError(f"{where}: high must be >= low")
    if kind == "normal" and not b >= 0:
        raise ScenarioError(f"{where}: sd must be >= 0")
    return Distribution(name, kind, (a, b), unit, mode)


def _compliance(raw: dict) -> Compliance:
    where = "sweep.compliance"
    allowed = {"pointing_limit", "mute_threshold", "mute_within", "acquire_within",
               "error", "tx"}
    if set(raw) - allowed:
        raise ScenarioError(f"{where}: unknown key {sorted(set(raw) - allowed)[0]!r}; "
                            f"allowed: {sorted(allowed)}")
    d = Compliance()
    angle = {k: _number(raw[k], "rad", f"{where}.{k}") for k in ("pointing_limit",
                                                                  "mute_threshold") if k in raw}
    times = {k: to_seconds(raw[k], f"{where}.{k}") for k in ("mute_within", "acquire_within")
             if k in raw}
    for k in ("error", "tx"):
        if k in raw:
            split_ref(raw[k], f"{where}.{k}: ")
    return Compliance(angle.get("pointing_limit", d.pointing_limit),
                      angle.get("mute_threshold", d.mute_threshold),
                      times.get("mute_within", d.mute_within),
                      times.get("acquire_within", d.acquire_within),
                      raw.get("error", d.error), raw.get("tx", d.tx))


def parse_sweep(table: dict, scenario: Scenario) -> SweepSpec:
    """A :class:`SweepSpec` from the ``[sweep]`` table, checked against the scenario.

    Raises
    ------
    ScenarioError
        Unknown key, component or distribution shape (named).
    """
    if not isinstance(table, dict):
        raise ScenarioError("sweep must be a table")
    allowed = {"seed", "samples", "case", "noise_seeds", "parameters", "components",
               "start_offset", "compliance"}
    if set(table) - allowed:
        raise ScenarioError(f"sweep: unknown key {sorted(set(table) - allowed)[0]!r}; "
                            f"allowed: {sorted(allowed)}")
    for k in ("seed", "samples"):
        v = table.get(k)
        if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < 0):
            raise ScenarioError(f"sweep.{k} must be an integer >= 0, got {v!r}")
    comps = scenario.components
    params = []
    for ref, raw in dict(table.get("parameters", {})).items():
        cname, _ = split_ref(ref, "sweep.parameters: ")
        if cname not in comps:
            from ..errors import did_you_mean
            raise ScenarioError("sweep.parameters: " + did_you_mean(cname, comps, "component"))
        params.append(_distribution(ref, raw, f"sweep.parameters.{ref!r}"))
    choices = []
    for cname, raw in dict(table.get("components", {})).items():
        if cname not in comps:
            from ..errors import did_you_mean
            raise ScenarioError("sweep.components: " + did_you_mean(cname, comps, "component"))
        d = _distribution(cname, raw, f"sweep.components.{cname}", mode_allowed=False)
        if d.kind != "choice" or not all(isinstance(v, str) for v in d.args):
            raise ScenarioError(f"sweep.components.{cname}: must be a choice of FMU names")
        choices.append(d)
    start = None
    if "start_offset" in table:
        raw = table["start_offset"]
        keys = {"radius", "direction", "gimbal", "controller", "beacon"}
        if not isinstance(raw, dict) or set(raw) - keys or not {"radius", "direction"} <= set(raw):
            raise ScenarioError("sweep.start_offset: needs radius and direction "
                                "distributions (optional gimbal, controller, beacon names)")
        names = {k: raw.get(k, k) for k in ("gimbal", "controller", "beacon")}
        for k, v in names.items():
            if v not in comps:
                raise ScenarioError(f"sweep.start_offset.{k}: no component {v!r}")
        dists = {k: _distribution(f"start_offset.{k}", raw[k], f"sweep.start_offset.{k}",
                                  mode_allowed=False) for k in ("radius", "direction")}
        for d in dists.values():
            if d.kind == "choice":
                if not all(isinstance(v, (int, float, str)) for v in d.args):
                    raise ScenarioError(f"sweep.{d.name}: choices must be angles")
            elif _UNITS.unit(d.unit).dims != _UNITS.unit("rad").dims:
                raise ScenarioError(f"sweep.{d.name}: needs an angle unit (\"deg\"), got "
                                    f"{d.unit!r}")
        start = StartOffset(dists["radius"], dists["direction"], **names)
    seeds = table.get("noise_seeds")
    if seeds is not None:
        if not isinstance(seeds, list):
            raise ScenarioError("sweep.noise_seeds must be an array of 'comp.var'")
        for s in seeds:
            split_ref(s, "sweep.noise_seeds: ")
    case = table.get("case")
    if case is not None:
        scenario.case(str(case))
    return SweepSpec(params, choices, start, table.get("seed"), table.get("samples"),
                     None if case is None else str(case), seeds,
                     _compliance(dict(table.get("compliance", {}))), dict(table))


def load_sweep(path) -> tuple[Scenario, SweepSpec]:
    """The scenario and its sweep table from a scenario file (a path or built-in name).

    Raises
    ------
    ScenarioError
        No ``[sweep]`` table, or an invalid one.
    """
    from ..scenario import find_scenario
    p = find_scenario(path)
    scenario = load_scenario(p)
    if Path(p).suffix.lower() != ".toml":
        raise ScenarioError(f"{p}: a sweep needs a .toml scenario with a [sweep] table")
    with open(p, "rb") as f:
        doc = tomllib.load(f)
    if "sweep" not in doc:
        raise ScenarioError(f"{p}: no [sweep] table (see cosim.sweep for its format)")
    return scenario, parse_sweep(doc["sweep"], scenario)
