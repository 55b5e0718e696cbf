"""``modelDescription.xml`` (FMI 2.0 and 3.0) and the FMI 3.0 ``buildDescription.xml`` of an
airship FMU, written from its :class:`~airship_casadi.fmi.variables.FmuInterface`.

Causalities: the states are outputs (``initial="exact"``, start values settable before
initialisation), their derivatives locals; controls and wind are continuous inputs (start 0); the
derived outputs are calculated outputs; the parameters are tunable. The model has no events (no
event indicators) and every variable is a real (``Real`` in FMI 2.0, ``Float64`` in FMI 3.0).
Units use the Modelica syntax with their SI base units.
"""

from __future__ import annotations

import datetime
from xml.etree import ElementTree as ET

from ..errors import InputError
from ..version import __version__
from .variables import STEP_NAME, FmuInterface, Variable

__all__ = [
    "FMI_VERSIONS",
    "KINDS",
    "model_description",
    "build_description",
    "BASE_UNITS",
]

#: The FMI versions the export writes.
FMI_VERSIONS = (2, 3)
#: The FMU kinds: model exchange, co-simulation or both in one FMU.
KINDS = ("model-exchange", "co-simulation", "both")

#: SI base-unit exponents of the units the FMU uses (Modelica syntax).
BASE_UNITS: dict[str, dict[str, int]] = {
    "s": {"s": 1},
    "m": {"m": 1},
    "rad": {"rad": 1},
    "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "kg/s": {"kg": 1, "s": -1},
    "1/s": {"s": -1},
    "kg.m2": {"kg": 1, "m": 2},
    "kg/m3": {"kg": 1, "m": -3},
    "m2": {"m": 2},
    "m3": {"m": 3},
    "kg/(N.s)": {"m": -1, "s": 1},
}


def _check(fmi_version: int, kind: str) -> None:
    if fmi_version not in FMI_VERSIONS:
        raise InputError(f"fmi_version must be one of {list(FMI_VERSIONS)}, got {fmi_version!r}")
    if kind not in KINDS:
        raise InputError(f"kind must be one of {list(KINDS)}, got {kind!r}")


def _causality(v: Variable) -> dict[str, str]:
    """causality, variability and initial of a variable."""
    return {
        "time": {"causality": "independent", "variability": "continuous"},
        "state": {"causality": "output", "variability": "continuous", "initial": "exact"},
        "derivative": {"causality": "local", "variability": "continuous", "initial": "calculated"},
        "input": {"causality": "input", "variability": "continuous"},
        "output": {"causality": "output", "variability": "continuous", "initial": "calculated"},
        "parameter": {"causality": "parameter", "variability": "tunable", "initial": "exact"},
    }[v.kind]


def _number(value: float) -> str:
    return repr(float(value))


