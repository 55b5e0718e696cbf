"""Regenerate the results section of ``docs/control.md`` from stored comparison runs.

    python tools/control_doc.py DIR|TABLE [...] [--doc docs/control.md] [--table FILE.csv]

reads the per-run table (``runs.csv``) and the command line (``comparison.json``) of each
comparison folder ``DIR`` written by ``airship-casadi control compare --out DIR`` (or a stored
table ``TABLE``, ``.csv`` or ``.parquet``, with its ``command`` column), and replaces
the block between the results markers of ``--doc`` (default ``docs/control.md``) by the tables
of :func:`airship_casadi.cases.comparison_results.results_markdown` — the hand-written text
around the markers stays. ``--table FILE.csv`` also stores the merged per-run table (CSV, and
Parquet beside it when pyarrow is importable) — the one the block was made from, from which
the same command regenerates the block.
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
        update_results,
        write_table,
    )
    from airship_casadi.errors import InputError

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "folders", nargs="+", type=Path, help="comparison folders (compare --out) or runs tables"
    )
    p.add_argument("--doc", type=Path, default=ROOT / "docs" / "control.md", help="the document")
    p.add_argument("--table", type=Path, default=None, help="also store the merged runs here")
    args = p.parse_args(argv)
    try:
        records = read_folders(args.folders)
        if args.table is not None:
            write_table(args.table, records)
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
