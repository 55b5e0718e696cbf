"""The FMU's variables and the CasADi Functions its C code is generated from.

:class:`FmuInterface` describes one airship's FMU: every variable (its name, value reference,
causality, unit, description and start value) and the two Functions compiled into the binary:

* ``fmu_eval(x, v, p) -> (xdot, y)``: the dynamics :attr:`AirshipModel.f` and the derived outputs
  :attr:`AirshipModel.outputs` (flattened), with ``v = [controls; wind]`` and ``p`` the tunable
  parameters;
* ``fmu_fwd(x, v, p, dx, dv) -> (dxdot, dy)``: their exact directional derivatives (forward-mode
  AD) along the seeds ``dx``, ``dv``, behind ``fmi2GetDirectionalDerivative`` /
  ``fmi3GetDirectionalDerivative``.

Names, units and descriptions come from :mod:`airship_casadi.layout` (states, controls, wind) and
from the model's outputs; nothing is addressed by a numeric offset: every block of value
references is laid out in the order of its layout.

Tunable parameters. The SX model holds the airship's parameters as constants. The FMU takes the
same model with a few scalar parameters left symbolic (:meth:`AirshipModel.with_symbolic`, the
mechanism parameter estimation uses too), whose input ``p`` becomes the Function input ``p``: the
rigid mass, the air density (:data:`TUNABLE_SCALARS`), the nineteen aerodynamic coefficients and
each engine's burn rate (:attr:`FmuInterface.parameter_paths`). ``fmu_eval`` merges the terms the
dynamics and the outputs share (706 SX instructions for the AS500, the dynamics alone 744). At
the nominal values the result equals ``model.f`` to round-off (a test checks it); every other
parameter (geometry, inertia, tanks, gravity, added masses …) is fixed at export.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ..errors import InputError
from ..layout import OUTPUT_UNITS
from ..model import OUTPUT_DESCRIPTIONS, AirshipModel, parameter_value
from ..params import AERO_NAMES, AirshipParams
from ..settings import IntegratorOptions

__all__ = [
    "Variable",
    "FmuInterface",
    "TUNABLE_SCALARS",
    "STEP_NAME",
    "DEFAULT_STEP",
    "modelica_unit",
    "PER_CHANNEL",
]

#: The top-level scalar parameters the FMU exposes (name, unit, description; both > 0, as
#: ``AirshipParams`` requires); the aerodynamic coefficients (``aero.<name>``, any finite value)
#: and each engine's burn rate (``engines[i].burn_rate``, >= 0) follow.
TUNABLE_SCALARS: tuple[tuple[str, str, str], ...] = (
    ("rigid_mass", "kg", "mass of the airship without fuel (rigid part)"),
    ("air_density", "kg/m^3", "air density (aerodynamics, added masses, buoyancy)"),
)
#: Name of the co-simulation parameter: the largest RK4 sub-step inside a communication step.
STEP_NAME = "rk4_max_step"
#: Its default (s): the RK4 step of the project's simulator (``IntegratorOptions``).
DEFAULT_STEP = IntegratorOptions().rk4_max_step


def modelica_unit(unit: str) -> str:
    """A layout unit in the Modelica/FMI unit syntax (``m/s^2`` → ``m/s2``, ``kg m^2`` →
    ``kg.m2``).

    Parameters
    ----------
    unit : str
        A unit as :mod:`airship_casadi.layout` writes it.

    Returns
    -------
    str

    Examples
    --------
    >>> modelica_unit("kg m^2"), modelica_unit("kg/(N s)")
    ('kg.m2', 'kg/(N.s)')
    """
    return unit.replace("^", "").replace(" ", ".")


@dataclass(frozen=True)
class Variable:
    """One variable of the FMU.

    Parameters
    ----------
    name : str
        FMI name (structured naming: ``der(theta)``, ``cm[2]``, ``aero.CM4``).
    vr : int
        Value reference.
    kind : str
        ``"time"``, ``"state"``, ``"derivative"``, ``"input"``, ``"output"``, ``"parameter"``.
    unit : str
        Unit, Modelica syntax (``""``: none).
    description : str
        What it is (frames, signs).
    start : float or None
        Start value (states, inputs, parameters), ``None`` for calculated variables.
    state : str or None
        For a derivative, the name of its state.
    minimum : float or None
        Lower bound of a parameter (``None``: any finite value); the FMU refuses a value below
        it, or equal to it when ``strict``.
    strict : bool
        Whether the bound excludes ``minimum`` itself (``> 0`` rather than ``>= 0``).
    """

    name: str
    vr: int
    kind: str
    unit: str
    description: str
    start: float | None = None
    state: str | None = None
    minimum: float | None = None
    strict: bool = False


#: Outputs with one column per tank, engine or ballonet (the family that names the columns):
#: always indexed by it, ``fuel_flow[1]`` even for one tank.
PER_CHANNEL: dict[str, str] = {
    "fuel_cm": "tanks",
    "fuel_cm_dot": "tanks",
    "fuel_cm_ddot": "tanks",
    "fuel_flow": "tanks",
    "thrust": "engines",
    "air_flow": "ballonets",
}
_AXES = ("x", "y", "z")


def _entries(name: str, shape: tuple[int, int], params: AirshipParams) -> list[tuple[str, str]]:
    """(structured name, what it is) of each entry of the output ``name`` of ``shape``, in
    CasADi's column-major order: ``name`` for a scalar, ``name[i]`` for a body-axes vector
    (i = 1, 2, 3: x, y, z) or a row of channels, ``name[i,j]`` for a matrix (row i, column j)."""
    rows, cols = shape
    family = PER_CHANNEL.get(name)
    channels = [c.name for c in getattr(params, family)] if family else []
    if rows * cols == 1 and not family:
        return [(name, "")]
    out = []
    for j in range(cols):
        for i in range(rows):
            if family:
                channel = f"{family[:-1]} {channels[j]!r}"
                label = f"{_AXES[i]} component, {channel}" if rows == 3 else channel
                index = f"{i + 1},{j + 1}" if rows > 1 else f"{j + 1}"
            elif cols == 1:
                label, index = f"{_AXES[i]} component", f"{i + 1}"
            else:
                label, index = f"{_AXES[i]}{_AXES[j]} entry", f"{i + 1},{j + 1}"
            out.append((f"{name}[{index}]", label))
    return out


class FmuInterface:
    """The variables and generated Functions of one airship's FMU.

    Parameters
    ----------
    model : AirshipModel
        The model exported (its parameters, layout and term switches).
    x0 : array_like, optional
        Start values of the states (``model.state_names``; SI, rad); default
        ``model.hover_state()`` (level hover at 20 m, nominal fuel).

    Examples
    --------
    >>> from airship_casadi import AirshipModel, AirshipParams
    >>> fmu = FmuInterface(AirshipModel(AirshipParams.as500()))
    >>> [v.name for v in fmu.of_kind("state")][4:6], fmu.variable("der(theta)").unit
    (['theta', 'psi'], 'rad/s')
    >>> fmu.variable("aero.CM4").start
    0.1291
    """

    def __init__(self, model: AirshipModel, x0=None):
        if not isinstance(model, AirshipModel):
            raise InputError(f"model must be an AirshipModel, got {type(model).__name__}")
        self.model = model
        self.x0 = model.hover_state() if x0 is None else model.check_state(x0)
        lay = model.layout
        rows = self._parameter_rows(model.params)
        #: (FMI name, unit, description, (minimum, strict)) of each tunable parameter.
        self.parameters: tuple[tuple, ...] = tuple(r[:2] + r[3:] for r in rows)
        #: Their paths in the parameters (:func:`~airship_casadi.model.parameter_value`), in
        #: input order: the ``symbolic`` of the model the Functions are built from.
        self.parameter_paths: tuple[str, ...] = tuple(r[2] for r in rows)
        out: list[Variable] = [Variable("time", 0, "time", "s", "simulation time")]

        def add(kind, name, unit, description, start=None, state=None, bound=(None, False)):
            vr = len(out)
            out.append(
                Variable(name, vr, kind, modelica_unit(unit), description, start, state, *bound)
            )

        for name, value in zip(lay.state.names, self.x0):
            add("state", name, lay.state.units[name], lay.state.descriptions[name], float(value))
        for name in lay.state.names:
            unit = lay.state.units[name]
            rate = f"{unit}^2" if unit.endswith("/s") else f"{unit}/s"
            add("derivative", f"der({name})", rate, f"rate of {name}", state=name)
        for layout in (lay.control, lay.wind):
            for name in layout.names:
                add("input", name, layout.units[name], layout.descriptions[name], 0.0)
        fn = model.outputs
        for i, name in enumerate(model.output_names):
            shape = (fn.size1_out(i), fn.size2_out(i))
            for entry, what in _entries(name, shape, model.params):
                doc = OUTPUT_DESCRIPTIONS[name]
                text = f"{doc}: {what}" if what else doc
                add("output", entry, OUTPUT_UNITS[name], text)
        for (name, unit, description, bound), value in zip(self.parameters, self.parameter_values):
            add("parameter", name, unit, description, float(value), bound=bound)
        add(
            "parameter",
            STEP_NAME,
            "s",
            "co-simulation only: largest RK4 sub-step inside a communication step",
            DEFAULT_STEP,
            bound=(0.0, True),
        )
        self.variables: tuple[Variable, ...] = tuple(out)
        self._by_name = {v.name: v for v in self.variables}

    # ------------------------------------------------------------------ lookup
    def of_kind(self, kind: str) -> tuple[Variable, ...]:
        """The variables of one ``kind`` (``"state"``, ``"input"`` …), in value-reference order."""
        return tuple(v for v in self.variables if v.kind == kind)

    def variable(self, name: str) -> Variable:
        """The variable called ``name``; :class:`~airship_casadi.errors.InputError` if none."""
        try:
            return self._by_name[name]
        except KeyError:
            raise InputError(f"the FMU has no variable {name!r}") from None

    def first_vr(self, kind: str) -> int:
        """Value reference of the first variable of ``kind`` (the blocks are contiguous)."""
        block = self.of_kind(kind)
        return block[0].vr if block else len(self.variables)

    @property
    def sizes(self) -> dict[str, int]:
        """Numbers of states, inputs (controls and wind), outputs and tunable parameters."""
        return {
            "nx": self.model.nx,
            "nv": self.model.nu + self.model.nw,
            "ny": len(self.of_kind("output")),
            "np": len(self.parameters),
        }

    # ------------------------------------------------------------------ parameters
    @staticmethod
    def _parameter_rows(params: AirshipParams) -> list[tuple]:
        """(FMI name, unit, path, description, (minimum, strict)) of every tunable parameter, in
        input order; the bounds are those of :class:`~airship_casadi.params.AirshipParams`."""
        rows = [(n, u, n, d, (0.0, True)) for n, u, d in TUNABLE_SCALARS]
        for name in AERO_NAMES:
            force = name[1] in "XYZ"
            what = f"dimensional {'force' if force else 'moment'} coefficient {name} of Eq. (42)"
            unit = "m^2" if force else "m^3"
            rows.append((f"aero.{name}", unit, f"aero.{name}", what, (None, False)))
        for i, e in enumerate(params.engines):
            rows.append(
                (
                    f"engines[{i + 1}].burn_rate",
                    "kg/(N s)",
                    f"engines.{i}.burn_rate",
                    f"fuel flow per unit thrust of engine {e.name!r}",
                    (0.0, False),
                )
            )
        return [(n, modelica_unit(u), *rest) for n, u, *rest in rows]

    @property
    def parameter_values(self) -> np.ndarray:
        """The nominal values of the tunable parameters (the model's)."""
        return np.array([parameter_value(self.model.params, p) for p in self.parameter_paths])

    # ------------------------------------------------------------------ Functions
    @cached_property
    def functions(self) -> tuple[ca.Function, ca.Function]:
        """``(fmu_eval, fmu_fwd)``, see the module docstring."""
        m = self.model
        x = ca.SX.sym("x", m.nx)
        v = ca.SX.sym("v", m.nu + m.nw)
        p = ca.SX.sym("p", len(self.parameter_paths))
        symbolic = m.with_symbolic(self.parameter_paths)
        u, w = ca.vertsplit(v, [0, m.nu, m.nu + m.nw])
        y = ca.vertcat(*(ca.vec(o) for o in symbolic.outputs(x, u, w, p)))
        # one graph: the two Functions' shared terms (flow angles, masses, CM ...) merged
        xdot, y = ca.cse([symbolic.f(x, u, w, p), y])
        # dense outputs: the C code reads every entry (structural zeros included)
        fmu_eval = ca.Function(
            "fmu_eval", [x, v, p], [ca.densify(xdot), ca.densify(y)], ["x", "v", "p"], ["xdot", "y"]
        )
        dx, dv = ca.SX.sym("dx", m.nx), ca.SX.sym("dv", m.nu + m.nw)
        z, dz = ca.vertcat(x, v), ca.vertcat(dx, dv)
        both = ca.vertcat(xdot, y)
        d = ca.jtimes(both, z, dz)
        fmu_fwd = ca.Function(
            "fmu_fwd",
            [x, v, p, dx, dv],
            [ca.densify(d[: m.nx]), ca.densify(d[m.nx :])],
            ["x", "v", "p", "dx", "dv"],
            ["dxdot", "dy"],
        )
        return fmu_eval, fmu_fwd
