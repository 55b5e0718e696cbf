"""``airship-casadi demo``: evaluate the model once at a point and print the state derivative."""

from __future__ import annotations

import argparse

import numpy as np

from .options import add_airship_arguments, number, one_line_errors, params_from_args

__all__ = ["register", "run"]


def register(sub) -> None:
    p = sub.add_parser(
        "demo",
        help="evaluate the AS500 dynamics at hover with a given thrust",
        description="Evaluate the AS500 equations of motion once, at a level hover.",
    )
    one_line_errors(p)
    p.add_argument("--thrust", type=number, default=20.0, help="main thrust T_main (N), default 20")
    p.add_argument("--altitude", type=number, default=20.0, help="altitude (m), default 20")
    add_airship_arguments(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..model import AirshipModel

    params = params_from_args(args)
    model = AirshipModel(params)
    x = model.hover_state(args.altitude)
    xdot = model.xdot(x, model.controls(T_main=args.thrust))
    print(
        f"{params.name}: state derivative at hover, altitude {args.altitude} m, T_main "
        f"{args.thrust} N"
    )
    for name, value in zip(model.state_names, xdot):
        print(f"  d{name}/dt = {value: .6e}")
    print(f"  ({model.f.n_instructions()} SX instructions in model.f)")
    return 0 if np.all(np.isfinite(xdot)) else 1
