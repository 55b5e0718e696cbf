"""Mass moved on purpose: fuel transfer lines between tanks and air ballonets (parameters).

* :class:`TransferLine` — a pipe with a pump between two fuel tanks. Its control ``pump_i``
  (kg/s) moves fuel from ``from_tank`` to ``to_tank`` (a negative flow moves it back, if the
  line is ``reversible``). The pipe holds no fuel (paper, Sec. II): the fuel leaves one tank's
  lumped mass and joins the other's, and no momentum leaves the airship.
* :class:`Ballonet` — an air bag inside the envelope whose air is a lumped mass at ``center``.
  Its blower (control ``blower_b``, kg/s, >= 0) draws air in from the atmosphere, its valve
  (``valve_b``, kg/s, >= 0) lets air out; a full ballonet holds ``air_density * volume`` kg.

The equations these parts add to the model, and the modelling choices (pressure height, gas
purity, where the air's CM is), are in ``docs/model.md``; the airship-level rules (tanks named,
ballonets inside the envelope, initial air within capacity) are checked by
:func:`check_channels`, which :class:`~airship_casadi.params.AirshipParams` calls.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from . import validation
from .errors import ParameterError

# The shared checks, raising ParameterError: every value they check here is an airship parameter.
nonnegative = partial(validation.nonnegative, error=ParameterError)
positive = partial(validation.positive, error=ParameterError)
vector = partial(validation.vector, error=ParameterError)

__all__ = ["TransferLine", "Ballonet", "check_channels"]

Vec3 = tuple[float, float, float]


def _flag(name: str, value: Any) -> bool:
    """``value`` if it is a bool (``true``/``false`` in TOML), else :class:`ParameterError`."""
    if not isinstance(value, bool):
        raise ParameterError(f"{name} must be true or false, got {value!r}")
    return value


def _text(name: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise ParameterError(f"{name} must be a non-empty string, got {value!r}")
    return value


@dataclass(frozen=True)
class TransferLine:
    """A fuel transfer line: a pump between two tanks; the pipe holds no fuel.

    Its control ``pump_i`` (kg/s; ``i`` its 1-based place in ``params.transfer_lines``) is the
    fuel flow from ``from_tank`` to ``to_tank``; the model takes it out of the first tank's mass
    and adds it to the second's. The flow fades out linearly over the last ``dry_threshold`` kg
    of the tank it empties and of the room left in the tank it fills.

    Parameters
    ----------
    name : str
        Unique, non-empty name.
    from_tank, to_tank : str
        Names of the two (different) tanks; a positive flow moves fuel from the first to the
        second.
    max_flow : float
        Largest pump flow (kg/s, > 0).
    reversible : bool
        ``True``: the pump runs both ways, flow in ``[-max_flow, max_flow]``; ``False``: in
        ``[0, max_flow]``.
    """

    name: str
    from_tank: str
    to_tank: str
    max_flow: float  # kg/s
    reversible: bool = True

    def __post_init__(self) -> None:
        _text("transfer line name", self.name)
        where = f"transfer_lines[{self.name!r}]"
        _text(f"{where}.from_tank", self.from_tank)
        _text(f"{where}.to_tank", self.to_tank)
        if self.from_tank == self.to_tank:
            raise ParameterError(
                f"{where}: from_tank and to_tank must differ, both are {self.from_tank!r}"
            )
        object.__setattr__(self, "max_flow", positive(f"{where}.max_flow", self.max_flow, "kg/s"))
        _flag(f"{where}.reversible", self.reversible)

    @property
    def bounds(self) -> tuple[float, float]:
        """The range of the pump flow (kg/s)."""
        return (-self.max_flow if self.reversible else 0.0, self.max_flow)


@dataclass(frozen=True)
class Ballonet:
    """An air ballonet: a bag of air inside the envelope, filled by a blower, emptied by a valve.

    The air is a lumped mass at ``center`` (the same at every fill). The blower draws air in from
    the atmosphere at ``center`` (control ``blower_b``, kg/s in ``[0, blower_max]``), the valve
    lets it out there (``valve_b``, kg/s in ``[0, valve_max]``); ``b`` is the ballonet's 1-based
    place in ``params.ballonets``. A full ballonet holds ``air_density * volume`` kg of air (at
    the ambient density: its overpressure is neglected); the blower fades out over the last
    ``dry_threshold`` kg below full, the valve over the last ``dry_threshold`` kg above empty.

    Parameters
    ----------
    name : str
        Unique, non-empty name.
    center : (float, float, float)
        CM of the ballonet's air, and where the air enters and leaves; body axes from the CV (m).
    volume : float
        Volume of the full ballonet (m^3, > 0).
    blower_max : float
        Largest blower flow (kg/s, > 0).
    valve_max : float
        Largest valve flow (kg/s, > 0).
    air : float
        Nominal (initial) air mass (kg, in ``[0, air_density * volume]``, checked by the airship).
    """

    name: str
    center: Vec3  # m, body axes
    volume: float  # m^3
    blower_max: float  # kg/s
    valve_max: float  # kg/s
    air: float = 0.0  # kg

    def __post_init__(self) -> None:
        _text("ballonet name", self.name)
        where = f"ballonets[{self.name!r}]"
        center = tuple(float(v) for v in vector(f"{where}.center", self.center, 3))
        object.__setattr__(self, "center", center)
        for field_, unit in (("volume", "m^3"), ("blower_max", "kg/s"), ("valve_max", "kg/s")):
            object.__setattr__(
                self, field_, positive(f"{where}.{field_}", getattr(self, field_), unit)
            )
        object.__setattr__(self, "air", nonnegative(f"{where}.air", self.air, "kg"))

    def capacity(self, air_density: float) -> float:
        """Air mass of the full ballonet (kg) in air of density ``air_density`` (kg/m^3)."""
        return air_density * self.volume


def check_channels(
    lines: Sequence[TransferLine],
    ballonets: Sequence[Ballonet],
    tank_names: Sequence[str],
    air_density: float,
    envelope_volume: float,
    reach: float,
) -> None:
    """The airship-level rules of the mass channels; :class:`ParameterError` names the one broken.

    Parameters
    ----------
    lines : sequence of TransferLine
        The transfer lines: unique names, each between two of ``tank_names``.
    ballonets : sequence of Ballonet
        The ballonets: unique names, centres within ``reach`` (m) of the CV, initial air within
        capacity, total volume below ``envelope_volume`` (m^3).
    tank_names : sequence of str
        The airship's tanks.
    air_density : float
        Ambient air density (kg/m^3): a ballonet's capacity is ``air_density * volume``.
    envelope_volume : float
        Envelope volume (m^3).
    reach : float
        Largest distance of a ballonet's centre from the CV (m).
    """
    for kind, items, cls in (
        ("transfer_lines", lines, TransferLine),
        ("ballonets", ballonets, Ballonet),
    ):
        if not all(isinstance(i, cls) for i in items):
            raise ParameterError(f"{kind} must be {cls.__name__} objects")
        names = [i.name for i in items]
        if len(set(names)) != len(names):
            raise ParameterError(f"{kind} names must be unique, got {names}")
    for line in lines:
        for end in ("from_tank", "to_tank"):
            if getattr(line, end) not in tank_names:
                raise ParameterError(
                    f"transfer_lines[{line.name!r}].{end} must be one of {list(tank_names)}, got "
                    f"{getattr(line, end)!r}"
                )
    for b in ballonets:
        where = f"ballonets[{b.name!r}]"
        if np.linalg.norm(b.center) > reach:
            raise ParameterError(
                f"{where}.center must lie within ref_length={reach} m of the CV, got {b.center}"
            )
        cap = b.capacity(air_density)
        if b.air > cap:
            raise ParameterError(
                f"{where}.air must be within [0, air_density * volume = {cap:.6g}] kg, got {b.air}"
            )
    total = math.fsum(b.volume for b in ballonets)
    if total >= envelope_volume:
        raise ParameterError(
            f"ballonets: total volume {total:g} m^3 must be below the envelope volume "
            f"{envelope_volume:g} m^3"
        )
