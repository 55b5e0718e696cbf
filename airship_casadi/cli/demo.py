"""``airship-casadi demo``: evaluate the model once at a point and print the state derivative."""

from __future__ import annotations

import argparse

from . import SUBCOMMANDS
from .options import (
    add_airship_arguments,
    add_codegen_argument,
    codegen_switch,
    number,
    one_line_errors,
    params_from_args,
)

__all__ = ["register", "run"]


def register(sub) -> None:
    p = sub.add_parser(
        "demo",
        help=SUBCOMMANDS["demo"],
        description="Evaluate the AS500 equations of motion once, at a level hover (with "
        "--codegen, as compiled C code).",
    )
    one_line_errors(p)
    p.add_argument("--thrust", type=number, default=20.0, help="main thrust T_main (N), default 20")
    p.add_argument("--altitude", type=number, default=20.0, help="altitude (m), default 20")
    add_airship_arguments(p)
    add_codegen_argument(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from ..codegen import compiled
    from ..model import AirshipModel

    params = params_from_args(args)
    model = AirshipModel(params)
    x = model.hover_state(args.altitude)
    u = model.controls(T_main=args.thrust)
    f = compiled(model.f, codegen_switch(args))  # model.f itself when --codegen off
    xdot = np.asarray(f(x, u, model.check_wind(None))).ravel()
    print(
        f"{params.name}: state derivative at hover, altitude {args.altitude} m, T_main "
        f"{args.thrust} N"
    )
    for name, value in zip(model.state_names, xdot):
        print(f"  d{name}/dt = {value: .6e}")
    print(f"  ({model.f.n_instructions()} SX instructions in model.f)")
    return 0 if np.all(np.isfinite(xdot)) else 1
