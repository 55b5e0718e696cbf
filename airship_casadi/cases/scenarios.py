"""The paper's simulation scenarios (Sec. VI.B), by name, each with its cases.

Every run starts from a level hover at 20 m altitude with 20 N of main thrust (no tail thrust,
no tilt), and buoyancy equal to the current weight (the paper's assumption;
``Buoyancy("neutral")``).

``"thrust"`` (Figs. 2–4), run until the tank is half empty (:func:`half_tank_time`, ~5150 s):
    * ``Normal`` — fuel burns (time-varying mass), tank at (0.95, 0, 1.17) m.
    * ``No burn`` — the same airship with the fuel frozen at full (``time_varying_mass=False``).
    * ``Aft tank`` — the airship mirrored across the body y-z plane: the tank at
      (-0.95, 0, 1.17) m and the rigid part's CM mirrored too, so the fueled CM stays at App. A's
      (0, 0, 0.4032) m (:func:`aft_tank`). This reading reproduces Fig. 2 and the text
      ("opposite-direction attitude impact"); see ``docs/scenarios.md``.
    * variant ``Aft tank, rigid part unchanged`` (:data:`AFT_RIGID`; not the paper's case, not
      drawn and not in the comparison table): only the tank is mirrored, so the full-tank CM moves
      0.18 m aft of the CV.
``"elevator"`` (Figs. 5–6), same duration, +10 deg elevator from 500 s on:
    * ``Normal`` — as above.
    * ``No fuel`` — tank empty, no time-varying mass effect.
``"gust"`` (Figs. 7–12): the cases of ``"elevator"``, with a -10 m/s north (x) 1-cosine gust of
    20 s that starts 50 s into the 100 s window shown by the figures. Choices (the paper does not
    state them; see ``docs/scenarios.md``): the 10 deg elevator is held from t = 0 (the text says
    the cases "are the same as those presented in Figs 5 and 6"; the elevator is what puts the
    Normal pitch near the 20–40 deg axis of Fig. 8), and the window is [450, 550] s, where the
    Normal case is at x ~ 7.7e3–9.5e3 m and z ~ -4.3e3 to -5.3e3 m as on Fig. 9's axes. The 20 s
    gust length matches Fig. 10's peak airspeed (~26 m/s) best among 10, 20 and 50 s.
``"empty"``: the Normal case at 20 N until past the time the tank runs dry (Sec. VI.A: "about
    10300 s"), to check that figure and the dry-tank behaviour.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, SolverError
from ..linearize import Linearizer, LinearModel
from ..model import AirshipModel, smooth_abs
from ..params import AirshipParams
from ..schedules import ControlSchedule, Step
from ..settings import CodegenLike, IntegratorLike
from ..simulation import simulate
from ..trajectory import Trajectory, trajectory_fits
from ..wind.profiles import OneMinusCosineGust, WindProfile

__all__ = [
    "Scenario",
    "Case",
    "scenario",
    "run_scenario",
    "linearize_case",
    "half_tank_time",
    "main_burn_rate",
    "aft_tank",
    "SCENARIO_NAMES",
    "THRUST",
    "START_ALTITUDE",
    "ELEVATOR",
    "ELEVATOR_TIME",
    "GUST_AMPLITUDE",
    "GUST_LENGTH",
    "GUST_WINDOW",
    "GUST_START",
    "AFT_RIGID",
]

SCENARIO_NAMES: tuple[str, ...] = ("thrust", "elevator", "gust", "empty")

THRUST = 20.0  # N, main thrust of every scenario
START_ALTITUDE = 20.0  # m
ELEVATOR = np.radians(10.0)  # rad
ELEVATOR_TIME = 500.0  # s
GUST_AMPLITUDE = -10.0  # m/s, along north (x)
GUST_LENGTH = 20.0  # s
GUST_WINDOW = (450.0, 550.0)  # s, the 100 s shown by Figs. 7-12
GUST_START = GUST_WINDOW[0] + 50.0  # s, "fifty seconds into the time range illustrated"
#: The variant of the "thrust" scenario's Aft tank with the rigid part unchanged (not the paper's).
AFT_RIGID = "Aft tank, rigid part unchanged"


@dataclass(frozen=True)
class Case:
    """One run: a model, its initial state and inputs (SI units, radians).

    Parameters
    ----------
    name : str
        Case name as in the paper's legends (``"Normal"``, ``"No burn"`` …).
    model : AirshipModel
        The model of this case (burning, frozen, aft tank …).
    x0 : numpy.ndarray
        Initial state (``model.state_names``; SI, rad).
    controls : ControlSchedule
        The control inputs over time (N, rad).
    wind : WindProfile or None
        Wind (NED, m/s); ``None``: calm.
    """

    name: str
    model: AirshipModel
    x0: np.ndarray
    controls: ControlSchedule
    wind: WindProfile | None = None


@dataclass(frozen=True)
class Scenario:
    """A named scenario: its cases on a common time grid, and the time window its figures show.

    Parameters
    ----------
    name : str
        One of :data:`SCENARIO_NAMES`.
    title : str
        Figure title (the paper's section heading).
    t_grid : numpy.ndarray
        Output times of every case (s).
    cases : tuple of Case
        The paper's runs (drawn in the figures and checked in the comparison table).
    window : (float, float)
        Time span the figures show (s).
    variants : tuple of Case
        Other readings of a case, run only when asked for (:meth:`run` with ``variants=True``,
        or by name through :meth:`case`); not the paper's, never drawn or tabled.
    """

    name: str
    title: str
    t_grid: np.ndarray
    cases: tuple[Case, ...]
    window: tuple[float, float]
    variants: tuple[Case, ...] = ()

    def case(self, name: str) -> Case:
        """The case or variant called ``name``; :class:`InputError` listing them if there is
        none."""
        for c in self.cases + self.variants:
            if c.name == name:
                return c
        raise InputError(
            f"scenario {self.name!r} has no case {name!r}; cases are "
            f"{[c.name for c in self.cases + self.variants]}"
        )

    def run(
        self,
        integrator: IntegratorLike = None,
        codegen: CodegenLike = False,
        variants: bool = False,
    ) -> dict[str, Trajectory]:
        """Simulate every case (and with ``variants``, every variant too) with the settings
        ``integrator`` and ``codegen`` (as for :func:`~airship_casadi.simulation.simulate`);
        returns ``{case name: Trajectory}`` on :attr:`t_grid`."""
        cases = self.cases + (self.variants if variants else ())
        return {c.name: self.simulate(c, integrator, codegen) for c in cases}

    def simulate(
        self, case: Case, integrator: IntegratorLike = None, codegen: CodegenLike = False
    ) -> Trajectory:
        """Simulate the case ``case`` of this scenario on :attr:`t_grid` (``integrator`` and
        ``codegen`` as for :func:`~airship_casadi.simulation.simulate`); a failure names the
        scenario and the case."""
        try:
            return simulate(
                case.model,
                case.x0,
                self.t_grid,
                controls=case.controls,
                wind=case.wind,
                meta={"scenario": self.name, "case": case.name},
                integrator=integrator,
                codegen=codegen,
            )
        except SolverError as exc:
            raise SolverError(
                f"scenario {self.name!r}, case {case.name!r}: {exc}", exc.status, exc.details
            ) from None


def main_burn_rate(params: AirshipParams, thrust: float = THRUST) -> float:
    """Fuel flow (kg/s, > 0) of the airship ``params`` (a non-dry tank) at main thrust ``thrust``
    (N), as the model computes it (engines fed by ``T_main`` only)."""
    return sum(
        e.burn_rate * float(smooth_abs(e.share * thrust, params.thrust_smoothing))
        for e in params.engines
        if e.thrust_input == "T_main"
    )


def half_tank_time(params: AirshipParams, thrust: float = THRUST) -> float:
    """Time (s) for the main engines of ``params`` at ``thrust`` (N) to burn half of the nominal
    fuel."""
    rate = main_burn_rate(params, thrust)
    if rate <= 0:
        raise InputError("the main engines burn no fuel: half_tank_time is undefined")
    return 0.5 * float(params.nominal_fuel().sum()) / rate


def aft_tank(params: AirshipParams, keep_fueled_cm: bool = True) -> AirshipParams:
    """``params`` with every tank mirrored across the body y-z plane (x -> -x).

    ``keep_fueled_cm=True`` (the paper's "Aft tank" case): the rigid part's CM is mirrored as well
    (x -> -x), which keeps the fueled CM of App. A at (0, 0, 0.4032) m when, as there, it lies on
    the x = 0 plane. ``False`` (the variant :data:`AFT_RIGID`): the rigid part is unchanged.
    """
    tanks = tuple(
        dataclasses.replace(t, full_cm=(-t.full_cm[0], t.full_cm[1], t.full_cm[2]))
        for t in params.tanks
    )
    if keep_fueled_cm:
        c = params.rigid_cm
        return params.replace(tanks=tanks, rigid_cm=(-c[0], c[1], c[2]))
    return params.replace(tanks=tanks)


def scenario(
    name: str,
    params: AirshipParams | None = None,
    dt: float = 1.0,
    models: dict | None = None,
) -> Scenario:
    """The scenario ``name`` (one of :data:`SCENARIO_NAMES`) for ``params`` (default AS500), output
    every ``dt`` s (the gust window is always sampled every 0.1 s). Returns a :class:`Scenario`.

    ``models``: a dict in which the models of the cases are kept, by the airship and the case
    they are built for; scenarios given the same dict share their models (each built once, and
    the integrators :func:`~airship_casadi.simulation.simulate` builds for it with it: the four
    scenarios run on five models instead of eleven). Default: a dict of this call's own."""
    if name not in SCENARIO_NAMES:
        raise InputError(f"scenario must be one of {list(SCENARIO_NAMES)}, got {name!r}")
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be a finite number > 0 s, got {dt!r}")
    params = params or AirshipParams.as500()
    t_half = half_tank_time(params)
    t_end = 2.2 * t_half if name == "empty" else t_half  # past the dry time (2 t_half) by 10 %
    span = GUST_WINDOW[0] if name == "gust" else t_end  # sampled every dt (the gust window: 0.1 s)
    trajectory_fits(
        f"scenario {name}: dt = {dt:g} s over {span:g} s", span / dt + 1, "raise dt (--dt)"
    )
    grid = np.r_[np.arange(0.0, t_half, dt), t_half] if name in ("thrust", "elevator") else None

    models = {} if models is None else models

    def case(label: str, build: Callable[[], AirshipModel], controls, wind=None) -> Case:
        key = (params, label)  # the case's airship: its model is the same in every scenario
        if key not in models:
            models[key] = build()
        model = models[key]
        return Case(label, model, model.hover_state(START_ALTITUDE), controls, wind)

    def normal(controls, wind=None) -> Case:
        return case("Normal", lambda: AirshipModel(params), controls, wind)

    def no_fuel(controls, wind=None) -> Case:
        empty = params.with_fuel(np.zeros(params.n_tanks))
        return case("No fuel", lambda: AirshipModel(empty, time_varying_mass=False), controls, wind)

    if name == "thrust":
        thrust = ControlSchedule(T_main=THRUST)
        cases = (
            normal(thrust),
            case("No burn", lambda: AirshipModel(params, time_varying_mass=False), thrust),
            case("Aft tank", lambda: AirshipModel(aft_tank(params)), thrust),
        )
        rigid = lambda: AirshipModel(aft_tank(params, keep_fueled_cm=False))  # noqa: E731
        variants = (case(AFT_RIGID, rigid, thrust),)
        return Scenario(name, "Thrust to Steady-State", grid, cases, (0.0, t_half), variants)
    if name == "elevator":
        ctrl = ControlSchedule(T_main=THRUST, delta_e=Step(ELEVATOR_TIME, ELEVATOR))
        return Scenario(
            name, "Deflect Elevator", grid, (normal(ctrl), no_fuel(ctrl)), (0.0, t_half)
        )
    if name == "gust":
        ctrl = ControlSchedule(T_main=THRUST, delta_e=ELEVATOR)
        gust = OneMinusCosineGust([GUST_AMPLITUDE, 0.0, 0.0], GUST_START, GUST_LENGTH)
        t_grid = np.r_[np.arange(0.0, GUST_WINDOW[0], dt), np.linspace(*GUST_WINDOW, 1001)]
        cases = (normal(ctrl, gust), no_fuel(ctrl, gust))
        return Scenario(name, "X-Direction Wind Gust", t_grid, cases, GUST_WINDOW)
    cases = (normal(ControlSchedule(T_main=THRUST)),)
    return Scenario(
        name,
        "Thrust until the tank is empty",
        np.r_[np.arange(0.0, t_end, dt), t_end],
        cases,
        (0.0, t_end),
    )


def run_scenario(
    name: str,
    params: AirshipParams | None = None,
    dt: float = 1.0,
    integrator: IntegratorLike = None,
    codegen: CodegenLike = False,
) -> dict[str, Trajectory]:
    """Build and run the scenario ``name`` for ``params`` (default AS500) with output step ``dt``
    (s), as :func:`scenario`; ``integrator`` and ``codegen`` as for
    :func:`~airship_casadi.simulation.simulate`. Returns ``{case name: Trajectory}``."""
    return scenario(name, params, dt).run(integrator, codegen)


def linearize_case(
    name: str,
    case: str = "Normal",
    params: AirshipParams | None = None,
    dt: float = 1.0,
    every: int = 1,
    codegen: CodegenLike = False,
) -> LinearModel:
    """Simulate case ``case`` of the scenario ``name`` (with that case's own model: burning,
    frozen, aft tank …) and linearise it at every ``every``-th output sample (output step ``dt``
    s). ``params``: the airship (default AS500); ``codegen`` applies to the simulation and the
    linearisation. Returns a :class:`~airship_casadi.linearize.LinearModel`."""
    sc = scenario(name, params, dt=dt)
    c = sc.case(case)
    traj = sc.simulate(c, codegen=codegen)
    return Linearizer(c.model, codegen=codegen).along_trajectory(traj, every=every)
