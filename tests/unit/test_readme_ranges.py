"""Each FMU README's variable table shows the allowed range of every parameter (and input)
that has one, taken from the model package's ``ranges.py``: the test fails when the README and
the ranges disagree, so they cannot drift.

    python tests/unit/test_readme_ranges.py --write     # rewrite the "allowed" columns

The column ``allowed`` sits after the unit column of one table per README (the first table
after the heading that starts with the text in :data:`TABLES`); a row names its variables in backticks in its first
cell (``mass[1]`` is ``mass``); a row's cell is the interval of its variables
(:meth:`Range.text`), ``—`` where none has a range. Every variable with a range must have a
row.
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

from ocsim_catenary import ranges as cat_ranges
from ocsim_pantograph import ranges as pan_ranges
from ocsim_wind import ranges as wind_ranges

FMUS = Path(__file__).resolve().parents[2] / "fmus"
COLUMN = "allowed"
NONE = "—"

#: README -> (the heading the table follows, the ranges it shows)
TABLES = {
    FMUS / "wind" / "README.md": ("## Variables", wind_ranges.WIND_RANGES),
    FMUS / "catenary" / "README.md": ("## 3. Parameters", cat_ranges.CATENARY_RANGES),
    FMUS / "pantograph" / "README.md": ("### Variables", {**pan_ranges.PANTOGRAPH_RANGES,
                                                          **pan_ranges.INPUT_RANGES}),
}


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _line(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def row_names(first_cell: str) -> list[str]:
    """The variables a row names: its backticked words, without an index suffix."""
    return [re.sub(r"\[.*\]$", "", n) for n in re.findall(r"`([A-Za-z_][\w\[\]]*)`", first_cell)]


def cell_for(names: list[str], table: dict) -> str:
    texts = {table[n].text() for n in names if n in table}
    if len(texts) > 1:
        raise ValueError(f"a README row groups {names} whose ranges differ: {sorted(texts)}")
    return texts.pop() if texts else NONE


def _table_span(lines: list[str], heading: str) -> tuple[int, int]:
    start = next((i for i, l in enumerate(lines) if l.strip().startswith(heading)), None)
    if start is None:
        raise ValueError(f"no heading {heading!r}")
    first = next(i for i in range(start + 1, len(lines)) if lines[i].startswith("|"))
    last = first
    while last < len(lines) and lines[last].startswith("|"):
        last += 1
    return first, last


def synced(text: str, heading: str, table: dict) -> str:
    """``text`` with the ``allowed`` column of the table after ``heading`` made from
    ``table`` (added after the unit column if missing). Raises if a ranged variable has no
    row."""
    lines = text.split("\n")
    first, last = _table_span(lines, heading)
    header = _cells(lines[first])
    lowered = [h.lower() for h in header]
    if COLUMN in lowered:
        col, insert = lowered.index(COLUMN), False
    else:
        col, insert = lowered.index("unit") + 1, True
    seen = set()
    for i in range(first, last):
        cells = _cells(lines[i])
        if i == first:
            value = COLUMN
        elif i == first + 1:
            value = "---"
        else:
            names = row_names(cells[0])
            seen.update(names)
            value = cell_for(names, table)
        if insert:
            cells.insert(col, value)
        else:
            cells[col] = value
        lines[i] = "|" + "---|" * len(cells) if i == first + 1 else _line(cells)
    missing = sorted(set(table) - seen)
    if missing:
        raise ValueError(f"the table after {heading!r} has no row for {missing}")
    return "\n".join(lines)


def test_every_fmu_readme_shows_the_ranges_of_its_variables():
    for readme, (heading, table) in TABLES.items():
        text = readme.read_text(encoding="utf-8")
        assert synced(text, heading, table) == text, (
            f"{readme.relative_to(FMUS.parent)}: the `allowed` column differs from ranges.py; "
            f"run python tests/unit/test_readme_ranges.py --write")


def test_a_changed_range_is_caught():
    """The check is not vacuous: a README whose cell differs from the table fails it."""
    readme, (heading, table) = next(iter(TABLES.items()))
    text = readme.read_text(encoding="utf-8")
    name = "mean_speed"
    changed = dict(table, **{name: type(table[name])(0.5, 71.0, "test")})
    assert synced(text, heading, changed) != text
    assert "[0.5, 71]" in synced(text, heading, changed)
    smaller = {k: v for k, v in table.items() if k != name}
    assert synced(text, heading, smaller) != text           # its cell becomes "—"


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit(__doc__)
    for readme, (heading, table) in TABLES.items():
        text = readme.read_text(encoding="utf-8")
        new = synced(text, heading, table)
        if new != text:
            readme.write_text(new, encoding="utf-8")
            print(f"rewrote {readme}")
