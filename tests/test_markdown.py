"""dlc.markdown: the one pipe-table writer, against tables written out by hand."""

import pytest

from dlc.markdown import markdown_table


def test_markdown_table_by_hand():
    got = markdown_table(["method", "F1"], [["sor", "0.5"], ["none", "-"]])
    assert got == "| method | F1 |\n|---|---|\n| sor | 0.5 |\n| none | - |\n"
    right = markdown_table(["a", "b", "c"], [], align="lrr")
    assert right == "| a | b | c |\n|---|---:|---:|\n"
    with pytest.raises(ValueError, match="align"):
        markdown_table(["a", "b"], [], align="l")
