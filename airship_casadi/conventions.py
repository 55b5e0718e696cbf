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
* State, control and wind vectors: their entries, units and groups are written once, in
  :mod:`airship_casadi.layout`.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["skew", "rotation_body_from_ned", "euler_rates"]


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
