"""``airship-casadi study SPEC.toml --out DIR``: a parameter study — many cases of one job over a
grid or a seeded random sample — on local processes or a Dask cluster, into one tidy table.

The spec file is described in ``docs/studies.md`` (and :mod:`airship_casadi.studies.spec`);
values in it are SI, angles in radians. Exit status: 0 when every case succeeded, 1 when some
failed or were lost (their rows say why), 2 for a bad spec or option (or a Dask scheduler that
went away mid-study), 130 when interrupted (in both cases the finished rows stay in
``DIR.partial``; ``--resume`` runs the rest).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..errors import InputError
from . import SUBCOMMANDS
from .options import integer_at_least, one_line_errors, positive

__all__ = ["register", "run"]


def register(sub) -> None:
    from ..studies.jobs import JOBS

    jobs = "; ".join(f"{name}: {text}" for name, text in JOBS.items()).replace("%", "%%")
    p = one_line_errors(
        sub.add_parser(
            "study",
            usage="airship-casadi study SPEC.toml --out DIR [--workers N | --scheduler ADDRESS | "
            "--local-cluster N] [--resume]",
            help=SUBCOMMANDS["study"],
            description="Run the study of SPEC.toml (job, base airship, axes; docs/studies.md) "
            "into DIR: table.csv, table.parquet (with pyarrow), timings.csv, study.json and, "
            "for a two-axis study, study.png. Rows are kept as they finish in DIR.partial. "
            f"The jobs (the spec's job = NAME; --plugin adds others): {jobs}.",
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
    dask = p.add_argument_group(
        "Dask",
        "A Dask scheduler runs what its clients send on every worker: anyone who can connect "
        "to its port can run code as the workers' user. Plain tcp:// has no encryption or "
        "authentication; between machines use tls:// and certificates (docs/studies.md).",
    )
    dask.add_argument(
        "--tls-ca-file",
        type=Path,
        default=None,
        metavar="PEM",
        help="certificate authority of a tls:// scheduler (with --tls-cert and --tls-key)",
    )
    dask.add_argument(
        "--tls-cert", type=Path, default=None, metavar="PEM", help="this client's certificate"
    )
    dask.add_argument(
        "--tls-key", type=Path, default=None, metavar="PEM", help="this client's private key"
    )
    dask.add_argument(
        "--connect-timeout",
        type=positive,
        default=None,
        metavar="S",
        help="bound of reaching the scheduler and asking its workers (s, default 20)",
    )
    dask.add_argument(
        "--worker-timeout",
        type=positive,
        default=None,
        metavar="S",
        help="longest wait for the scheduler's first worker (s, default 60)",
    )
    dask.add_argument(
        "--dashboard",
        action="store_true",
        help="serve the --local-cluster dashboard (loopback only, a random port; the link is "
        "printed)",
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

    tls = {"ca_file": args.tls_ca_file, "cert": args.tls_cert, "key": args.tls_key}
    given = [
        f"--{k.replace('_', '-')}" for k, v in vars(args).items() if k.startswith("tls_") and v
    ]
    if given and (len(given) < 3 or args.scheduler is None):
        raise InputError(
            "--tls-ca-file, --tls-cert and --tls-key go together, with a tls:// --scheduler; "
            f"got {given}"
        )
    if args.dashboard and args.local_cluster is None:
        raise InputError("--dashboard applies to --local-cluster only")
    spec = load_spec(args.spec)
    t0 = time.perf_counter()
    with study_executor(
        args.workers,
        args.scheduler,
        args.local_cluster,
        tls=tls if given else None,
        connect_timeout=args.connect_timeout,
        worker_timeout=args.worker_timeout,
        dashboard=args.dashboard,
    ) as ex:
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
