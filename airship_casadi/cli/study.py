"""``airship-casadi study SPEC.toml --out DIR``: a parameter study — many cases of one job over a
grid or a seeded random sample — on local processes or a Dask cluster, into one tidy table.

The spec file is described in ``docs/studies.md`` (and :mod:`airship_casadi.studies.spec`);
values in it are SI, angles in radians. Exit status: 0 when every case succeeded, 1 when some
failed or were lost (their rows say why), 2 for a bad spec or option, 130 when interrupted (the
finished rows stay in ``DIR.partial``; ``--resume`` runs the rest).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import SUBCOMMANDS
from .options import integer_at_least, one_line_errors

__all__ = ["register", "run"]


def register(sub) -> None:
    p = one_line_errors(
        sub.add_parser(
            "study",
            usage="airship-casadi study SPEC.toml --out DIR [--workers N | --scheduler ADDRESS | "
            "--local-cluster N] [--resume]",
            help=SUBCOMMANDS["study"],
            description="Run the study of SPEC.toml (job, base airship, axes; docs/studies.md) "
            "into DIR: table.csv, table.parquet (with pyarrow), timings.csv, study.json and, "
            "for a two-axis study, study.png. Rows are kept as they finish in DIR.partial.",
        )
    )
    p.add_argument("spec", type=Path, metavar="SPEC.toml", help="the study spec (TOML)")
    p.add_argument(
        "--out", required=True, type=Path, metavar="DIR", help="output folder (replaced when done)"
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=integer_at_least("--workers", 1),
        default=None,
        metavar="N",
        help="local worker processes (default: every core; 1 = in this process)",
    )
    where.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on the workers of this Dask scheduler (tcp://host:8786; needs the dask extra)",
    )
    where.add_argument(
        "--local-cluster",
        type=integer_at_least("--local-cluster", 1),
        default=None,
        metavar="N",
        help="start a local Dask cluster of N worker processes (needs the dask extra)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted study in DIR.partial: run only the cases without a row",
    )
    p.add_argument(
        "--chunk",
        type=integer_at_least("--chunk", 1),
        default=None,
        metavar="N",
        help="cases per task (default: about 8 tasks per worker, at most 50 cases)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..studies import load_spec, run_study, study_executor

    spec = load_spec(args.spec)
    t0 = time.perf_counter()
    with study_executor(args.workers, args.scheduler, args.local_cluster) as ex:
        result = run_study(
            spec,
            args.out,
            executor=ex.executor,
            workers=ex.workers,
            resume=args.resume,
            chunk_size=args.chunk,
            progress=not args.no_progress,
        )
    c = result.counts
    files = sorted(p.name for p in Path(args.out).iterdir() if p.name != "MANIFEST.json")
    print(
        f"study {spec.job.name}: {len(result.records)} cases ({c['ok']} ok, {c['failed']} failed, "
        f"{c['lost']} lost; {result.ran} run now) in {time.perf_counter() - t0:.1f} s on "
        f"{ex.description} -> {args.out}/ ({', '.join(files)})",
        file=sys.stderr,
    )
    if not result.complete:
        print(
            f"study: {c['lost']} cases were lost with their workers; --resume runs them again",
            file=sys.stderr,
        )
    return 0 if c["failed"] == c["lost"] == 0 else 1
