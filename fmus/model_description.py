"""``modelDescription.xml`` (FMI 2.0 Co-Simulation) generated from a Block.

Variables come from :func:`fmus.layout.fmu_variables`: parameters are
``causality="parameter" variability="fixed"``; inputs ``continuous`` (``discrete`` for
Integer); outputs ``initial="calculated"``; states ``causality="local"`` read-only.
``ModelStructure/Outputs`` lists for each output the inputs it depends on directly
(:meth:`models.block.Block.feedthrough`); ``InitialUnknowns`` lists the inputs and
parameters the output depends on at initialisation, read off the sparsity of
``output(t0, init(t0, u, p), u, p)``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import casadi as ca

from models.block import Block

from .layout import FmuVariable, fmu_variables
from .units import BASE_UNITS, display_factor, parse_unit

__all__ = ["GUID_PLACEHOLDER", "LOG_CATEGORIES", "model_description", "initial_dependencies"]

#: Replaced by the content-hash GUID once all sources are known (see fmus.build).
GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"

#: Log categories of the wrapper (order and names as in c/fmi2_wrapper.c).
LOG_CATEGORIES = (
    ("logStatusError", "Errors: the reason of every fmi2Error (always on)."),
    ("logStatusWarning", "Warnings."),
    ("logCalls", "A trace of the FMI calls (debug logging)."),
)


def _num(x: float) -> str:
    return repr(float(x))


def initial_dependencies(block: Block) -> dict[str, tuple[list[str], list[str]]]:
    """Inputs and parameters each output depends on at initialisation (structural).

    Returns
    -------
    dict
        ``{output name: (input names, parameter names)}``.
    """
    t = ca.MX.sym("t")
    u = ca.MX.sym("u", len(block.inputs))
    p = ca.MX.sym("p", len(block.parameters))
    y0 = block.output(t, block.init(t, u, p), u, p)
    deps = {y.name: ([], []) for y in block.outputs}
    for k, (sym, variables) in enumerate(((u, block.inputs), (p, block.parameters))):
        if not variables or not block.outputs:
            continue
        sp = ca.jacobian_sparsity(y0, sym)
        for r, c in zip(*sp.get_triplet()):
            deps[block.outputs[r].name][k].append(variables[c].name)
    for name, (du, dp) in deps.items():
        deps[name] = ([v.name for v in block.inputs if v.name in du],
                      [v.name for v in block.parameters if v.name in dp])
    return deps


def _unit_definitions(variables: tuple[FmuVariable, ...]) -> ET.Element:
    units: dict[str, set[str]] = {}
    for v in variables:
        if v.is_integer:
            continue  # FMI 2.0 Integer variables carry no unit
        units.setdefault(v.variable.unit, set())
        if v.variable.display_unit:
            units[v.variable.unit].add(v.variable.display_unit)
    root = ET.Element("UnitDefinitions")
    for name in sorted(units):
        si = parse_unit(name)
        unit = ET.SubElement(root, "Unit", name=name)
        base = ET.SubElement(unit, "BaseUnit")
        for b, e in zip(BASE_UNITS, si.exponents):
            if e:
                base.set(b, str(e))
        if si.factor != 1.0:
            base.set("factor", _num(si.factor))
        for d in sorted(units[name]):
            ET.SubElement(unit, "DisplayUnit", name=d, factor=_num(display_factor(name, d)))
    return root


def _scalar_variable(v: FmuVariable) -> ET.Element:
    var = v.variable
    attrs = {"name": v.name, "valueReference": str(v.vr), "description": var.description}
    integer = v.is_integer
    if v.kind == "time":
        attrs.update(causality="independent", variability="continuous")
    elif v.kind == "parameter":
        attrs.update(causality="parameter", variability="fixed", initial="exact")
    elif v.kind == "input":
        attrs.update(causality="input", variability="discrete" if integer else "continuous")
    elif v.kind == "output":
        attrs.update(causality="output", variability="discrete" if integer else "continuous",
                     initial="calculated")
    else:
        attrs.update(causality="local", variability="discrete" if integer else "continuous",
                     initial="calculated")
    sv = ET.Element("ScalarVariable", attrs)
    typ = {}
    if v.kind in ("parameter", "input"):
        typ["start"] = str(int(var.start)) if integer else _num(var.start)
    if v.kind != "time":
        for key in ("min", "max"):
            val = getattr(var, key)
            if val is not None:
                typ[key] = str(int(val)) if integer else _num(val)
    if not integer:
        typ["unit"] = var.unit
        if var.display_unit:
            typ["displayUnit"] = var.display_unit
    ET.SubElement(sv, "Integer" if integer else "Real", typ)
    return sv


def model_description(block: Block, guid: str = GUID_PLACEHOLDER,
                      source_files: tuple[str, ...] = ()) -> str:
    """Text of ``modelDescription.xml`` for ``block``.

    Parameters
    ----------
    block : models.block.Block
    guid : str
        The FMU's GUID (the build puts a content hash here).
    source_files : tuple of str
        C files under ``sources/`` to compile (``CoSimulation/SourceFiles``).
    """
    variables = fmu_variables(block)
    index = {v.name: v.vr + 1 for v in variables}  # ModelVariables index is 1-based
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": block.name, "guid": guid,
        "description": block.description, "version": block.version,
        "generationTool": "sotm-cosim fmus", "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0"})
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": block.name, "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"})
    if source_files:
        files = ET.SubElement(cs, "SourceFiles")
        for f in source_files:
            ET.SubElement(files, "File", name=f)
    root.append(_unit_definitions(variables))
    cats = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", name=name, description=text)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stepSize=_num(block.max_step))
    mv = ET.SubElement(root, "ModelVariables")
    for v in variables:
        mv.append(ET.Comment(f" index {v.vr + 1} "))
        mv.append(_scalar_variable(v))
    ms = ET.SubElement(root, "ModelStructure")
    if block.outputs:
        direct = block.feedthrough()
        initial = initial_dependencies(block)
        outs = ET.SubElement(ms, "Outputs")
        inits = ET.SubElement(ms, "InitialUnknowns")
        for y in block.outputs:
            dep = sorted(index[n] for n in direct[y.name])
            ET.SubElement(outs, "Unknown", index=str(index[y.name]),
                          dependencies=" ".join(map(str, dep)))
            du, dp = initial[y.name]
            dep0 = sorted(index[n] for n in du + dp)
            ET.SubElement(inits, "Unknown", index=str(index[y.name]),
                          dependencies=" ".join(map(str, dep0)))
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
