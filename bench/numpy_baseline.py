"""A plain NumPy implementation of the airship equations of motion (benchmark baseline).

This is NOT product code: it is the reference that the benchmarks time ``model.f`` against, and an
independent cross-check of ``airship_casadi/model.py``
(``tests/model/test_numpy_baseline.py`` compares
the two at many random points). It is written from the physics, not translated from the CasADi
code:

* System "rigid airship + fuel lumps" about the centre of volume (CV), body axes (x fwd, y right,
  z down); state ``[x, y, z, phi, theta, psi, u, v, w, p, q, r, m_fuel_1..k]`` where ``(u, v, w)``
  is the CV's velocity relative to the air; wind ``[Wx, Wy, Wz, dWx, dWy, dWz]`` in NED.
* Momenta of the system: ``P = Σ m v_point`` and ``H = Σ m r × v_point`` with the point velocity
  ``V + ω × r + ṙ`` (``V = U + R W`` the CV's ground velocity, ``ṙ`` the fuel CM's body rate).
* Variable-mass balance laws (fuel leaving at the engines with zero relative velocity):
  ``Ṗ + ω × P = F + Σ ṁ_l v_port,l`` and ``Ḣ + ω × H + V × P = M + Σ ṁ_l ρ_l × v_port,l``.
  Expanding ``Ṗ``, ``Ḣ`` by the product rule leaves a linear system in ``(U̇, ω̇)``; the added
  mass ``ρ_air [[A1, A2], [M2, M1]]`` multiplies the same accelerations (Eqs. 21, 27).
* Tank fuel CM from a flat fuel level in a box tank; the fuel flow of each engine is
  ``-burn_rate * |T|``, with ``|T|`` rounded off only for ``|T| < delta`` (``thrust_smoothing``)
  by the C² even polynomial ``delta (15/8 s^2 - 5/4 s^4 + 3/8 s^6)``, ``s = T / delta``; thrust
  and flow fade out linearly over the last ``dry_threshold`` kg of the feeding tank.
* Mass moved on purpose: a transfer line's pump moves fuel from one tank to another (no port);
  a ballonet's air is a further lump at its centre, its blower brings air in with the
  atmosphere's velocity ``W`` (a port with inflow), its valve lets it out with the body's
  velocity; each flow fades out over ``dry_threshold`` kg at empty and at full. With fixed-volume
  buoyancy the lifting gas (mass ``rho_gas V``) fills the envelope less the ballonets' air, which
  shifts its weight's point of action.

Units SI, angles in radians. The per-point function is :meth:`NumpyAirship.xdot`.
"""

from __future__ import annotations

import numpy as np

from airship_casadi.layout import system_layout
from airship_casadi.params import AirshipParams

_SPEED_FLOOR = 1e-12  # (m/s)^2, the model's hover guard of the flow angles
_E3 = np.array([0.0, 0.0, 1.0])
_EY = np.array([0.0, 1.0, 0.0])


def _rotation_body_from_ned(phi: float, theta: float, psi: float) -> np.ndarray:
    """R_BI = Rx(phi) Ry(theta) Rz(psi) as a product of elementary rotations."""
    c, s = np.cos, np.sin
    rx = np.array([[1, 0, 0], [0, c(phi), s(phi)], [0, -s(phi), c(phi)]])
    ry = np.array([[c(theta), 0, -s(theta)], [0, 1, 0], [s(theta), 0, c(theta)]])
    rz = np.array([[c(psi), s(psi), 0], [-s(psi), c(psi), 0], [0, 0, 1]])
    return rx @ ry @ rz


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (``np.cross`` is several times slower for a single pair)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _inertia_of_point(r: np.ndarray) -> np.ndarray:
    """Inertia of a unit point mass at r about the origin: |r|^2 I - r r^T."""
    return np.dot(r, r) * np.eye(3) - np.outer(r, r)


