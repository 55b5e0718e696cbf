"""The layout of the model's vectors — state, control and wind — written once, here.

A :class:`Layout` names the entries of one vector in order, with their SI units and
descriptions, and *groups* of entries (``position``, ``fuel``, ``longitudinal`` …). Code
everywhere else looks entries up by name (``layout.index("theta")``, ``layout.slice("fuel")``,
``layout.split(x)["q"]``) and never by a numeric offset, so adding an entry cannot silently shift
another module's indices.

:func:`system_layout` builds the three layouts of one airship from its parameters
(:class:`SystemLayout`):

* **state** ``x = [x, y, z, phi, theta, psi, u, v, w, p, q, r, m_fuel_1 … m_fuel_k,
  m_air_1 … m_air_b]``: position of the CV (NED, m), ZYX Euler angles (rad), velocity of the CV
  relative to the air (body axes, m/s), body rates (rad/s), one fuel mass per tank (kg, in the
  order of ``params.tanks``), then the air mass of each ballonet (kg, in the order of
  ``params.ballonets``; none for an airship without ballonets);
* **control** ``u = [T_main (N), T_tail (N), gamma (rad), delta_e (rad), delta_r (rad),
  pump_1 … pump_n, blower_1, valve_1, … blower_b, valve_b]``: the five standard controls, then
  the mass flows (kg/s) — the pump flow of each fuel transfer line (``params.transfer_lines``;
  > 0 moves fuel from its ``from_tank`` to its ``to_tank``), the blower (air in, >= 0) and valve
  (air out, >= 0) flows of each ballonet;
* **wind** ``[Wx, Wy, Wz (m/s), dWx, dWy, dWz (m/s^2)]``, NED; a model with the wind gradient
  over the hull (``AirshipModel(..., hull_gradient=True)``) also takes the gradient
  ``dWx_dx, dWx_dy, dWx_dz, dWy_dx, … dWz_dz`` (1/s, ``dWi_dj = ∂W_i/∂p_j``, NED, row by row).

Groups of the state: ``position``, ``attitude``, ``velocity``, ``rates`` (each three entries),
``rigid`` (the twelve rigid-body states), ``fuel`` (the tank masses), ``air`` (the ballonet air
masses), ``mass`` (fuel and air), ``heading`` (psi), ``longitudinal`` (x, z, theta, u, w, q) and
``lateral`` (y, phi, psi, v, p, r). Groups of the control: ``standard`` (the five above),
``longitudinal`` (T_main, gamma, delta_e), ``lateral`` (T_tail, delta_r), ``pumps``,
``blowers``, ``valves`` and ``flows`` (all mass flows); of the wind: ``velocity``, ``rate``,
``longitudinal`` (Wx, Wz and their rates), ``lateral`` (Wy, dWy) and ``gradient`` (the nine
gradient entries, empty without the hull gradient). A group may be empty (an airship without
ballonets has no ``air`` entries).

The families of indexed entries (fuel and air masses, pump, blower and valve flows) are listed
once, in :data:`FAMILIES`; :func:`system_layout` sizes them from the airship's parameters and every
module that reads the vectors by name follows.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from .errors import InputError, StateError
from .validation import is_number, numeric_array

__all__ = [
    "Layout",
    "SystemLayout",
    "system_layout",
    "state_layout",
    "CONTROL_LAYOUT",
    "WIND_LAYOUT",
    "wind_layout",
    "STANDARD_LAYOUT",
    "FAMILIES",
    "RIGID_STATE_NAMES",
    "CONTROL_NAMES",
    "WIND_NAMES",
    "OUTPUT_UNITS",
    "control_layout",
    "family_name",
    "fuel_state_name",
    "names_in",
    "state_group",
    "unit",
]

#: The rigid-body states, (name, unit, description), in order.
_RIGID = (
    ("x", "m", "north position of the CV (NED)"),
    ("y", "m", "east position of the CV (NED)"),
    ("z", "m", "down position of the CV (NED); altitude = -z"),
    ("phi", "rad", "roll angle (ZYX Euler)"),
    ("theta", "rad", "pitch angle (ZYX Euler)"),
    ("psi", "rad", "yaw angle (ZYX Euler)"),
    ("u", "m/s", "body-x velocity of the CV relative to the air"),
    ("v", "m/s", "body-y velocity of the CV relative to the air"),
    ("w", "m/s", "body-z velocity of the CV relative to the air"),
    ("p", "rad/s", "body-x angular rate"),
    ("q", "rad/s", "body-y angular rate"),
    ("r", "rad/s", "body-z angular rate"),
)
_CONTROLS = (
    ("T_main", "N", "main (gondola) propeller thrust"),
    ("T_tail", "N", "tail propeller thrust along body y"),
    ("gamma", "rad", "tilt angle of the main propellers in the body x-z plane"),
    ("delta_e", "rad", "elevator deflection"),
    ("delta_r", "rad", "rudder deflection"),
)
_WIND = (
    ("Wx", "m/s", "wind velocity, north"),
    ("Wy", "m/s", "wind velocity, east"),
    ("Wz", "m/s", "wind velocity, down"),
    ("dWx", "m/s^2", "wind acceleration, north"),
    ("dWy", "m/s^2", "wind acceleration, east"),
    ("dWz", "m/s^2", "wind acceleration, down"),
)

_NED = "xyz"
#: The wind gradient over the hull, ∂W_i/∂p_j (NED), row by row.
_WIND_GRADIENT = tuple(
    (f"dW{i}_d{j}", "1/s", f"wind gradient, d W{i} / d {j} (NED)") for i in _NED for j in _NED
)

RIGID_STATE_NAMES: tuple[str, ...] = tuple(n for n, _, _ in _RIGID)
CONTROL_NAMES: tuple[str, ...] = tuple(n for n, _, _ in _CONTROLS)
WIND_NAMES: tuple[str, ...] = tuple(n for n, _, _ in _WIND)

#: Units of the model's derived outputs (``AirshipModel.outputs``), by output name.
OUTPUT_UNITS: dict[str, str] = {
    "airspeed": "m/s",
    "alpha": "rad",
    "beta": "rad",
    "altitude": "m",
    "total_mass": "kg",
    "cm": "m",
    "inertia": "kg m^2",
    "fuel_cm": "m",
    "fuel_cm_dot": "m/s",
    "fuel_cm_ddot": "m/s^2",
    "fuel_flow": "kg/s",
    "air_flow": "kg/s",
    "thrust": "N",
    "air_density": "kg/m^3",
}

#: The families of indexed entries: family -> (name prefix, unit, description of entry ``i``).
#: Entry ``i`` (1-based) of a family is called ``prefix + str(i)``; ``fuel`` and ``air`` are
#: states, the others controls.
FAMILIES: dict[str, tuple[str, str, str]] = {
    "fuel": ("m_fuel_", "kg", "fuel mass in tank {i}"),
    "air": ("m_air_", "kg", "air mass in ballonet {i}"),
    "pumps": ("pump_", "kg/s", "fuel flow of transfer line {i}, from its from_tank to its to_tank"),
    "blowers": ("blower_", "kg/s", "air flow into ballonet {i} (blower, >= 0)"),
    "valves": ("valve_", "kg/s", "air flow out of ballonet {i} (valve, >= 0)"),
}


def family_name(family: str, j: int) -> str:
    """Name of entry ``j`` (0-based) of the indexed family ``family`` (see :data:`FAMILIES`).

    Parameters
    ----------
    family : str
        ``"fuel"``, ``"air"``, ``"pumps"``, ``"blowers"`` or ``"valves"``.
    j : int
        0-based index (tank, ballonet or transfer line).

    Returns
    -------
    str
        E.g. ``"m_air_2"`` for ``("air", 1)``, ``"pump_1"`` for ``("pumps", 0)``.
    """
    return f"{FAMILIES[family][0]}{j + 1}"


def _family(family: str, n: int) -> tuple[tuple[str, str, str], ...]:
    _, unit_, what = FAMILIES[family]
    return tuple((family_name(family, j), unit_, what.format(i=j + 1)) for j in range(int(n)))


def _family_of(name: str) -> tuple[str, int] | None:
    """``(family, 1-based index)`` of an indexed entry name, ``None`` for any other name."""
    for family, (prefix, _, _) in FAMILIES.items():
        tail = name[len(prefix) :]
        if name.startswith(prefix) and tail.isdigit() and not tail.startswith("0"):
            return family, int(tail)
    return None


def fuel_state_name(j: int) -> str:
    """Name of the fuel-mass state of tank ``j`` (0-based index → ``m_fuel_{j+1}``).

    Parameters
    ----------
    j : int
        0-based tank index.

    Returns
    -------
    str
        The state name, e.g. ``"m_fuel_1"`` for ``j = 0``.
    """
    return family_name("fuel", j)


class Layout:
    """The entries of one vector (state, control or wind): names in order, units, groups.

    Parameters
    ----------
    kind : str
        What the vector is (``"state"``, ``"control"``, ``"wind"``); names it in messages.
    entries : sequence of (name, unit, description)
        The entries in vector order (SI units).
    groups : mapping group -> names
        Named subsets of the entries (each listed in vector order).

    Examples
    --------
    >>> from airship_casadi.layout import CONTROL_LAYOUT
    >>> CONTROL_LAYOUT.index("delta_e")
    3
    >>> CONTROL_LAYOUT.vector(T_main=20.0).tolist()
    [20.0, 0.0, 0.0, 0.0, 0.0]
    >>> CONTROL_LAYOUT.group("lateral")
    ('T_tail', 'delta_r')
    """

    def __init__(
        self,
        kind: str,
        entries: Sequence[tuple[str, str, str]],
        groups: Mapping[str, Sequence[str]] | None = None,
    ):
        self.kind = str(kind)
        self.names: tuple[str, ...] = tuple(n for n, _, _ in entries)
        if len(set(self.names)) != len(self.names):
            raise InputError(f"{kind} layout: names must be unique, got {list(self.names)}")
        self.units: dict[str, str] = {n: u for n, u, _ in entries}
        self.descriptions: dict[str, str] = {n: d for n, _, d in entries}
        self._index = {n: i for i, n in enumerate(self.names)}
        self.groups: dict[str, tuple[str, ...]] = {}
        for group, members in (groups or {}).items():
            unknown = [m for m in members if m not in self._index]
            if unknown:
                raise InputError(f"{kind} layout: group {group!r} names unknown entries {unknown}")
            self.groups[group] = tuple(sorted(members, key=self._index.__getitem__))

    # ------------------------------------------------------------------ container protocol
    def __len__(self) -> int:
        return len(self.names)

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Layout) and (self.kind, self.names) == (other.kind, other.names)

    def __hash__(self) -> int:
        return hash((self.kind, self.names))

    def __repr__(self) -> str:
        return f"Layout({self.kind!r}, {list(self.names)})"

    @property
    def size(self) -> int:
        """Number of entries."""
        return len(self.names)

    # ------------------------------------------------------------------ lookup
    def index(self, name: str) -> int:
        """Position of the entry ``name``; :class:`~airship_casadi.errors.InputError` (a
        :class:`~airship_casadi.errors.StateError` for the state) naming the entries if there is
        none."""
        try:
            return self._index[name]
        except (KeyError, TypeError):
            error = StateError if self.kind == "state" else InputError
            raise error(
                f"unknown {self.kind} {name!r}; {self.kind}s are {list(self.names)}"
            ) from None

    def group(self, name: str) -> tuple[str, ...]:
        """The entry names of the group ``name``, in vector order."""
        try:
            return self.groups[name]
        except KeyError:
            raise InputError(
                f"unknown {self.kind} group {name!r}; groups are {sorted(self.groups)}"
            ) from None

    def names_of(self, *keys: str) -> tuple[str, ...]:
        """Entry names for ``keys``, each an entry name or a group name, in the order given
        (groups expanded in vector order, repeats dropped)."""
        out: list[str] = []
        for key in keys:
            members = self.groups[key] if key in self.groups else (self.names[self.index(key)],)
            out += [m for m in members if m not in out]
        return tuple(out)

    def indices(self, *keys: str) -> list[int]:
        """Positions of :meth:`names_of` ``keys`` (entry or group names)."""
        return [self._index[n] for n in self.names_of(*keys)]

    def slice(self, group: str) -> slice:
        """The contiguous ``slice`` of the group ``group`` (an error if it is not contiguous)."""
        idx = [self._index[n] for n in self.group(group)]
        if not idx or idx != list(range(idx[0], idx[0] + len(idx))):
            raise InputError(f"{self.kind} group {group!r} is not contiguous; use indices()")
        return slice(idx[0], idx[-1] + 1)

    def unit(self, name: str) -> str:
        """SI unit of the entry ``name``."""
        return self.units[self.names[self.index(name)]]

    # ------------------------------------------------------------------ vectors
    def zeros(self) -> np.ndarray:
        """A zero vector of this layout, shape ``(size,)``."""
        return np.zeros(self.size)

    def vector(self, values: Mapping[str, float] | None = None, /, **named: float) -> np.ndarray:
        """A vector from entry values by name (``values`` and/or keywords); the others are zero.

        Unknown names raise :class:`~airship_casadi.errors.InputError`."""
        merged = {**(values or {}), **named}
        out = self.zeros()
        for name, value in merged.items():
            i = self.index(name)
            if not is_number(value):
                error = StateError if self.kind == "state" else InputError
                raise error(f"{self.kind} {name} must be a real number, got {value!r}")
            out[i] = value
        return out

    def split(self, v: Any) -> dict[str, Any]:
        """The entries of ``v`` by name: a NumPy vector gives floats, a CasADi vector its
        elements."""
        if isinstance(v, (ca.SX, ca.MX, ca.DM)):
            if v.numel() != self.size:
                raise InputError(
                    f"{self.kind} vector must have {self.size} entries, got {v.numel()}"
                )
            return {n: v[i] for i, n in enumerate(self.names)}
        arr = np.asarray(v, dtype=float).ravel()
        if arr.size != self.size:
            raise InputError(f"{self.kind} vector must have {self.size} entries, got {arr.size}")
        return {n: float(arr[i]) for i, n in enumerate(self.names)}

    def compose(self, parts: Mapping[str, Any]) -> ca.SX | ca.MX | ca.DM:
        """A CasADi column vector from ``parts``, one expression per group or entry name, that
        together cover every entry exactly once; assembled in vector order."""
        pieces: dict[int, Any] = {}
        for key, expr in parts.items():
            idx = self.indices(key)
            col = ca.vec(expr) if isinstance(expr, (ca.SX, ca.MX, ca.DM)) else ca.DM(expr)
            if col.numel() != len(idx):
                raise InputError(
                    f"{self.kind} part {key!r} must have {len(idx)} entries, got {col.numel()}"
                )
            for j, i in enumerate(idx):
                if i in pieces:
                    raise InputError(f"{self.kind} entry {self.names[i]!r} given twice")
                pieces[i] = col[j]
        missing = [self.names[i] for i in range(self.size) if i not in pieces]
        if missing:
            raise InputError(f"{self.kind} parts leave out {missing}")
        return ca.vertcat(*(pieces[i] for i in range(self.size)))

    def check(self, v: Any, what: str | None = None) -> np.ndarray:
        """``v`` as a flat float vector of this layout: its length and finiteness are checked.

        Parameters
        ----------
        v : array_like
            The vector.
        what : str, optional
            Its name in messages (default the layout's kind).

        Returns
        -------
        numpy.ndarray
            Shape ``(size,)``.
        """
        what = what or self.kind
        error = StateError if self.kind == "state" else InputError
        try:
            arr = numeric_array(what, v).ravel()
        except InputError:
            raise error(
                f"{what} must be {self.size} numbers {list(self.names)}, got {v!r}"
            ) from None
        if arr.size != self.size:
            raise error(f"{what} must have {self.size} entries {list(self.names)}, got {arr.size}")
        bad = [n for n, x in zip(self.names, arr) if not np.isfinite(x)]
        if bad:
            raise error(f"{what} entries must be finite; non-finite: {bad}")
        return arr


def _rigid_groups() -> dict[str, tuple[str, ...]]:
    return {
        "position": ("x", "y", "z"),
        "attitude": ("phi", "theta", "psi"),
        "velocity": ("u", "v", "w"),
        "rates": ("p", "q", "r"),
        "rigid": RIGID_STATE_NAMES,
        "heading": ("psi",),
        "longitudinal": ("x", "z", "theta", "u", "w", "q"),
        "lateral": ("y", "phi", "psi", "v", "p", "r"),
    }


def _names(entries) -> tuple[str, ...]:
    return tuple(n for n, _, _ in entries)


def state_layout(n_tanks: int, n_ballonets: int = 0) -> Layout:
    """The state layout of an airship with ``n_tanks`` fuel tanks and ``n_ballonets`` ballonets
    (see the module docstring).

    Parameters
    ----------
    n_tanks : int
        Number of fuel tanks (>= 1).
    n_ballonets : int
        Number of air ballonets (>= 0).

    Returns
    -------
    Layout
    """
    return _state_layout(int(n_tanks), int(n_ballonets))


@cache
def _state_layout(n_tanks: int, n_ballonets: int) -> Layout:
    fuel, air = _family("fuel", n_tanks), _family("air", n_ballonets)
    groups = {**_rigid_groups(), "fuel": _names(fuel), "air": _names(air)}
    return Layout("state", _RIGID + fuel + air, {**groups, "mass": _names(fuel + air)})


def control_layout(n_lines: int = 0, n_ballonets: int = 0) -> Layout:
    """The control layout of an airship with ``n_lines`` fuel transfer lines and ``n_ballonets``
    ballonets (see the module docstring); :data:`CONTROL_LAYOUT` for none of either.

    Parameters
    ----------
    n_lines : int
        Number of fuel transfer lines (>= 0): one pump flow each.
    n_ballonets : int
        Number of ballonets (>= 0): one blower and one valve flow each.

    Returns
    -------
    Layout
    """
    return _control_layout(int(n_lines), int(n_ballonets))


@cache
def _control_layout(n_lines: int, n_ballonets: int) -> Layout:
    pumps = _family("pumps", n_lines)
    blowers, valves = _family("blowers", n_ballonets), _family("valves", n_ballonets)
    per_ballonet = tuple(e for pair in zip(blowers, valves) for e in pair)
    flows = pumps + per_ballonet
    return Layout(
        "control",
        _CONTROLS + flows,
        {
            "standard": CONTROL_NAMES,
            "longitudinal": ("T_main", "gamma", "delta_e"),
            "lateral": ("T_tail", "delta_r"),
            "pumps": _names(pumps),
            "blowers": _names(blowers),
            "valves": _names(valves),
            "flows": _names(flows),
        },
    )


#: The control layout of an airship without transfer lines and ballonets (the AS500's).
CONTROL_LAYOUT = control_layout()


def wind_layout(gradient: bool = False) -> Layout:
    """The wind layout (see the module docstring): :data:`WIND_LAYOUT`, or with ``gradient`` also
    the nine entries of the wind gradient that a model with the hull-gradient term takes.

    Parameters
    ----------
    gradient : bool
        Whether the layout holds the gradient ``dWx_dx … dWz_dz`` (1/s).

    Returns
    -------
    Layout
    """
    return _wind_layout(bool(gradient))


@cache
def _wind_layout(gradient: bool) -> Layout:
    extra = _WIND_GRADIENT if gradient else ()
    return Layout(
        "wind",
        _WIND + extra,
        {
            "velocity": ("Wx", "Wy", "Wz"),
            "rate": ("dWx", "dWy", "dWz"),
            "longitudinal": ("Wx", "Wz", "dWx", "dWz"),
            "lateral": ("Wy", "dWy"),
            "gradient": _names(extra),
        },
    )


#: The wind layout, NED (without the gradient).
WIND_LAYOUT = wind_layout()


@dataclass(frozen=True)
class SystemLayout:
    """The three layouts of one airship's model: ``state``, ``control`` and ``wind``.

    Parameters
    ----------
    state, control, wind : Layout
        The layouts (see the module docstring).
    """

    state: Layout
    control: Layout
    wind: Layout


def system_layout(params: Any, wind_gradient: bool = False) -> SystemLayout:
    """The layouts of the model of ``params`` (an :class:`~airship_casadi.params.AirshipParams`).

    Parameters
    ----------
    params : AirshipParams
        The airship; its tanks give the fuel states, its ballonets the air states and their
        blower and valve flows, its transfer lines the pump flows.
    wind_gradient : bool
        Whether the wind input holds the wind gradient (:func:`wind_layout`).

    Returns
    -------
    SystemLayout

    Examples
    --------
    >>> from airship_casadi import AirshipParams
    >>> lay = system_layout(AirshipParams.as500())
    >>> lay.state.names[-2:], lay.state.slice("fuel")
    (('r', 'm_fuel_1'), slice(12, 13, None))
    >>> lay.control.group("flows")
    ()
    """
    return SystemLayout(
        state_layout(params.n_tanks, params.n_ballonets),
        control_layout(params.n_transfer_lines, params.n_ballonets),
        wind_layout(wind_gradient),
    )


#: The layouts of an airship with one tank and no transfer line or ballonet (the AS500's): what
#: names are checked against when no airship is given.
STANDARD_LAYOUT = SystemLayout(state_layout(1), CONTROL_LAYOUT, WIND_LAYOUT)


def unit(name: str) -> str:
    """SI unit of a state, control, wind or derived-output name (``""`` if unknown).

    Parameters
    ----------
    name : str
        A state (``x`` … ``m_fuel_k``, ``m_air_b``), control (``T_main`` … ``valve_b``), wind or
        output name.

    Returns
    -------
    str
        The unit (``"m"``, ``"rad/s"``, ``"kg"``, ``"kg/s"`` …).
    """
    family = _family_of(name)
    if family is not None:
        return FAMILIES[family[0]][1]
    for layout in (state_layout(1), CONTROL_LAYOUT, wind_layout(gradient=True)):
        if name in layout:
            return layout.units[name]
    return OUTPUT_UNITS.get(name, "")


def state_group(group: str, names: Sequence[str]) -> tuple[str, ...]:
    """The members of the state group ``group`` among ``names`` (the states of a model, or of a
    reduced linearisation that kept only some of them), in vector order.

    Parameters
    ----------
    group : str
        A state group (``position``, ``fuel``, ``lateral`` …; see the module docstring).
    names : sequence of str
        State names.

    Returns
    -------
    tuple of str
    """
    counts = {"fuel": 1, "air": 0}
    for fam in filter(None, map(_family_of, names)):
        if fam[0] in counts:
            counts[fam[0]] = max(counts[fam[0]], fam[1])
    members = state_layout(counts["fuel"], counts["air"]).group(group)
    return tuple(n for n in members if n in names)


def names_in(layout: Layout, names: Iterable[str]) -> tuple[str, ...]:
    """``names`` sorted in the vector order of ``layout`` (unknown names raise)."""
    return tuple(sorted(set(names), key=layout.index))
