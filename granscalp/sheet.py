"""Reading a sieve analysis as laboratories write it: headers in their usual spellings with units in brackets, sizes
in any unit and either order, percent passing or the mass retained on each sieve with a pan row (ASTM D6913,
ISO 17892-4), and a stated top size beyond the largest sieve.

``read_sheet`` returns sizes (m, increasing) and percent passing; ``grading.read_curve`` makes the curve of them.
Each problem raises a one-line :class:`ConfigError` naming the file, the row (1-based line number) and what was
expected.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

from .errors import ConfigError

#: Size units (to metres), as sheets write them.
SIZE_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6, "in": 0.0254, "inch": 0.0254}
#: Mass units (any: percent passing is a ratio of masses).
MASS_UNITS = {"g": 1.0, "kg": 1e3, "mg": 1e-3}
#: Header names of each column, lower case, units taken off (``Sieve size (mm)`` -> ``sieve size``).
SIZE_NAMES = (
    "size",
    "sieve size",
    "sieve",
    "sieve opening",
    "opening",
    "aperture",
    "particle size",
    "grain size",
    "diameter",
    "particle diameter",
)
PASSING_NAMES = (
    "passing",
    "passing percent",
    "percent passing",
    "% passing",
    "passing %",
    "percent finer",
    "% finer",
    "finer",
    "cumulative passing",
    "cumulative % passing",
    "total passing",
)
RETAINED_NAMES = (
    "retained",
    "mass retained",
    "retained mass",
    "weight retained",
    "mass retained on sieve",
    "retained on sieve",
    "individual retained",
)
#: A header cell: a name and an optional unit in brackets or parentheses, or after an underscore (``size_mm``).
_UNIT_IN_BRACKETS = re.compile(r"^(?P<name>.*?)\s*[\(\[]\s*(?P<unit>[^\)\]]*?)\s*[\)\]]\s*$")


def header_cell(text: str) -> tuple[str, str | None]:
    """A header cell's name (lower case, spaces collapsed) and unit (None if it states none)."""
    text = " ".join(text.strip().lower().split())
    match = _UNIT_IN_BRACKETS.match(text)
    if match:
        return match["name"], match["unit"]
    name, _, unit = text.partition("_")
    if unit and (unit in SIZE_UNITS or unit in MASS_UNITS or unit in ("percent", "%")):
        return name, unit
    return text, None


def _number(text: str, where: str, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"{where}: expected a number in column '{column}', got {text!r}") from None
    if not math.isfinite(value):
        raise ConfigError(f"{where}: expected a finite number in column '{column}', got {text!r}")
    return value


class _Header:
    """The columns a sheet's header names: size (with its unit, or a unit column), percent passing or mass
    retained."""

    def __init__(self, cells: list[str], where: str):
        self.cells = [c.strip() for c in cells]
        parsed = [header_cell(c) for c in self.cells]
        names = [n for n, _ in parsed]
        self.size = next((i for i, n in enumerate(names) if n in SIZE_NAMES), None)
        self.passing = next((i for i, n in enumerate(names) if n in PASSING_NAMES), None)
        self.retained = next((i for i, n in enumerate(names) if n in RETAINED_NAMES), None)
        self.unit_column = next((i for i, n in enumerate(names) if n == "unit"), None)
        if self.size is None or (self.passing is None and self.retained is None):
            raise ConfigError(
                f"{where}: expected a header with a size column (e.g. 'Sieve size (mm)', size_mm) and percent passing "
                f"(e.g. '% passing', passing_percent) or mass retained (e.g. 'Mass retained (g)'), got {self.cells}"
            )
        self.size_unit = parsed[self.size][1]
        if self.size_unit is None and self.unit_column is None:
            raise ConfigError(
                f"{where}: expected the size's unit in its header (e.g. 'Sieve size (mm)', size_mm) or a 'unit' "
                f"column, got {self.cells}"
            )
        if self.size_unit is not None and self.size_unit not in SIZE_UNITS:
            raise ConfigError(f"{where}: expected a size unit of {', '.join(SIZE_UNITS)}, got {self.size_unit!r}")
        if self.passing is not None:
            unit = parsed[self.passing][1]
            if unit not in (None, "%", "percent"):
                raise ConfigError(f"{where}: expected percent passing in %, got {unit!r}")
            self.retained = None  # a sheet with both: its percent passing is the laboratory's own reduction
        else:
            unit = parsed[self.retained][1]
            if unit not in (None, *MASS_UNITS):
                raise ConfigError(f"{where}: expected the mass retained in {', '.join(MASS_UNITS)}, got {unit!r}")


