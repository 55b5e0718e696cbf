"""Which sign reading of Eq. (42) reproduces the paper? Evidence per candidate reading.

For every candidate reading of the App. A coefficients this module computes

* the steady straight flight at 20 N with the tank full and frozen (the trim package's steady
  state for fixed controls), and the eigenvalues of the Jacobian of the dynamics there
  (longitudinal block ``theta, u, w, q``, from :mod:`airship_casadi.linearize`);
* the steady pitch with a +10 deg elevator (Fig. 5: the nose goes *up*);
* the paper's runs: the "thrust" Normal and No-burn cases (does the run settle smoothly, does
  Normal pitch up, by how much) and the elevator step.

It adds no damping and tunes no tolerance: a reading whose flight diverges is reported as such.
``python -m airship_casadi.cases.sign_study`` prints the table (the source of
``docs/sign_study.md``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import SolverError
from ..linearize import Linearizer
from ..model import AirshipModel
from ..params import AERO_NAMES, AeroCoefficients, AirshipParams
from ..schedules import ControlSchedule, Step
from ..simulation import simulate
from ..trim import Trimmer
from .scenarios import ELEVATOR, THRUST, half_tank_time

__all__ = [
    "study",
    "study_all",
    "ReadingResult",
    "longitudinal_eigenvalues",
    "markdown",
    "READINGS",
    "LONGITUDINAL",
]

LONGITUDINAL = ("theta", "u", "w", "q")


def _negate(*prefixes: str) -> Callable[[AeroCoefficients], AeroCoefficients]:
    def apply(c: AeroCoefficients) -> AeroCoefficients:
        return dataclasses.replace(
            c, **{n: -getattr(c, n) for n in AERO_NAMES if n.startswith(prefixes)}
        )

    return apply


#: Candidate readings: name -> (what changes with respect to the printed coefficients, the change).
READINGS: dict[str, tuple[str, Callable[[AeroCoefficients], AeroCoefficients]]] = {
    "printed": ("Eq. (42) exactly as printed", lambda c: c),
    "figures": (
        "all moment coefficients CM1-4, CN1-4 negated (the default of AirshipParams.as500)",
        _negate("CM", "CN"),
    ),
    "elevator-only": ("only the control moments CM4, CN4 negated", _negate("CM4", "CN4")),
    "munk-only": (
        "only the static moments CM1-3, CN1-3 negated",
        _negate("CM1", "CM2", "CM3", "CN1", "CN2", "CN3"),
    ),
    "forces": ("the side/normal force coefficients CY1-4, CZ1-4 negated", _negate("CY", "CZ")),
    "forces+moments": ("CY, CZ, CM and CN all negated", _negate("CY", "CZ", "CM", "CN")),
}


@dataclass(frozen=True)
class ReadingResult:
    """The evidence for one reading (angles in deg, speeds in m/s, eigenvalues in 1/s).

    Parameters
    ----------
    name : str
        Key of :data:`READINGS`.
    description : str
        What the reading changes with respect to the printed coefficients.
    theta, u : float
        Steady pitch (deg) and body-x speed (m/s) at 20 N, full frozen tank; nan if there is none.
    eigenvalues : tuple of complex
        Longitudinal eigenvalues (1/s) at that steady state (empty if none).
    elevator_theta : float
        Steady pitch with +10 deg elevator (deg); nan if none.
    thrust_run : str
        ``"settles"`` or how the thrust runs fail.
    normal_pitch_up : float
        Normal minus No-burn pitch at half tank (deg); nan if a run failed.
    elevator_run : str
        ``"settles"`` or how the Normal elevator-step run fails.
    """

    name: str
    description: str
    theta: float  # steady pitch at 20 N, full tank (deg); nan if none found
    u: float
    eigenvalues: tuple[complex, ...]  # longitudinal block at that steady state
    elevator_theta: float  # steady pitch with +10 deg elevator (deg)
    thrust_run: str  # "settles" or the failure of the No-burn run
    normal_pitch_up: float  # Normal minus No burn pitch at half tank (deg); nan if a run failed
    elevator_run: str  # the elevator-step run of the Normal case: "settles" or the failure

    @property
    def stable(self) -> bool:
        """Whether a steady state was found and all its longitudinal eigenvalues have Re < 0."""
        return bool(self.eigenvalues) and max(e.real for e in self.eigenvalues) < 0

    def reproduces(self) -> dict[str, bool]:
        """Which of the paper's observations this reading reproduces."""
        return {
            "steady 20 N flight is stable (Figs. 2-4 settle)": self.stable
            and self.thrust_run == "settles",
            "u ~ 20 m/s at 20 N (Fig. 4)": abs(self.u / 20.0 - 1) < 0.05,
            "+10 deg elevator pitches up (Fig. 5)": self.elevator_theta > self.theta,
            "Normal pitches up with fuel burn (Fig. 2)": self.normal_pitch_up > 0,
            "elevator-step run settles (Fig. 5)": self.elevator_run == "settles",
        }