def model_description(
    fmu: FmuInterface,
    fmi_version: int,
    kind: str,
    model_identifier: str,
    token: str,
    source_files: tuple[str, ...],
) -> str:
    """The ``modelDescription.xml`` text.

    Parameters
    ----------
    fmu : FmuInterface
        The variables.
    fmi_version : int
        2 or 3.
    kind : str
        ``"model-exchange"``, ``"co-simulation"`` or ``"both"``.
    model_identifier : str
        The C identifier naming the binary.
    token : str
        The GUID (FMI 2.0) or instantiation token (FMI 3.0), also compiled into the binary.
    source_files : tuple of str
        The files in ``sources/`` to compile (FMI 2.0 lists them in the description).

    Returns
    -------
    str
    """
    _check(fmi_version, kind)
    fmi2 = fmi_version == 2
    variables = [v for v in fmu.variables if not (fmi2 and v.kind == "time")]
    if kind == "model-exchange":
        variables = [v for v in variables if v.name != STEP_NAME]
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0" if fmi2 else "3.0",
            "modelName": fmu.model.params.name or model_identifier,
            ("guid" if fmi2 else "instantiationToken"): token,
            "description": "Time-varying-mass airship (Waishek, Dogan & Bestaoui, AIAA 2009-735): "
            "6-DOF dynamics about the centre of volume, NED, body axes x forward y right z down",
            "generationTool": f"airship_casadi {__version__}",
            "generationDateAndTime": datetime.datetime.now(datetime.timezone.utc).strftime(
                "%Y-%m-%dT%H:%M:%SZ"
            ),
            "variableNamingConvention": "structured",
            **({"numberOfEventIndicators": "0"} if fmi2 else {}),
        },
    )
    flag = "providesDirectionalDerivative" if fmi2 else "providesDirectionalDerivatives"
    state = "FMUstate" if fmi2 else "FMUState"
    common = {
        "modelIdentifier": model_identifier,
        flag: "true",
        f"canGetAndSet{state}": "true",
        f"canSerialize{state}": "true",
    }
    if fmi2:
        common["canNotUseMemoryManagementFunctions"] = "true"
    if kind in ("model-exchange", "both"):
        completed = "completedIntegratorStepNotNeeded" if fmi2 else "needsCompletedIntegratorStep"
        needed = "true" if fmi2 else "false"
        me = ET.SubElement(root, "ModelExchange", {**common, completed: needed})
        _source_files(me, fmi2, source_files)
    if kind in ("co-simulation", "both"):
        cs = ET.SubElement(
            root, "CoSimulation", {**common, "canHandleVariableCommunicationStepSize": "true"}
        )
        _source_files(cs, fmi2, source_files)
    units = ET.SubElement(root, "UnitDefinitions")
    for unit in sorted({v.unit for v in variables if v.unit}):
        element = ET.SubElement(units, "Unit", {"name": unit})
        if unit in BASE_UNITS:
            ET.SubElement(element, "BaseUnit", {k: str(e) for k, e in BASE_UNITS[unit].items()})
    ET.SubElement(
        root, "DefaultExperiment", {"startTime": "0.0", "stopTime": "5000.0", "tolerance": "1e-06"}
    )
    mv = ET.SubElement(root, "ModelVariables")
    index = {v.name: i + 1 for i, v in enumerate(variables)}
    for v in variables:
        attrs = {"name": v.name, "valueReference": str(v.vr), **_causality(v)}
        if v.description:
            attrs["description"] = v.description
        typed: dict[str, str] = {}
        if v.unit:
            typed["unit"] = v.unit
        if v.minimum is not None:
            typed["min"] = _number(v.minimum)
        if v.start is not None:
            typed["start"] = _number(v.start)
        if v.state is not None:
            state_var = fmu.variable(v.state)
            typed["derivative"] = str(index[state_var.name] if fmi2 else state_var.vr)
        if fmi2:
            ET.SubElement(ET.SubElement(mv, "ScalarVariable", attrs), "Real", typed)
        else:
            ET.SubElement(mv, "Float64", {**attrs, **typed})
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in variables if v.kind in ("state", "output")]
    derivatives = [v for v in variables if v.kind == "derivative"]
    initial = [v for v in variables if v.kind in ("output", "derivative")]
    if fmi2:
        for tag, group in (
            ("Outputs", outputs),
            ("Derivatives", derivatives),
            ("InitialUnknowns", initial),
        ):
            element = ET.SubElement(structure, tag)
            for v in group:
                ET.SubElement(element, "Unknown", {"index": str(index[v.name])})
    else:
        for tag, group in (
            ("Output", outputs),
            ("ContinuousStateDerivative", derivatives),
            ("InitialUnknown", initial),
        ):
            for v in group:
                ET.SubElement(structure, tag, {"valueReference": str(v.vr)})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _source_files(parent: ET.Element, fmi2: bool, files: tuple[str, ...]) -> None:
    if fmi2:
        sources = ET.SubElement(parent, "SourceFiles")
        for name in files:
            ET.SubElement(sources, "File", {"name": name})


def build_description(model_identifier: str, source_files: tuple[str, ...]) -> str:
    """The FMI 3.0 ``sources/buildDescription.xml``: the C files to compile (C99, libm).

    Parameters
    ----------
    model_identifier : str
        The C identifier naming the binary.
    source_files : tuple of str
        The files to compile.

    Returns
    -------
    str
    """
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    config = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": model_identifier})
    files = ET.SubElement(config, "SourceFileSet", {"language": "C99"})
    for name in source_files:
        ET.SubElement(files, "SourceFile", {"name": name})
    ET.SubElement(config, "Library", {"name": "m"})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
