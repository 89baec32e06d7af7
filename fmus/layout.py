"""Value-reference layout of a Block as an FMU: one table every generator reads.

The FMU's variables are, in this order (value reference = position, ModelVariables
index = position + 1):

* ``time`` (vr 0, causality independent),
* the parameters, the inputs, the outputs,
* the states, exposed read-only as ``state.<name>`` (causality local).

The C description header, ``modelDescription.xml``, the documentation page and the
tests all take the value references from :func:`fmu_variables`, so they cannot drift.
"""

from __future__ import annotations

from dataclasses import dataclass

from models.block import Block, Variable

__all__ = ["FmuVariable", "KINDS", "fmu_variables", "value_references", "STATE_PREFIX"]

#: Kinds in layout order; the C wrapper's VariableKind enum has the same order.
KINDS = ("time", "parameter", "input", "output", "state")

#: Name prefix of the exposed states (they may share a name with an output).
STATE_PREFIX = "state."

_TIME = Variable("time", "s", "Simulation time.", 0.0)


@dataclass(frozen=True)
class FmuVariable:
    """One scalar FMU variable.

    Attributes
    ----------
    vr : int
        Value reference.
    name : str
        FMI variable name.
    kind : str
        One of :data:`KINDS`.
    index : int
        Position in the block's ``p``, ``u``, ``y`` or ``x`` vector (0 for time).
    variable : models.block.Variable
        Unit, description, start, range, display unit and type.
    """

    vr: int
    name: str
    kind: str
    index: int
    variable: Variable

    @property
    def is_integer(self) -> bool:
        return self.variable.type == "Integer"


def fmu_variables(block: Block) -> tuple[FmuVariable, ...]:
    """All FMU variables of ``block`` in value-reference order."""
    if "fmu_variables" in block._cache:
        return block._cache["fmu_variables"]
    out = [FmuVariable(0, "time", "time", 0, _TIME)]
    groups = (("parameter", block.parameters), ("input", block.inputs),
              ("output", block.outputs), ("state", block.states))
    for kind, variables in groups:
        for i, v in enumerate(variables):
            name = STATE_PREFIX + v.name if kind == "state" else v.name
            out.append(FmuVariable(len(out), name, kind, i, v))
    names = [v.name for v in out]
    if len(set(names)) != len(names):
        raise ValueError(f"{block.name}: FMU variable names are not unique: {names}")
    block._cache["fmu_variables"] = tuple(out)
    return block._cache["fmu_variables"]


def value_references(block: Block) -> dict[str, int]:
    """``{variable name: value reference}`` of the FMU built from ``block``."""
    return {v.name: v.vr for v in fmu_variables(block)}