def longitudinal_eigenvalues(linearizer: Linearizer, trim) -> tuple[complex, ...]:
    """Eigenvalues (1/s) of the longitudinal block (theta, u, w, q) of A at ``trim`` (a TrimResult),
    linearised with ``linearizer`` (a :class:`~airship_casadi.linearize.Linearizer`)."""
    lm = linearizer.at(trim.x, trim.u)
    idx = [linearizer.model.index(n) for n in LONGITUDINAL]
    return tuple(np.linalg.eigvals(lm.A[0][np.ix_(idx, idx)]))


def _run(model: AirshipModel, t_grid: np.ndarray, controls: ControlSchedule):
    """Simulate from hover; ``(trajectory, "settles")`` or ``(None, why it failed)``. A diverging
    reading fails within seconds, so the first 300 s are tried on their own first."""
    try:
        simulate(model, model.hover_state(20.0), t_grid[t_grid <= 300.0], controls=controls)
        return simulate(model, model.hover_state(20.0), t_grid, controls=controls), "settles"
    except SolverError as exc:
        return None, str(exc).split(";")[0].replace("simulation failed", "fails")


def study(name: str, base: AirshipParams | None = None) -> ReadingResult:
    """The evidence for the reading ``name`` of :data:`READINGS`, applied to ``base`` (default: the
    AS500 with the printed coefficients). Returns a :class:`ReadingResult`."""
    description, change = READINGS[name]
    base = base or AirshipParams.as500("printed")
    params = base.replace(aero=change(base.aero))
    frozen = AirshipModel(params, time_varying_mass=False)
    normal = AirshipModel(params)
    trimmer = Trimmer(frozen)
    try:
        trim = trimmer.steady_state({"T_main": THRUST})
        theta, u = np.degrees(trim.state["theta"]), trim.state["u"]
        eig = longitudinal_eigenvalues(Linearizer(frozen), trim)
    except SolverError:
        theta, u, eig = np.nan, np.nan, ()
    try:
        elevator_theta = np.degrees(
            trimmer.steady_state({"T_main": THRUST, "delta_e": ELEVATOR}).state["theta"]
        )
    except SolverError:
        elevator_theta = np.nan
    t_half = half_tank_time(params)
    grid = np.r_[np.arange(0.0, t_half, 10.0), t_half]
    thrust = ControlSchedule(T_main=THRUST)
    nb, thrust_run = _run(frozen, grid, thrust)
    nr, normal_run = _run(normal, grid, thrust)
    pitch_up = (
        np.degrees(nr["theta"][-1] - nb["theta"][-1])
        if nb is not None and nr is not None
        else np.nan
    )
    if thrust_run == "settles" and normal_run != "settles":
        thrust_run = f"No burn settles; Normal {normal_run}"
    _, elevator_run = _run(
        normal, grid, ControlSchedule(T_main=THRUST, delta_e=Step(500.0, ELEVATOR))
    )
    return ReadingResult(
        name,
        description,
        float(theta),
        float(u),
        eig,
        float(elevator_theta),
        thrust_run,
        float(pitch_up),
        elevator_run,
    )


def study_all(base: AirshipParams | None = None) -> list[ReadingResult]:
    """:func:`study` for every reading of :data:`READINGS`, on ``base`` (default printed AS500)."""
    return [study(name, base) for name in READINGS]


def _eig_text(eig: tuple[complex, ...]) -> str:
    if not eig:
        return "-"
    seen, parts = set(), []
    for e in sorted(eig, key=lambda z: (z.real, abs(z.imag))):
        key = (round(e.real, 4), round(abs(e.imag), 4))
        if key in seen:
            continue
        seen.add(key)
        parts.append(f"{e.real:.3f}±{abs(e.imag):.3f}j" if abs(e.imag) > 1e-9 else f"{e.real:.3f}")
    return ", ".join(parts)


def markdown(results: list[ReadingResult]) -> str:
    """Two Markdown tables of ``results`` (ReadingResult list): the numbers per reading, and which
    paper observations each reproduces."""
    lines = [
        "| Reading | Change to Eq. (42) | theta at 20 N (deg) | u (m/s) | longitudinal "
        "eigenvalues (1/s) | theta, +10 deg elevator (deg) | thrust runs | Normal - No burn at "
        "half tank (deg) | elevator run |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def num(v: float, fmt: str) -> str:
        return "-" if np.isnan(v) else format(v, fmt)

    for r in results:
        lines.append(
            f"| {r.name} | {r.description} | {num(r.theta, '.2f')} | {num(r.u, '.2f')} | "
            f"{_eig_text(r.eigenvalues)} | {num(r.elevator_theta, '.2f')} | {r.thrust_run} | "
            f"{num(r.normal_pitch_up, '+.2f')} | {r.elevator_run} |"
        )
    keys = list(results[0].reproduces())
    lines += ["", "| Reading | " + " | ".join(keys) + " |", "|---|" + "---|" * len(keys)]
    for r in results:
        marks = r.reproduces()
        lines.append(
            f"| {r.name} | " + " | ".join("yes" if marks[k] else "no" for k in keys) + " |"
        )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":  # pragma: no cover
    print(markdown(study_all()))
