"""Conventions used everywhere in airship_casadi (written once, here).

* Units: SI throughout (m, s, kg, N, N·m, rad). Degrees appear only at the
  user-facing edge (CLI options and plot axes) and are labelled there.
* Inertial frame: NED (x north, y east, z down), flat Earth; altitude = -z.
* Body axes: x forward, y right, z down; origin at the centre of volume (CV),
  so the origin does not move when the centre of mass (CM) does.
* Attitude: ZYX Euler angles (psi yaw, theta pitch, phi roll).
  ``R_BI = Rx(phi) Ry(theta) Rz(psi)`` maps inertial components to body components.
* Skew matrix: ``skew(a) @ b == a × b`` (the usual convention). The paper prints
  ``S(a) b = b × a``, i.e. ``S_paper(a) = -skew(a)``; every term of the model was
  re-derived with the usual convention (see ``docs/model.md``).
* State, control and wind vectors: the names below, in this order.
"""

from __future__ import annotations

import casadi as ca

__all__ = [
    "RIGID_STATE_NAMES",
    "CONTROL_NAMES",
    "WIND_NAMES",
    "UNITS",
    "DESCRIPTIONS",
    "fuel_state_name",
    "unit",
    "skew",
    "rotation_body_from_ned",
    "euler_rates",
]

#: Rigid-body states, in order; the fuel masses m_fuel_1 … m_fuel_k follow.
RIGID_STATE_NAMES: tuple[str, ...] = (
    "x",
    "y",
    "z",
    "phi",
    "theta",
    "psi",
    "u",
    "v",
    "w",
    "p",
    "q",
    "r",
)
CONTROL_NAMES: tuple[str, ...] = ("T_main", "T_tail", "gamma", "delta_e", "delta_r")
WIND_NAMES: tuple[str, ...] = ("Wx", "Wy", "Wz", "dWx", "dWy", "dWz")

UNITS: dict[str, str] = {
    "x": "m",
    "y": "m",
    "z": "m",
    "phi": "rad",
    "theta": "rad",
    "psi": "rad",
    "u": "m/s",
    "v": "m/s",
    "w": "m/s",
    "p": "rad/s",
    "q": "rad/s",
    "r": "rad/s",
    "T_main": "N",
    "T_tail": "N",
    "gamma": "rad",
    "delta_e": "rad",
    "delta_r": "rad",
    "Wx": "m/s",
    "Wy": "m/s",
    "Wz": "m/s",
    "dWx": "m/s^2",
    "dWy": "m/s^2",
    "dWz": "m/s^2",
}

DESCRIPTIONS: dict[str, str] = {
    "x": "north position of the CV (NED)",
    "y": "east position of the CV (NED)",
    "z": "down position of the CV (NED); altitude = -z",
    "phi": "roll angle (ZYX Euler)",
    "theta": "pitch angle (ZYX Euler)",
    "psi": "yaw angle (ZYX Euler)",
    "u": "body-x velocity of the CV relative to the air",
    "v": "body-y velocity of the CV relative to the air",
    "w": "body-z velocity of the CV relative to the air",
    "p": "body-x angular rate",
    "q": "body-y angular rate",
    "r": "body-z angular rate",
    "T_main": "main (gondola) propeller thrust",
    "T_tail": "tail propeller thrust along body y",
    "gamma": "tilt angle of the main propellers in the body x-z plane",
    "delta_e": "elevator deflection",
    "delta_r": "rudder deflection",
    "Wx": "wind velocity, north",
    "Wy": "wind velocity, east",
    "Wz": "wind velocity, down",
    "dWx": "wind acceleration, north",
    "dWy": "wind acceleration, east",
    "dWz": "wind acceleration, down",
}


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
    return f"m_fuel_{j + 1}"


def unit(name: str) -> str:
    """SI unit of a state, control or wind channel.

    Parameters
    ----------
    name : str
        A state (``x`` … ``m_fuel_k``), control or wind name.

    Returns
    -------
    str
        The unit (``"m"``, ``"rad/s"``, ``"kg"`` …), ``""`` if the name is unknown.
    """
    if name.startswith("m_fuel_"):
        return "kg"
    return UNITS.get(name, "")


def skew(a):
    """Skew-symmetric matrix with ``skew(a) @ b = a × b`` (the usual convention, not the paper's S).

    Parameters
    ----------
    a : 3-vector (CasADi SX/MX/DM or numbers)
        Any vector, in whatever frame ``b`` is expressed.

    Returns
    -------
    casadi 3x3 matrix
    """
    return ca.vertcat(
        ca.horzcat(0, -a[2], a[1]),
        ca.horzcat(a[2], 0, -a[0]),
        ca.horzcat(-a[1], a[0], 0),
    )


def rotation_body_from_ned(phi, theta, psi):
    """R_BI for ZYX Euler angles: body components = R_BI @ NED components.

    Parameters
    ----------
    phi, theta, psi : float or CasADi expression
        Roll, pitch and yaw (rad).

    Returns
    -------
    casadi 3x3 matrix
        ``R_BI = Rx(phi) Ry(theta) Rz(psi)``; its transpose maps body to NED components.
    """
    cf, sf = ca.cos(phi), ca.sin(phi)
    ct, st = ca.cos(theta), ca.sin(theta)
    cp, sp = ca.cos(psi), ca.sin(psi)
    return ca.vertcat(
        ca.horzcat(ct * cp, ct * sp, -st),
        ca.horzcat(sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct),
        ca.horzcat(cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct),
    )


def euler_rates(phi, theta, p, q, r):
    """ZYX Euler-angle rates from body rates (singular at theta = ±90 deg).

    Parameters
    ----------
    phi, theta : float or CasADi expression
        Roll and pitch (rad).
    p, q, r : float or CasADi expression
        Body-axis angular rates (rad/s).

    Returns
    -------
    casadi 3-vector
        ``(phi_dot, theta_dot, psi_dot)`` (rad/s).
    """
    cf, sf = ca.cos(phi), ca.sin(phi)
    ct, tt = ca.cos(theta), ca.tan(theta)
    return ca.vertcat(
        p + tt * (q * sf + r * cf),
        q * cf - r * sf,
        (q * sf + r * cf) / ct,
    )
