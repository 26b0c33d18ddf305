"""The report's one table helper (:mod:`granulargas.report.tables`)."""

import markdown as md
import pytest

from granulargas.report import tables


def test_markdown_rows_and_rule():
    lines = tables.markdown(["a", "b"], [[1, "x"], [2.5, None]])
    assert lines == ["| a | b |", "|---|---|", "| 1 | x |", "| 2.5 |  |"]
    assert tables.markdown(["a"], [], blank=True) == ["| a |", "|---|", ""]


def test_alignment_and_escaping_render_as_one_table():
    lines = tables.markdown(["x", "|z|"], [["a|b", "c\nd"]], align=["left", "right"])
    assert lines[1] == "|:---|---:|"
    html = md.markdown("\n".join(lines), extensions=["tables"])
    assert html.count("<tr>") == 2
    assert html.count("<td") == 2  # the | inside a cell did not split it
    assert "a|b" in html and 'style="text-align: right;"' in html


@pytest.mark.parametrize(
    ("header", "rows", "align", "match"),
    [
        ([], [], None, "header"),
        (["a", "b"], [[1]], None, "row 0 has 1 cells"),
        (["a"], [], ["left", "right"], "one entry per column"),
        (["a"], [], ["middle"], "align entries"),
    ],
)
def test_bad_tables_are_refused(header, rows, align, match):
    with pytest.raises(ValueError, match=match):
        tables.markdown(header, rows, align=align)
