"""Independent NumPy reference physics for the tests (not product code).

Written from first principles — a rigid body (mass M at c, inertia I about the CV) plus point
masses for the fuel — with SciPy's own rotation convention, so it shares no physics code with the
model (it reads the state by name through airship_casadi.layout).
"""

import numpy as np
from scipy.spatial.transform import Rotation

from airship_casadi.layout import state_layout


def r_ib(phi, theta, psi):
    """Body-to-NED rotation for ZYX Euler angles (intrinsic yaw, pitch, roll)."""
    return Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()


def cross(a, b):
    """``a x b`` of two 3-vectors: :func:`numpy.cross` without its axis handling, which costs
    most of an integrand's time called thousands of times by an ODE solver."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def burn(burn_rate, thrust):
    """Fuel flow (kg/s, > 0) of an engine giving ``thrust`` N: the exact law ``b |T|`` (the
    model rounds ``|T|`` off only below ``thrust_smoothing``, where no test runs an engine)."""
    return burn_rate * abs(thrust)


def fuel_cm(tank, m):
    """CM of m kg of fuel in a flat-level box tank (z down)."""
    area = tank.footprint[0] * tank.footprint[1]
    return np.array(tank.full_cm) + [0.0, 0.0, (tank.capacity - m) / (2 * tank.fuel_density * area)]


def fuel_cm_rate(tank, mdot):
    area = tank.footprint[0] * tank.footprint[1]
    return np.array([0.0, 0.0, -mdot / (2 * tank.fuel_density * area)])


def particles(params, x, mdot=None):
    """(mass, body position, body-relative velocity) of the lumped parts; the rigid part
    separately."""
    k = params.n_tanks
    mdot = np.zeros(k) if mdot is None else mdot
    fuel = x[state_layout(k).slice("fuel")]
    return [
        (fuel[j], fuel_cm(t, fuel[j]), fuel_cm_rate(t, mdot[j])) for j, t in enumerate(params.tanks)
    ]


def momenta_inertial(params, x, wind_ned=None, mdot=None):
    """Linear momentum and angular momentum about the NED origin of rigid part + fuel, NED axes."""
    wind_ned = np.zeros(3) if wind_ned is None else wind_ned
    lay = state_layout(params.n_tanks)
    R = r_ib(*x[lay.slice("attitude")])
    V = x[lay.slice("velocity")] + R.T @ wind_ned  # ground velocity of the CV, body axes
    w = x[lay.slice("rates")]
    M, c, I_M = params.rigid_mass, np.array(params.rigid_cm), np.array(params.rigid_inertia)
    p_b = M * (V + np.cross(w, c))
    h_b = I_M @ w + M * np.cross(c, V)  # about the CV
    for m, rho, rho_d in particles(params, x, mdot):
        v = V + np.cross(w, rho) + rho_d
        p_b = p_b + m * v
        h_b = h_b + m * np.cross(rho, v)
    p = R @ p_b
    h = R @ h_b + np.cross(x[lay.slice("position")], p)
    return p, h


def kinetic_energy(params, x, wind_ned=None):
    wind_ned = np.zeros(3) if wind_ned is None else wind_ned
    lay = state_layout(params.n_tanks)
    R = r_ib(*x[lay.slice("attitude")])
    V = x[lay.slice("velocity")] + R.T @ wind_ned
    w = x[lay.slice("rates")]
    M, c, I_M = params.rigid_mass, np.array(params.rigid_cm), np.array(params.rigid_inertia)
    ke = 0.5 * M * V @ V + M * V @ np.cross(w, c) + 0.5 * w @ I_M @ w
    for m, rho, _ in particles(params, x):
        v = V + np.cross(w, rho)
        ke += 0.5 * m * v @ v
    return ke


def rigid_mass_matrix(params, fuel):
    """The 6x6 mass matrix of rigid part + fuel point masses about the CV (body axes)."""
    M, c, I_M = params.rigid_mass, np.array(params.rigid_cm), np.array(params.rigid_inertia)
    mt, s, J = M, M * c, I_M.copy()
    for t, m in zip(params.tanks, fuel):
        rho = fuel_cm(t, m)
        mt += m
        s = s + m * rho
        J = J + m * (rho @ rho * np.eye(3) - np.outer(rho, rho))
    S = np.array([[0, -s[2], s[1]], [s[2], 0, -s[0]], [-s[1], s[0], 0]])
    return np.block([[mt * np.eye(3), -S], [S, J]]), mt, s, J


def aero_loads(params, U, de=0.0, dr=0.0):
    """The paper's aerodynamic force and moment about the CV (Eqs. 22-24, 29) for the body air
    velocity U (m/s), body axes."""
    u, v, w = U
    c = params.aero
    a, b = np.arctan2(w, u), np.arctan2(v, np.hypot(u, w))
    qbar = 0.5 * params.air_density * (u * u + v * v + w * w)

    def side(k1, k2, k3, k4, angle, defl):
        s = np.sin(angle)
        return (
            k1 * np.cos(angle / 2) * np.sin(2 * angle)
            + k2 * np.sin(2 * angle)
            + k3 * s * abs(s)
            + 2 * k4 * defl
        )

    force = qbar * np.array(
        [
            c.CX1 * np.cos(a) ** 2 * np.cos(b) ** 2 + c.CX2 * np.sin(2 * a) * np.sin(a / 2),
            side(c.CY1, c.CY2, c.CY3, c.CY4, b, dr),
            side(c.CZ1, c.CZ2, c.CZ3, c.CZ4, a, de),
        ]
    )
    moment = qbar * np.array(
        [
            c.CL2 * np.sin(b) * abs(np.sin(b)),
            side(c.CM1, c.CM2, c.CM3, c.CM4, a, de),
            side(c.CN1, c.CN2, c.CN3, c.CN4, b, dr),
        ]
    )
    return force, moment
