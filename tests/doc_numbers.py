"""Numbers as the documentation prints them, read back from the Markdown files (not product code).

A documented number agrees with a measurement when the measurement, rounded as the number is
printed, gives it back: ``|measured - printed| <= 0.5`` unit of its last printed digit (with 10 %
of slack for the last digit's rounding). ``2.3`` holds 2.25 … 2.35, ``6.80e3`` holds 6795 … 6805,
``0.00059`` holds 0.000585 … 0.000595.
"""

from __future__ import annotations

import re
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"

#: A number as the docs print it: optional sign (ASCII or Unicode minus), digits, optional
#: decimals and exponent; not part of a word or of a dotted name.
NUMBER = re.compile(r"(?<![\w.])[−-]?\d+(?:\.\d+)?(?:e[+−-]?\d+)?(?![\w])")


def _plain(token: str) -> str:
    return token.replace("−", "-")


def value(token: str) -> float:
    """The value of a printed number."""
    return float(_plain(token))


def last_digit(token: str) -> float:
    """The unit of the last printed digit of ``token`` (``"4.87"`` -> 0.01, ``"6.8e3"`` -> 100)."""
    mantissa, _, exponent = _plain(token).lstrip("+-").partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (int(exponent or 0) - decimals)


def agrees(token: str, measured: float, floor: float = 0.0) -> bool:
    """Whether ``measured`` gives back the printed ``token`` (module docstring); values both at
    most ``floor`` in magnitude agree (round-off printed as a number)."""
    if abs(value(token)) <= floor and abs(measured) <= floor:
        return True
    return abs(measured - value(token)) <= 0.55 * last_digit(token)


def numbers(text: str) -> list[str]:
    """The printed numbers of ``text``, in order."""
    return NUMBER.findall(text)


def table(path: Path, header: str) -> list[list[str]]:
    """The body rows (lists of stripped cells) of the Markdown table in ``path`` whose header
    row starts with ``header``."""
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(header))
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return [[c.strip() for c in lines[start].strip().strip("|").split("|")], *rows]


def mismatches(pairs) -> list[str]:
    """``(label, printed token, measured value[, floor])`` tuples that do not agree, described."""
    bad = []
    for label, token, measured, *floor in pairs:
        if not agrees(token, measured, *floor):
            bad.append(f"{label}: documented {token}, measured {measured:.6g}")
    return bad
