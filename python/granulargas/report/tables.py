"""The one table helper of the report and the validation documents: :func:`markdown` writes a
Markdown table (the pipe tables of Python-Markdown's ``tables`` extension, which
:func:`granulargas.report.render.render_html` turns into the page's HTML tables).

Every table the package writes goes through it, so that a cell with a ``|`` cannot break a
row, every row has as many cells as the header, and the format of a table is decided in one
place.

Layer 5 (report): imports only the foundation.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

_ALIGN = {"left": ":---", "right": "---:", "center": ":---:", None: "---"}


def cell(value) -> str:
    """One cell: ``value`` as text, with ``|`` escaped and line breaks replaced by spaces;
    ``None`` is an empty cell."""
    if value is None:
        return ""
    return str(value).replace("|", "\\|").replace("\n", " ")


def markdown(
    header: Sequence,
    rows: Iterable[Sequence],
    *,
    align: Sequence[str | None] | None = None,
    blank: bool = False,
) -> list[str]:
    """A Markdown table as a list of lines: the ``header`` row, its rule and one line per row
    of ``rows`` (each a sequence of cells, already formatted as the caller wants them shown;
    anything else is written with ``str``). ``align`` gives one of "left", "right", "center"
    or None per column (default: the renderer's). With ``blank`` the list ends with an empty
    line, which a Markdown table needs before the next paragraph.

    Raises ValueError naming the row when a row has a different number of cells than the
    header, or ``align`` a different length or an unknown value."""
    header = [cell(h) for h in header]
    if not header:
        raise ValueError("header must name at least one column")
    if align is None:
        align = [None] * len(header)
    if len(align) != len(header):
        raise ValueError(f"align must have one entry per column ({len(header)}), got {len(align)}")
    for a in align:
        if a not in _ALIGN:
            raise ValueError(f"align entries must be 'left', 'right', 'center' or None, got {a!r}")
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(_ALIGN[a] for a in align) + "|"]
    for i, row in enumerate(rows):
        row = list(row)
        if len(row) != len(header):
            raise ValueError(f"row {i} has {len(row)} cells, the header {len(header)}: {row!r}")
        lines.append("| " + " | ".join(cell(c) for c in row) + " |")
    return [*lines, ""] if blank else lines
