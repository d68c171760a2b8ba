"""The one Markdown table writer (GitHub pipe tables) used by every table dlc prints."""

from __future__ import annotations

from collections.abc import Iterable, Sequence


def markdown_table(
    header: Sequence[str], rows: Iterable[Sequence[str]], align: str | None = None
) -> str:
    """A pipe table: ``| a | b |`` lines under a ``|---|---|`` rule, ending in a newline.

    Args:
        header: column titles.
        rows: cells as strings (no escaping: a ``|`` inside a cell splits it).
        align: one letter per column, ``l`` (rule ``---``) or ``r`` (``---:``); None: all ``l``.
    """
    align = align or "l" * len(header)
    if len(align) != len(header) or set(align) - {"l", "r"}:
        raise ValueError(f"align needs one of l/r per column ({len(header)}), got {align!r}")
    rule = "|" + "|".join("---:" if a == "r" else "---" for a in align) + "|"
    lines = ["| " + " | ".join(header) + " |", rule]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"
