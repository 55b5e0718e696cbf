"""``airship-casadi estimate LOG``: the state, the fuel masses and the sensor biases of a recorded
flight, by an EKF, a UKF or an MHE on the model (``docs/estimation.md``)."""

from __future__ import annotations

import argparse

from . import SUBCOMMANDS
from .options import (
    add_airship_arguments,
    add_codegen_argument,
    codegen_switch,
    one_line_errors,
    output_file,
    params_from_args,
    positive,
)

__all__ = ["register", "run"]


def register(sub) -> None:
    p = one_line_errors(
        sub.add_parser(
            "estimate",
            usage="airship-casadi estimate LOG [options]",
            help=SUBCOMMANDS["estimate"],
            description="Estimate the state, the fuel masses and the sensor biases of a "
            "recorded flight. LOG (.csv or .npz) holds the time t one IMU period apart, every "
            "control channel and a channel per sensor channel (imu_fx ... imu_wz, gnss_x ... "
            "gnss_vd, baro_altitude, airspeed, heading, gauge_1 ...; NaN where the sensor gave "
            "no sample). The estimates and their standard deviations (std_<name>) are written "
            "to --out.",
        )
    )
    p.add_argument("log", metavar="LOG", help="recorded flight (.csv or .npz)")
    p.add_argument("--filter", choices=("ekf", "ukf", "mhe"), default="ekf", help="estimator")
    p.add_argument(
        "--sensors",
        default=None,
        metavar="FILE.toml",
        help="sensor file ([sensors.<kind>] sections; default: every sensor with its defaults)",
    )
    p.add_argument(
        "--fuel-guess",
        type=positive,
        default=None,
        metavar="KG",
        help="fuel in each tank at the log's start (kg; default the parameters' fuel)",
    )
    p.add_argument(
        "--fuel-std", type=positive, default=0.3, metavar="KG", help="its 1-sigma doubt (kg)"
    )
    p.add_argument(
        "--out",
        type=output_file(".csv", ".npz"),
        required=True,
        metavar="FILE",
        help="estimates file (.csv or .npz, written atomically)",
    )
    add_airship_arguments(p.add_argument_group("airship"))
    add_codegen_argument(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..estimation import EKF, MHE, UKF, FilterModel, SensorSuite
    from ..model import AirshipModel
    from ..trajectory import load_trajectory

    params = params_from_args(args)
    model = AirshipModel(params)
    k = params.n_tanks
    suite = (
        SensorSuite.default(k) if args.sensors is None else SensorSuite.from_toml(args.sensors, k)
    )
    meas = suite.from_log(model, load_trajectory(args.log))
    fm = FilterModel(model, suite)
    start = _start(model, suite, meas, args.fuel_guess)
    mean, cov = fm.prior(start, args.fuel_std)
    cg = codegen_switch(args)
    estimator = {"ekf": EKF, "ukf": UKF}.get(args.filter)
    est = (estimator(fm, codegen=cg) if estimator else MHE(fm, codegen=cg)).run(meas, mean, cov)
    traj = est.to_trajectory()
    (traj.to_npz if args.out.suffix.lower() == ".npz" else traj.to_csv)(args.out)
    fuel = [
        f"{est.mean[-1, fm.index(n)]:.4f} +- {est.std[-1, fm.index(n)]:.4f} kg"
        for n in model.layout.state.group("fuel")
    ]
    print(
        f"{args.filter}: {est.t.size} estimates to {args.out}; fuel at t = {est.t[-1]:g} s: "
        + ", ".join(fuel)
    )
    if est.partial:
        print(f"partial: {est.message}")
        return 1
    return 0


def _start(model, suite, meas, fuel_guess):
    """A start state from the log's first samples: position from the first GNSS fix, altitude
    from the barometer, heading from the magnetometer, at rest, fuel as guessed."""
    import numpy as np

    lay = model.layout.state
    fuel = None if fuel_guess is None else [fuel_guess] * model.params.n_tanks
    x0 = model.hover_state(0.0, fuel=fuel)

    def first(kind, channel):
        if kind not in suite:
            return None
        col = meas.values[kind][:, suite[kind].channels.index(channel)]
        ok = np.flatnonzero(np.isfinite(col))
        return float(col[ok[0]]) if ok.size else None

    for name, kind, channel in (
        ("x", "gnss", "gnss_x"),
        ("y", "gnss", "gnss_y"),
        ("z", "gnss", "gnss_z"),
        ("psi", "magnetometer", "heading"),
    ):
        v = first(kind, channel)
        if v is not None:
            x0[lay.index(name)] = v
    alt = first("baro", "baro_altitude")
    if alt is not None:
        x0[lay.index("z")] = -alt
    return x0
