"""Regenerate the results section of ``docs/control.md`` from stored comparison runs.

    python tools/control_doc.py [DIR|TABLE ...] [--study SPEC.toml [...]] [--doc docs/control.md]
                                [--table FILE.csv [--table-only]]

reads the per-run table (``runs.csv``) and the command line (``comparison.json``) of each
comparison folder ``DIR`` written by ``airship-casadi control compare --out DIR`` (or a stored
table ``TABLE``, ``.csv`` or ``.parquet``, with its ``command`` column) and the runs of each
``closed_loop`` study ``SPEC.toml`` run into the folder beside it of its name
(:func:`airship_casadi.cases.comparison_results.study_records`: complete or partial, its cases
not run yet counted as such), and replaces
the block between the results markers of ``--doc`` (default ``docs/control.md``) by the tables
of :func:`airship_casadi.cases.comparison_results.results_markdown` — the hand-written text
around the markers stays. ``--table FILE.csv`` also stores the merged per-run table (CSV, and
Parquet beside it when pyarrow is importable) — the one the block was made from, from which
the same command regenerates the block; with ``--table-only`` the document is left as it is.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    from airship_casadi.cases.comparison_results import (
        read_folders,
        results_markdown,
        study_records,
        update_results,
        write_table,
    )
    from airship_casadi.errors import InputError

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "folders", nargs="*", type=Path, help="comparison folders (compare --out) or runs tables"
    )
    p.add_argument(
        "--study",
        action="extend",
        nargs="+",
        type=Path,
        default=[],
        metavar="SPEC.toml",
        help="a closed_loop study spec; its runs are in the folder of its name beside it",
    )
    p.add_argument("--doc", type=Path, default=ROOT / "docs" / "control.md", help="the document")
    p.add_argument("--table", type=Path, default=None, help="also store the merged runs here")
    p.add_argument(
        "--table-only", action="store_true", help="store the --table, leave the document as it is"
    )
    args = p.parse_args(argv)
    if not args.folders and not args.study:
        p.error("give comparison folders, runs tables or --study specs")
    if args.table_only and args.table is None:
        p.error("--table-only needs --table FILE.csv")
    try:
        records = read_folders(args.folders)
        for spec in args.study:
            records += study_records(spec)
        if args.table is not None:
            write_table(args.table, records)
        if args.table_only:
            print(f"stored {len(records)} runs in {args.table}")
            return 0
        update_results(args.doc, results_markdown(records))
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    print(f"wrote the results of {len(records)} runs into {args.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
