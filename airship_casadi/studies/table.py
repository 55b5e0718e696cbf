"""A study's rows: the journal that keeps them as they finish, and the tidy table they make.

**Journal.** While a study runs, every finished case is appended at once to
``DIR.partial/journal.jsonl`` beside the output folder ``DIR`` (one JSON line per case: its
number, status, error, outputs, time and worker; the file starts with the study's fingerprint).
An interrupted or killed study keeps every row written so far, and the folder's name says the
set is partial; resuming reads the journal and runs only the cases without a row (and those
lost with their workers). A line cut short by a kill is dropped when the journal is reopened.

**Table.** One row per case, in case order: ``case``, the axes (the inputs), ``status`` (``ok``,
``failed`` — the case raised, its ``error`` says what —, or ``lost`` — its worker died
repeatedly), ``error``, then the job's outputs (SI units, rad). Written as ``table.csv`` (floats
in full precision, booleans ``true``/``false``, empty cells for none) and, where pyarrow is
installed, ``table.parquet`` (typed columns, the units in the schema metadata). The table holds
only what decides the results, so the same study gives the same bytes on any executor; the wall
times and workers are in ``timings.csv``.
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..outputs import atomic_file, write_text

__all__ = [
    "Journal",
    "journal_folder",
    "table_columns",
    "table_records",
    "write_csv",
    "write_parquet",
    "read_table",
    "parse_cell",
    "JOURNAL_FORMAT",
    "STATUSES",
]

JOURNAL_FORMAT = "airship_casadi-study-journal-1"
#: The statuses of a row.
STATUSES = ("ok", "failed", "lost")


def journal_folder(out: str | Path) -> Path:
    """The journal folder of the output folder ``out``: ``out`` with ``.partial`` appended.

    Parameters
    ----------
    out : str or Path
        The study's output folder.

    Returns
    -------
    Path
    """
    out = Path(out)
    return out.with_name(out.name + ".partial")


#: The keys of a journal row and the types of their values.
_ROW = {
    "case": (int,),
    "status": (str,),
    "error": (str, type(None)),
    "outputs": (dict,),
    "seconds": (int, float),
    "worker": (str,),
    "session": (int,),
}

_SCALARS = (str, int, float, bool, type(None))


def _bad_entry(entry: Any, n_cases: int | None) -> str:
    """What is wrong with the journal line ``entry`` (a row or a session mark), or ``""``."""
    if not isinstance(entry, dict):
        return f"a journal line is a table, got {type(entry).__name__}"
    if "case" not in entry:
        if set(entry) != {"session", "started"} or not _integer(entry["session"]):
            return "neither a row (with 'case') nor a session mark"
        return ""
    if entry.keys() != _ROW.keys():
        missing = sorted(_ROW.keys() - entry.keys())
        return (
            f"{missing[0]!r} is missing"
            if missing
            else f"unknown key {sorted(entry.keys() - _ROW.keys())[0]!r}"
        )
    for key, kinds in _ROW.items():
        value = entry[key]
        if type(value) not in kinds:  # exact types: a bool is not a case number
            return f"{key!r} must be a {'/'.join(k.__name__ for k in kinds)}, got {value!r}"
    if entry["status"] not in STATUSES:
        return f"status must be one of {list(STATUSES)}, got {entry['status']!r}"
    if entry["case"] < 0 or (n_cases is not None and entry["case"] >= n_cases):
        last = "" if n_cases is None else f" (0 to {n_cases - 1})"
        return f"case {entry['case']} is not a case of this study{last}"
    if not all(type(v) in _SCALARS for v in entry["outputs"].values()):
        return "'outputs' must map names to numbers, names, booleans or null"
    if (entry["status"] == "ok") == (entry["error"] is not None):
        return "an ok row has no error, another row has one"
    return ""


def _integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} to a study row")


class Journal:
    """The rows of one study as they finish (module docstring).

    Parameters
    ----------
    folder : str or Path
        The journal folder (:func:`journal_folder`).
    fingerprint : str
        The study's :attr:`~airship_casadi.studies.spec.StudySpec.fingerprint`.
    resume : bool
        Continue the journal in ``folder`` if there is one; without it an existing journal is an
        error (it holds an interrupted run's rows).
    n_cases : int, optional
        The study's number of cases: a row of another case number is refused when the journal
        is read back.

    Attributes
    ----------
    rows : dict
        Case number -> its latest row.
    session : int
        This run's number (1 for a fresh study, then one more per resume).
    """

    def __init__(
        self, folder: str | Path, fingerprint: str, resume: bool, n_cases: int | None = None
    ):
        self.folder = Path(folder)
        self.file = self.folder / "journal.jsonl"
        self.rows: dict[int, dict] = {}
        self.session = 1
        if self.file.exists():
            if not resume:
                raise InputError(
                    f"{str(self.folder)!r} holds the rows of an interrupted study: resume it "
                    "(--resume, resume=True) or remove that folder"
                )
            self._read(fingerprint, n_cases)
        else:
            self.folder.mkdir(parents=True, exist_ok=True)
            header = {"format": JOURNAL_FORMAT, "fingerprint": fingerprint}
            self.file.write_text(json.dumps(header) + "\n")
        self._fh = self.file.open("a")
        self._write({"session": self.session, "started": time.strftime("%Y-%m-%dT%H:%M:%S")})

    def _read(self, fingerprint: str, n_cases: int | None) -> None:
        """Read the journal back, checking every line: a line that is not a row of this study
        (a hand edit, another file) is an :class:`InputError` naming the file and the line."""
        text = self.file.read_text(errors="replace")
        lines = text.split("\n")
        if not text.endswith("\n"):  # the last line was cut short (a killed run): drop it
            with self.file.open("r+") as fh:
                fh.truncate(len(text.encode()) - len(lines[-1].encode()))
        where = str(self.file)
        entries = []
        for number, line in enumerate(lines[:-1], start=1):
            if not line:
                continue
            try:
                entries.append((number, json.loads(line)))
            except ValueError:
                raise InputError(f"{where}:{number}: not a journal line (not JSON)") from None
        if not entries or not isinstance(entries[0][1], dict):
            raise InputError(f"{where!r} is not a study journal")
        if entries[0][1].get("format") != JOURNAL_FORMAT:
            raise InputError(f"{where!r} is not a study journal")
        if entries[0][1].get("fingerprint") != fingerprint:
            raise InputError(
                f"{str(self.folder)!r} holds the rows of a different study (its spec or cases "
                "changed): restore the spec, or remove that folder to start again"
            )
        for number, entry in entries[1:]:
            problem = _bad_entry(entry, n_cases)
            if problem:
                raise InputError(
                    f"{where}:{number}: {problem}; the journal was edited or damaged: remove "
                    f"{str(self.folder)!r} to start the study again"
                )
            if "case" in entry:
                self.rows[entry["case"]] = entry
            else:
                self.session = entry["session"] + 1

    def _write(self, entry: dict) -> None:
        self._fh.write(json.dumps(entry, default=_plain) + "\n")

    def done(self) -> set[int]:
        """Cases with a result (ok or failed; a lost case is run again)."""
        return {i for i, r in self.rows.items() if r["status"] != "lost"}

    def append(self, rows: Iterable[dict]) -> None:
        """Write ``rows`` (dicts with ``case``, ``status``, ``error``, ``outputs``, ``seconds``,
        ``worker``) to the journal and flush them to the file."""
        for row in rows:
            row = {**row, "session": self.session}
            self._write(row)
            self.rows[row["case"]] = row
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        """Close the journal file (the folder stays)."""
        if not self._fh.closed:
            self._fh.close()

    def remove(self) -> None:
        """Close and delete the journal folder (once the complete table is written)."""
        self.close()
        shutil.rmtree(self.folder, ignore_errors=True)


def table_columns(inputs: Sequence[str], rows: Iterable[Mapping], outputs: Sequence[str]) -> list:
    """The columns of the table: ``case``, ``inputs``, ``status``, ``error``, then the outputs
    the rows hold — those of ``outputs`` (the job's order) first, the others sorted.

    Parameters
    ----------
    inputs : sequence of str
        The axes.
    rows : iterable of mapping
        Journal rows (with ``outputs``).
    outputs : sequence of str
        The job's declared output order.

    Returns
    -------
    list of str
    """
    seen: set[str] = set()
    for row in rows:
        seen.update(row["outputs"])
    clash = sorted(seen & {"case", "status", "error", *inputs})
    if clash:
        raise InputError(f"output {clash[0]!r} has the name of an input or table column")
    declared = [c for c in outputs if c in seen]
    return ["case", *inputs, "status", "error", *declared, *sorted(seen - set(declared))]


def table_records(cases: Sequence[Mapping], rows: Mapping[int, Mapping]) -> list[dict]:
    """One record per case, in case order: its number, inputs, status, error and outputs.

    Parameters
    ----------
    cases : sequence of mapping
        Every case's inputs (axis name -> value), in order.
    rows : mapping
        Case number -> journal row; every case must have one.

    Returns
    -------
    list of dict
    """
    return [
        {
            "case": i,
            **values,
            "status": rows[i]["status"],
            "error": rows[i]["error"],
            **rows[i]["outputs"],
        }
        for i, values in enumerate(cases)
    ]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def write_csv(path: str | Path, columns: Sequence[str], records: Iterable[Mapping]) -> Path:
    """Write ``records`` as CSV with the header ``columns`` to ``path`` (atomically; module
    docstring for the cells). Returns the path.

    Parameters
    ----------
    path : str or Path
        The file.
    columns : sequence of str
        Header, in order.
    records : iterable of mapping
        Rows (a missing key is an empty cell).
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in records:
        w.writerow([_cell(r.get(c)) for c in columns])
    return write_text(path, buf.getvalue())


def write_parquet(
    path: str | Path, columns: Sequence[str], records: Sequence[Mapping], units: Mapping[str, str]
) -> Path | None:
    """Write ``records`` as Parquet to ``path`` (typed columns, ``units`` in the schema metadata)
    if pyarrow is installed; returns the path, or None without pyarrow.

    Parameters
    ----------
    path : str or Path
        The file.
    columns : sequence of str
        Columns, in order.
    records : sequence of mapping
        Rows.
    units : mapping
        Column -> SI unit.
    """
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    table = pa.table({c: pa.array([r.get(c) for r in records]) for c in columns})
    table = table.replace_schema_metadata({"units": json.dumps(dict(units))})
    with atomic_file(path) as tmp:
        pq.write_table(table, tmp)
    return Path(path)


def parse_cell(text: str, booleans: tuple[str, str] = ("true", "false")) -> Any:
    """A CSV cell back as the value written: ``""`` -> None, the spellings ``booleans``
    (true, false; a study table's by default) -> bool, then int, float (``repr``, ``nan`` and
    ``inf`` included) or the string itself.

    Parameters
    ----------
    text : str
        The cell.
    booleans : (str, str)
        How the table spells True and False (``("True", "False")`` for Python's ``str``).

    Returns
    -------
    None, bool, int, float or str

    Examples
    --------
    >>> [parse_cell(t) for t in ("", "true", "True", "3", "0.5", "nan", "ok")]
    [None, True, 'True', 3, 0.5, nan, 'ok']
    >>> parse_cell("True", ("True", "False"))
    True
    """
    if text == "":
        return None
    if text in booleans:
        return text == booleans[0]
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def read_table(path: str | Path) -> list[dict]:
    """The records of a study table: ``table.csv`` of the folder (or the CSV file) ``path``,
    cells typed back (numbers, ``true``/``false``, empty = None).

    Parameters
    ----------
    path : str or Path
        A study's output folder or its ``table.csv``.

    Returns
    -------
    list of dict
    """
    path = Path(path)
    if path.is_dir():
        path = path / "table.csv"
    try:
        with path.open(newline="", encoding="utf-8", errors="replace") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise InputError(f"no study table at {str(path)!r}") from None
    except csv.Error as exc:
        raise InputError(f"{str(path)!r} is not a CSV table: {exc}") from None
    if not rows or len(set(rows[0])) != len(rows[0]) or "case" not in rows[0]:
        raise InputError(f"{str(path)!r} is not a study table (no header with 'case')")
    header = rows[0]
    for number, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(
                f"{path}:{number}: {len(row)} cells where the header has {len(header)}"
            )
    return [{k: parse_cell(v) for k, v in zip(header, row)} for row in rows[1:]]