def read_sheet(path: str | Path, top_size: float | None = None) -> tuple[list[float], list[float]]:
    """Sizes (m, increasing) and percent passing of a sieve sheet at ``path``.

    Parameters
    ----------
    path
        A CSV: a header (see the module's docstring), one row per sieve, in either order; ``#`` lines are
        comments.  With mass retained, a row whose size reads ``pan`` holds the mass finer than the finest sieve.
    top_size
        The size (m) that 100 % passes, beyond the largest sieve, where that sieve passes less (None: the largest
        sieve must pass 100 %).
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: expected a grading curve CSV, got no such file")
    lines = [(i + 1, line) for i, line in enumerate(path.read_text(encoding="utf-8-sig").splitlines())]
    lines = [(n, line) for n, line in lines if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise ConfigError(f"{path}: expected a header and at least 3 rows, got an empty file")
    header = _Header(next(csv.reader([lines[0][1]])), f"{path} row {lines[0][0]}")
    value_column = header.passing if header.passing is not None else header.retained
    rows, pan, unit = [], None, header.size_unit
    for number, text in lines[1:]:
        where = f"{path} row {number}"
        cells = [c.strip() for c in next(csv.reader([text]))]
        if len(cells) != len(header.cells):
            raise ConfigError(
                f"{where}: expected {len(header.cells)} values ({', '.join(header.cells)}), got {len(cells)}"
            )
        if header.unit_column is not None:
            row_unit = cells[header.unit_column].lower()
            if row_unit not in SIZE_UNITS:
                raise ConfigError(f"{where}: expected unit {', '.join(SIZE_UNITS)}, got {cells[header.unit_column]!r}")
            if unit is not None and row_unit != unit:
                raise ConfigError(f"{where}: expected one unit for the file ({unit}), got {row_unit!r}")
            unit = row_unit
        value = _number(cells[value_column], where, header.cells[value_column])
        if cells[header.size].lower() == "pan":
            if header.retained is None:
                raise ConfigError(f"{where}: expected a pan row only with mass retained, got one with percent passing")
            if pan is not None:
                raise ConfigError(f"{where}: expected one pan row, got a second")
            pan = (number, value)
            continue
        size = _number(cells[header.size], where, header.cells[header.size])
        if size <= 0:
            raise ConfigError(f"{where}: expected a sieve size > 0, got {size:g}")
        rows.append((number, size, value))
    rows = _in_increasing_order(path, rows)
    numbers, sizes = [n for n, _, _ in rows], [s * SIZE_UNITS[unit] for _, s, _ in rows]
    if header.retained is not None:
        if pan is not None and min(numbers) < pan[0] < max(numbers):
            raise ConfigError(
                f"{path} row {pan[0]}: expected the pan row at the fine end of the sheet, got it between sieves"
            )
        passing = _passing_from_retained(path, rows, pan)
    else:
        passing = [v for _, _, v in rows]
    for i, (number, size, _) in enumerate(rows):
        if not 0.0 <= passing[i] <= 100.0:
            raise ConfigError(f"{path} row {number}: expected percent passing within 0-100, got {passing[i]:g}")
        if i and passing[i] < passing[i - 1]:
            raise ConfigError(
                f"{path} row {number}: expected percent passing non-decreasing with size, got {passing[i]:g} at "
                f"{size:g} {unit} after {passing[i - 1]:g} below it"
            )
    if len(sizes) < 3:
        raise ConfigError(f"{path}: expected at least 3 rows (sieve sizes), got {len(sizes)}")
    if passing[-1] < 100.0:
        if top_size is None:
            raise ConfigError(
                f"{path} row {numbers[-1]}: expected 100 % passing at the largest size (the curve must reach its top; "
                f"or state the top size: sample.grading: {{file: ..., top_size: <m>}}), got {passing[-1]:g}"
            )
        if top_size <= sizes[-1]:
            raise ConfigError(
                f"{path}: expected a top size above the largest sieve ({rows[-1][1]:g} {unit}), got "
                f"{top_size / SIZE_UNITS[unit]:g} {unit}"
            )
        sizes, passing = [*sizes, float(top_size)], [*passing, 100.0]
    elif top_size is not None:
        raise ConfigError(
            f"{path}: expected no top size where the largest sieve passes 100 % already, got {top_size:g} m"
        )
    elif passing[-2] == 100.0:
        raise ConfigError(
            f"{path} row {numbers[-2]}: expected 100 % at the largest size only (start the curve's top at the first "
            f"100 %), got 100 already at {rows[-2][1]:g} {unit}"
        )
    return sizes, passing


def _in_increasing_order(path: Path, rows: list) -> list:
    """The (row, size, value) rows with sizes increasing: a sheet may list its sieves either way, the first two rows
    saying which; the first row that breaks the order is named."""
    falling = len(rows) > 1 and rows[1][1] < rows[0][1]
    for (number, size, _), (_, previous, _) in zip(rows[1:], rows):
        if (size >= previous) if falling else (size <= previous):
            order = "decreasing" if falling else "increasing"
            raise ConfigError(
                f"{path} row {number}: expected sizes {order} down the file (as its first rows are), got {size:g} "
                f"after {previous:g}"
            )
    return rows[::-1] if falling else rows


def _passing_from_retained(path: Path, rows: list, pan: tuple | None) -> list[float]:
    """Percent passing each sieve (rows with sizes increasing): the mass on the finer sieves and in the pan over the
    total (the mass retained on a sieve is coarser than its opening)."""
    for number, _, mass in rows:
        if mass < 0.0:
            raise ConfigError(f"{path} row {number}: expected a mass retained >= 0, got {mass:g}")
    pan_mass = pan[1] if pan is not None else 0.0
    if pan_mass < 0.0:
        raise ConfigError(f"{path} row {pan[0]}: expected a mass in the pan >= 0, got {pan_mass:g}")
    total = pan_mass + sum(mass for _, _, mass in rows)
    if total <= 0.0:
        raise ConfigError(f"{path}: expected some mass retained, got a total of {total:g}")
    passing, finer = [], pan_mass
    for _, _, mass in rows:
        passing.append(100.0 * finer / total)
        finer += mass
    return passing
