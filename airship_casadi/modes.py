"""Modal analysis of a linearisation: eigenvalues, natural frequency, damping, time constant and
a mode name read off the eigenvector.

**Naming.** Each eigenvector is measured per motion, in comparable units: velocities u, v, w
divided by a reference speed (the airspeed, at least 1 m/s) — *surge*, *sway*, *heave*; angles in
rad — *roll* (phi, or ``p/|λ|``), *pitch* (theta, or ``q/|λ|``), *yaw* (psi, or ``r/|λ|``): a rate
divided by ``|λ|`` is the angle amplitude it implies; position (x, y, z, times ``|λ|`` over the
reference speed) and
The largest motion names the mode:
oscillatory roll and pitch are the *roll pendulum* and *pitch pendulum* (the CM swinging under
the CV), real ones *roll subsidence* / *pitch subsidence* / *yaw subsidence*; a real mode in
which roll and yaw both take part (shares >= 0.25) with little sideslip (sway share below half the
roll share) is the *spiral*; oscillatory yaw is the *yaw oscillation*; u, v, w name *surge*, *sway*,
*heave* (with *oscillation* if complex). An angle wins over a speed with at least 0.8 of its share
(a pitching with Δα ≈ Δθ is a pitch mode, as the aircraft short period). A mode without rigid-body
motion is named after its state: *position*, *heading*, *fuel* or *air* (a ballonet's; the
integrators of a model that keeps those states).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .layout import state_group
from .linearize import LinearModel

__all__ = [
    "Mode",
    "eigenmodes",
    "modes_of",
    "mode_table",
    "format_table",
    "motion_shares",
    "name_mode",
    "ANGLE_PREFERENCE",
    "SPIRAL_SHARE",
]

_RATE_OF = {"roll": ("phi", "p"), "pitch": ("theta", "q"), "yaw": ("psi", "r")}
_SPEED_OF = {"surge": "u", "sway": "v", "heave": "w"}
_REAL_NAME = {
    "roll": "roll subsidence",
    "pitch": "pitch subsidence",
    "yaw": "yaw subsidence",
    "surge": "surge",
    "sway": "sway",
    "heave": "heave",
}
_COMPLEX_NAME = {
    "roll": "roll pendulum",
    "pitch": "pitch pendulum",
    "yaw": "yaw oscillation",
    "surge": "surge oscillation",
    "sway": "sway oscillation",
    "heave": "heave oscillation",
}
#: An angle names the mode if its share is at least this fraction of the largest speed share
#: (a pitch with Δα ≈ Δθ is a pitching mode, as the aircraft short period).
ANGLE_PREFERENCE = 0.8
#: A real mode with both roll and yaw shares at least this, and little sway, is the spiral.
SPIRAL_SHARE = 0.25


@dataclass(frozen=True)
class Mode:
    """One mode (a real eigenvalue or a complex pair, listed by its Im >= 0 member).

    ``natural_frequency`` ``|λ|`` (rad/s), ``damping`` ``-Re λ/|λ|`` (1 for a stable real mode,
    < 0 if unstable), ``time_constant`` -1/Re λ (s; negative if unstable, inf if Re λ = 0),
    ``period`` 2π/Im λ (s; inf if real), ``shares`` motion -> fraction of the eigenvector.

    Parameters
    ----------
    eigenvalue : complex
        λ (1/s), with Im λ >= 0.
    name : str
        Mode name (rules in the module docstring).
    natural_frequency, damping, time_constant, period : float
        As above.
    shares : dict
        Motion (roll, pitch, yaw, surge, sway, heave) -> share of the eigenvector, summing to 1.
    eigenvector : numpy.ndarray or None
        The (complex) eigenvector, in the state order of the linearisation.
    """

    eigenvalue: complex
    name: str
    natural_frequency: float
    damping: float
    time_constant: float
    period: float
    shares: dict = field(default_factory=dict)
    eigenvector: np.ndarray | None = None

    @property
    def oscillatory(self) -> bool:
        """Whether the mode is a complex pair (Im λ > 0)."""
        return self.eigenvalue.imag > 0

    @property
    def stable(self) -> bool:
        """Whether Re λ < 0."""
        return self.eigenvalue.real < 0

    def to_record(self) -> dict:
        """JSON-ready summary (SI units)."""
        return {
            "name": self.name,
            "real": self.eigenvalue.real,
            "imag": self.eigenvalue.imag,
            "natural_frequency": self.natural_frequency,
            "damping": self.damping,
            "time_constant": _finite_or_none(self.time_constant),
            "period": _finite_or_none(self.period),
            "shares": self.shares,
        }


def _finite_or_none(v: float):
    return v if math.isfinite(v) else None


def motion_shares(
    vector: np.ndarray, eigenvalue: complex, state_names: Sequence[str], reference_speed: float
) -> dict[str, float]:
    """Share of each rigid-body motion in an eigenvector (measures of the module docstring, summing
    to 1; all zero for a mode without rigid-body motion, e.g. a position, heading or fuel
    integrator).

    Parameters
    ----------
    vector : array_like
        The eigenvector, entries in the order of ``state_names``.
    eigenvalue : complex
        Its eigenvalue λ (1/s); rates are divided by ``|λ|``.
    state_names : sequence of str
        State names of the linearisation (reduced models allowed).
    reference_speed : float
        Speed (m/s, at least 1 is used) that makes velocities comparable with angles.

    Returns
    -------
    dict
        roll, pitch, yaw, surge, sway, heave -> share.
    """
    mag = dict(zip(state_names, np.abs(np.asarray(vector))))
    lam = max(abs(eigenvalue), 1e-9)
    v_ref = max(float(reference_speed), 1.0)
    amp = {
        motion: max(mag.get(angle, 0.0) if angle != "psi" else 0.0, mag.get(rate, 0.0) / lam)
        for motion, (angle, rate) in _RATE_OF.items()
    }
    amp.update({motion: mag.get(s, 0.0) / v_ref for motion, s in _SPEED_OF.items()})
    total = sum(amp.values())
    scale = max(mag.values()) if mag else 0.0
    if total <= 1e-9 * max(scale, 1e-300):
        return dict.fromkeys(amp, 0.0)
    return {k: v / total for k, v in amp.items()}


def name_mode(shares: dict[str, float], oscillatory: bool, vector=None, state_names=()) -> str:
    """Mode name from its motion ``shares`` (:func:`motion_shares`) and whether it is
    ``oscillatory`` (rules in the module docstring). A mode without rigid-body motion is named after
    the largest entry of ``vector`` (the eigenvector, in the order of ``state_names``)."""
    if not any(shares.values()):  # no rigid-body motion: an integrator
        lead = state_names[int(np.argmax(np.abs(vector)))]
        for group in ("heading", "fuel", "air"):  # of heading, fuel or air, else of position
            if lead in state_group(group, state_names):
                return group
        return "position"
    angles = {k: shares[k] for k in _RATE_OF}
    speeds = {k: shares[k] for k in _SPEED_OF}
    angle = max(angles, key=angles.get)
    speed = max(speeds, key=speeds.get)
    lead = angle if angles[angle] >= ANGLE_PREFERENCE * speeds[speed] else speed
    if (
        not oscillatory
        and lead in ("roll", "yaw")
        and min(shares["roll"], shares["yaw"]) >= SPIRAL_SHARE
        and shares["sway"] < 0.5 * shares["roll"]
    ):
        return "spiral"
    return (_COMPLEX_NAME if oscillatory else _REAL_NAME)[lead]


def eigenmodes(A: np.ndarray, state_names: Sequence[str], reference_speed: float) -> list[Mode]:
    """Modes of one state matrix ``A`` (states ``state_names``), fastest first; ``reference_speed``
    (m/s) as in :func:`motion_shares`. Returns a list of :class:`Mode`."""
    lam, vec = np.linalg.eig(np.asarray(A, dtype=float))
    out = []
    for j in np.argsort(-np.abs(lam)):
        ev = complex(lam[j])
        if ev.imag < -1e-12 * max(1.0, abs(ev)):
            continue  # the conjugate of a listed pair
        ev = complex(ev.real, max(ev.imag, 0.0))
        wn = abs(ev)
        shares = motion_shares(vec[:, j], ev, state_names, reference_speed)
        out.append(
            Mode(
                eigenvalue=ev,
                name=name_mode(shares, ev.imag > 0, vec[:, j], state_names),
                natural_frequency=wn,
                damping=(-ev.real / wn) if wn > 0 else 0.0,
                time_constant=(-1.0 / ev.real) if ev.real != 0 else math.inf,
                period=(2 * math.pi / ev.imag) if ev.imag > 0 else math.inf,
                shares=shares,
                eigenvector=vec[:, j],
            )
        )
    return out


def modes_of(lm: LinearModel) -> list[list[Mode]]:
    """Modes of every linearisation in ``lm`` (a LinearModel; reference speed: the operating
    airspeed). Returns one list of :class:`Mode` per linearisation."""
    names = list(lm.state_names)
    speeds = [
        np.linalg.norm([x[names.index(n)] for n in ("u", "v", "w") if n in names]) for x in lm.x0
    ]
    return [eigenmodes(lm.A[i], names, speeds[i]) for i in range(len(lm))]


def mode_table(lm: LinearModel) -> list[dict]:
    """One record per mode and linearisation of ``lm`` (a LinearModel): index, fuel_fraction and t
    where known, then :meth:`Mode.to_record` (SI units)."""
    rows = []
    for i, ms in enumerate(modes_of(lm)):
        for m in ms:
            row = {"index": i}
            if lm.fuel_fraction is not None:
                row["fuel_fraction"] = float(lm.fuel_fraction[i])
            if lm.t is not None:
                row["t"] = float(lm.t[i])
            rows.append({**row, **m.to_record()})
    return rows


def format_table(rows: list[dict]) -> str:
    """A fixed-width text table of ``rows``, the records of :func:`mode_table`."""
    head = (
        f"{'fuel':>6} {'mode':<18} {'Re (1/s)':>10} {'Im (rad/s)':>10} {'wn (rad/s)':>10} "
        f"{'zeta':>7} {'tau (s)':>9} {'T (s)':>9}"
    )
    lines = [head]
    for r in rows:
        tau = "inf" if r["time_constant"] is None else f"{r['time_constant']:.3g}"
        per = "-" if r["period"] is None else f"{r['period']:.3g}"
        ff = f"{r['fuel_fraction']:.3f}" if "fuel_fraction" in r else f"{r['index']:d}"
        lines.append(
            f"{ff:>6} {r['name']:<18} {r['real']:>10.4f} {r['imag']:>10.4f} "
            f"{r['natural_frequency']:>10.4f} {r['damping']:>7.3f} {tau:>9} {per:>9}"
        )
    return "\n".join(lines)
