"""Weight grid files: hidden cell weights written out cell by cell (``user_sim::grid``).

Plain UTF-8 text, one map row per line, row 0 (the top row) first: each data line holds
exactly ``W`` comma-separated finite numbers >= 0, the weight of cell ``row * W + col``;
``#`` starts a comment; empty lines are skipped; exactly ``H`` data lines.
``orchestrator preferences --seed S --out FILE`` writes the weights a simulated user of seed
``S`` has.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import List


class GridError(ValueError):
    """A weight grid that cannot be read: the message names the file, line and column."""


def read_grid(path: str, width: int, height: int) -> List[float]:
    """The ``width * height`` cell weights of the grid file at ``path``."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise GridError(f"{path}: cannot read the weight grid: {e}") from None
    return parse_grid(text, path, width, height)


def parse_grid(text: str, path: str, width: int, height: int) -> List[float]:
    """Parse weight grid ``text`` (``path`` names it in errors)."""
    w: List[float] = []
    rows = 0
    for line_no, raw in enumerate(text.splitlines(), start=1):
        data = raw.split("#", 1)[0]
        if not data.strip():
            continue
        rows += 1
        if rows > height:
            raise GridError(f"{path}:{line_no}: data line {rows}: expected exactly {height} data lines (the map's height)")
        fields = data.split(",")
        if len(fields) != width:
            raise GridError(f"{path}:{line_no}: {len(fields)} numbers on this line: expected {width} (the map's width)")
        column = 1
        for k, field in enumerate(fields, start=1):
            token = field.strip()
            try:
                value = float(token)
            except ValueError:
                raise GridError(f"{path}:{line_no}:{column}: field {k} `{token}` is not a number: expected a number >= 0") from None
            if not math.isfinite(value) or value < 0.0:
                raise GridError(f"{path}:{line_no}:{column}: field {k} is {token}: expected a finite number >= 0")
            w.append(value)
            column += len(field) + 1
    if rows < height:
        raise GridError(f"{path}: {rows} data lines: expected {height} (the map's height) of {width} numbers each")
    return w