class NumpyAirship:
    """The airship's ``xdot(x, u, wind)`` in NumPy for one point (see the module docstring).

    The switches mirror ``AirshipModel``'s: ``time_varying_mass``, ``with_gravity``,
    ``with_aerodynamics``, ``with_added_mass``. The vectors are read by name through the package's
    layout (:mod:`airship_casadi.layout`); the physics is written out here independently.
    """

    def __init__(
        self,
        params: AirshipParams,
        time_varying_mass: bool = True,
        with_gravity: bool = True,
        with_aerodynamics: bool = True,
        with_added_mass: bool = True,
    ):
        self.p = params
        self.tvm, self.grav, self.aero_on, self.am_on = (
            time_varying_mass,
            with_gravity,
            with_aerodynamics,
            with_added_mass,
        )
        self.k = params.n_tanks
        lay = system_layout(params)
        self.nx = lay.state.size
        st, ct, wl = lay.state, lay.control, lay.wind
        self._pos, self._att = st.slice("position"), st.slice("attitude")
        self._vel, self._rates = st.slice("velocity"), st.slice("rates")
        self._fuel = st.slice("fuel")
        self._air = st.indices("air")
        self.nb = params.n_ballonets
        self.lines = [
            (
                params.tank_index(ln.from_tank),
                params.tank_index(ln.to_tank),
                ct.index(f"pump_{i + 1}"),
            )
            for i, ln in enumerate(params.transfer_lines)
        ]
        self.capacity = params.capacities()
        self.ballonets = [
            (
                np.array(b.center),
                b.capacity(params.air_density),
                ct.index(f"blower_{i + 1}"),
                ct.index(f"valve_{i + 1}"),
            )
            for i, b in enumerate(params.ballonets)
        ]
        self._gamma, self._de, self._dr = (
            ct.index("gamma"),
            ct.index("delta_e"),
            ct.index("delta_r"),
        )
        self._wv, self._wr = wl.slice("velocity"), wl.slice("rate")
        self.first_moment_rigid = params.rigid_mass * np.array(params.rigid_cm)
        self.inertia_rigid = np.array(params.rigid_inertia)
        self.added = params.air_density * params.added_mass.matrix6()
        # tank geometry: fuel CM = base + slope * m  (flat level in a box, z down)
        self.tank_base = np.array([[t.full_cm[0], t.full_cm[1], t.floor_z] for t in params.tanks])
        self.tank_slope = np.array(
            [
                [0.0, 0.0, -0.5 / (t.fuel_density * t.footprint[0] * t.footprint[1])]
                for t in params.tanks
            ]
        )
        self.engines = [
            (
                params.tank_index(e.tank),
                np.array(e.position),
                e.axis,
                ct.index(e.thrust_input),
                e.share,
                e.burn_rate,
            )
            for e in params.engines
        ]

    # ------------------------------------------------------------------ pieces
    def _aero(self, U: np.ndarray, de: float, dr: float) -> tuple[np.ndarray, np.ndarray]:
        c = self.p.aero
        u, v, w = U
        uw2 = u * u + w * w
        v2 = uw2 + v * v
        alpha = np.arctan2(w, u) if uw2 > _SPEED_FLOOR else 0.0
        beta = (
            np.arctan2(v, np.sqrt(uw2) if uw2 > _SPEED_FLOOR else 0.0) if v2 > _SPEED_FLOOR else 0.0
        )
        q = 0.5 * self.p.air_density * v2
        sa, sb = np.sin(alpha), np.sin(beta)
        s2a, s2b = np.sin(2 * alpha), np.sin(2 * beta)
        force = q * np.array(
            [
                c.CX1 * np.cos(alpha) ** 2 * np.cos(beta) ** 2 + c.CX2 * s2a * np.sin(alpha / 2),
                c.CY1 * np.cos(beta / 2) * s2b
                + c.CY2 * s2b
                + c.CY3 * sb * abs(sb)
                + 2 * c.CY4 * dr,
                c.CZ1 * np.cos(alpha / 2) * s2a
                + c.CZ2 * s2a
                + c.CZ3 * sa * abs(sa)
                + 2 * c.CZ4 * de,
            ]
        )
        moment = q * np.array(
            [
                c.CL2 * sb * abs(sb),
                c.CM1 * np.cos(alpha / 2) * s2a
                + c.CM2 * s2a
                + c.CM3 * sa * abs(sa)
                + 2 * c.CM4 * de,
                c.CN1 * np.cos(beta / 2) * s2b
                + c.CN2 * s2b
                + c.CN3 * sb * abs(sb)
                + 2 * c.CN4 * dr,
            ]
        )
        return force, moment

    def _engines(self, m: np.ndarray, ctrl: np.ndarray):
        """Thrust forces/points, port flows, and per-tank ṁ_j and ∂ṁ_j/∂m_j (for the fuel CM's
        ρ̈)."""
        delta, dry = self.p.thrust_smoothing, self.p.dry_threshold
        gamma = ctrl[self._gamma]
        tilt = np.array([np.cos(gamma), 0.0, np.sin(gamma)])
        mdot = np.zeros(self.k)
        dmdot_dm = np.zeros(self.k)
        thrusts, ports = [], []
        for j, pos, axis, ic, share, burn in self.engines:
            T = share * ctrl[ic]
            if self.tvm:
                level = m[j] / dry
                fade = min(max(level, 0.0), 1.0)
                fade_slope = 1.0 / dry if 0.0 < level < 1.0 else 0.0
                s = T / delta
                magnitude = (
                    abs(T) if abs(s) >= 1.0 else delta * (1.875 * s**2 - 1.25 * s**4 + 0.375 * s**6)
                )
                flow = -burn * magnitude * fade
                mdot[j] += flow
                dmdot_dm[j] += -burn * magnitude * fade_slope
                ports.append((pos, flow))
                T = T * fade
            thrusts.append((pos, T * (tilt if axis == "tilt" else _EY)))
        return thrusts, ports, mdot, dmdot_dm

    def _fade(self, level: float) -> tuple[float, float]:
        """The fade factor of a flow with ``level`` kg left before its end, and its slope."""
        r = level / self.p.dry_threshold
        return min(max(r, 0.0), 1.0), (1.0 / self.p.dry_threshold if 0.0 < r < 1.0 else 0.0)

    def _transfers(self, m: np.ndarray, ctrl: np.ndarray):
        """Per-tank rate of the transfer lines and its Jacobian in the tank masses (k x k)."""
        mdot, jac = np.zeros(self.k), np.zeros((self.k, self.k))
        for a, b, ic in self.lines if self.tvm else ():
            q = ctrl[ic]
            src_a, dsrc_a = self._fade(m[a])
            src_b, dsrc_b = self._fade(m[b])
            room_a, droom_a = self._fade(self.capacity[a] - m[a])
            room_b, droom_b = self._fade(self.capacity[b] - m[b])
            fwd, back = max(q, 0.0), min(q, 0.0)
            moved = fwd * src_a * room_b + back * src_b * room_a
            d_moved = np.zeros(self.k)
            d_moved[a] = fwd * dsrc_a * room_b - back * src_b * droom_a
            d_moved[b] = -fwd * src_a * droom_b + back * dsrc_b * room_a
            mdot[a] -= moved
            mdot[b] += moved
            jac[a] -= d_moved
            jac[b] += d_moved
        return mdot, jac

    # ------------------------------------------------------------------ the dynamics
    def xdot(self, x: np.ndarray, ctrl: np.ndarray, wind: np.ndarray) -> np.ndarray:
        """State derivative at one point (SI, radians); same layout as ``AirshipModel.f``."""
        x = np.asarray(x, dtype=float)
        ctrl = np.asarray(ctrl, dtype=float)
        wind = np.asarray(wind, dtype=float)
        phi, theta, psi = x[self._att]
        U, om = x[self._vel], x[self._rates]
        m = x[self._fuel]
        W, dW = wind[self._wv], wind[self._wr]
        R = _rotation_body_from_ned(phi, theta, psi)
        RW = R @ W
        V = U + RW
        a_wind = R @ dW - _cross(om, RW)  # V̇ - U̇ (frame rotation of the wind)

        thrusts, ports, mdot, dmdot_dm = self._engines(m, ctrl)
        rates = dmdot_dm * mdot  # d(mdot_j)/dt along the flow, for rho_dd
        if self.lines:
            moved, jac = self._transfers(m, ctrl)
            mdot = mdot + moved
            rates = dmdot_dm * mdot + jac @ mdot
        rho = self.tank_base + self.tank_slope * m[:, None]  # fuel CMs (k x 3)
        rho_d = self.tank_slope * mdot[:, None]  # their body rates
        rho_dd = self.tank_slope * rates[:, None]  # d/dt of rho_d along the flow

        mt = self.p.rigid_mass + m.sum()
        s = self.first_moment_rigid + m @ rho
        s_d = mdot @ rho + m @ rho_d
        J = self.inertia_rigid.copy()
        J_d = np.zeros((3, 3))
        for j in range(self.k):
            J += m[j] * _inertia_of_point(rho[j])
            r, rd = rho[j], rho_d[j]
            J_d += mdot[j] * _inertia_of_point(r) + m[j] * (
                2 * np.dot(r, rd) * np.eye(3) - np.outer(rd, r) - np.outer(r, rd)
            )
        air = x[self._air]
        air_dot = np.zeros(self.nb)
        intakes = []
        for i, (c, cap, ib, iv) in enumerate(self.ballonets):  # air: lumps fixed in the body
            if self.tvm:
                blown = ctrl[ib] * self._fade(cap - air[i])[0]
                vented = -ctrl[iv] * self._fade(air[i])[0]
                air_dot[i] = blown + vented
                ports.append((c, vented))
                intakes.append((c, blown))
            mt += air[i]
            s = s + air[i] * c
            s_d = s_d + air_dot[i] * c
            J += air[i] * _inertia_of_point(c)
            J_d += air_dot[i] * _inertia_of_point(c)
        rel_P = m @ rho_d  # Σ m_j ρ̇_j
        rel_H = sum(m[j] * _cross(rho[j], rho_d[j]) for j in range(self.k))
        P = mt * V + _cross(om, s) + rel_P
        H = _cross(s, V) + J @ om + rel_H

        # Ṗ = mt U̇ - s × ω̇ + P_known ;  Ḣ = s × U̇ + J ω̇ + H_known
        P_known = (
            (mdot.sum() + air_dot.sum()) * V
            + mt * a_wind
            + _cross(om, s_d)
            + mdot @ rho_d
            + m @ rho_dd
        )
        H_known = (
            _cross(s_d, V)
            + _cross(s, a_wind)
            + J_d @ om
            + sum(
                mdot[j] * _cross(rho[j], rho_d[j]) + m[j] * _cross(rho[j], rho_dd[j])
                for j in range(self.k)
            )
        )

        F = np.zeros(3)
        Mo = np.zeros(3)
        for pos, force in thrusts:
            F += force
            Mo += _cross(pos, force)
        if self.grav:
            g = self.p.gravity
            down = R @ _E3  # NED "down" in body axes
            if self.p.buoyancy.mode == "neutral":
                lift = mt * g
            else:
                lift = (self.p.air_density - self.p.buoyancy.gas_density) * self.p.volume * g
            F += (mt * g - lift) * down
            center = np.array(self.p.buoyancy.center)
            Mo += _cross(s, g * down) - lift * _cross(center, down)
            if self.nb and self.p.buoyancy.mode == "fixed_volume":
                # gas of mass rho_gas V in the envelope less the ballonets' air volume
                vol = air / self.p.air_density
                gas_cm = (
                    self.p.volume * center - sum(v * c for v, (c, *_) in zip(vol, self.ballonets))
                ) / (self.p.volume - vol.sum())
                gas = self.p.buoyancy.gas_density * self.p.volume * g
                Mo += gas * _cross(gas_cm - center, down)
        if self.aero_on:
            A0, M0 = self._aero(U, ctrl[self._de], ctrl[self._dr])
            F += A0
            Mo += M0
        for pos, flow in ports:
            v_port = V + _cross(om, pos)
            F += flow * v_port
            Mo += flow * _cross(pos, v_port)
        for pos, flow in intakes:  # air at rest in the moving atmosphere: velocity W
            F += flow * RW
            Mo += flow * _cross(pos, RW)

        Sx = np.array([[0, -s[2], s[1]], [s[2], 0, -s[0]], [-s[1], s[0], 0]])
        A = self.added.copy() if self.am_on else np.zeros((6, 6))
        A[:3, :3] += mt * np.eye(3)
        A[:3, 3:] -= Sx
        A[3:, :3] += Sx
        A[3:, 3:] += J
        b = np.concatenate(
            [F - _cross(om, P) - P_known, Mo - _cross(om, H) - _cross(V, P) - H_known]
        )
        acc = np.linalg.solve(A, b)

        p_, q_, r_ = om
        cf, sf, ct, tt = np.cos(phi), np.sin(phi), np.cos(theta), np.tan(theta)
        euler_dot = np.array(
            [p_ + tt * (q_ * sf + r_ * cf), q_ * cf - r_ * sf, (q_ * sf + r_ * cf) / ct]
        )
        pos_dot = R.T @ U + W
        out = np.zeros(self.nx)
        out[self._pos], out[self._att] = pos_dot, euler_dot
        out[self._vel], out[self._rates] = acc[:3], acc[3:]
        out[self._fuel] = mdot if self.tvm else 0.0
        out[self._air] = air_dot
        return out

    def ode(self, ctrl: np.ndarray, wind: np.ndarray | None = None):
        """``fun(t, x)`` for ``scipy.integrate.solve_ivp`` with constant controls and wind."""
        ctrl = np.asarray(ctrl, dtype=float)
        wind = np.zeros(6) if wind is None else np.asarray(wind, dtype=float)
        return lambda t, x: self.xdot(x, ctrl, wind)
