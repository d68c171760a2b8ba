"""Tables as Markdown or LaTeX, with each cell's provenance (the run directory it came from)."""

from __future__ import annotations

from dataclasses import dataclass, field

from dlc.markdown import markdown_table


@dataclass
class Table:
    """A titled table: ``header`` strings, ``rows`` of cell strings, and ``sources`` mapping
    ``(row label, column)`` to the run directory of that cell."""

    title: str
    header: list[str]
    rows: list[list[str]] = field(default_factory=list)
    sources: dict[tuple[str, str], str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def add_row(self, cells: list[str], sources: dict[str, str] | None = None) -> None:
        self.rows.append([str(c) for c in cells])
        for column, source in (sources or {}).items():
            self.sources[(str(cells[0]), column)] = source

    def render(self, fmt: str = "markdown") -> str:
        if fmt == "markdown":
            return to_markdown(self)
        if fmt == "latex":
            return to_latex(self)
        raise ValueError(f"format must be markdown or latex, got {fmt!r}")


def to_markdown(table: Table) -> str:
    """``### title``, the table (first column left-aligned, the rest right), its notes."""
    align = "l" + "r" * (len(table.header) - 1)
    lines = [f"### {table.title}", "", markdown_table(table.header, table.rows, align)]
    lines += [f"- {note}" for note in table.notes]
    return "\n".join(lines).rstrip() + "\n"


def _latex_escape(text: str) -> str:
    for a, b in (
        ("\\", r"\textbackslash{}"),
        ("&", r"\&"),
        ("%", r"\%"),
        ("_", r"\_"),
        ("#", r"\#"),
    ):
        text = text.replace(a, b)
    return text


def to_latex(table: Table) -> str:
    cols = "l" + "r" * (len(table.header) - 1)
    lines = [
        r"\begin{table}[t]",
        r"\centering",
        f"\\caption{{{_latex_escape(table.title)}}}",
        f"\\begin{{tabular}}{{{cols}}}",
        r"\toprule",
        " & ".join(_latex_escape(h) for h in table.header) + r" \\",
        r"\midrule",
    ]
    lines += [" & ".join(_latex_escape(c) for c in row) + r" \\" for row in table.rows]
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def fmt_number(value, digits: int = 2, scale: float = 1.0) -> str:
    """A number for a table cell; ``n/a`` for None."""
    if value is None:
        return "n/a"
    return f"{value * scale:.{digits}f}"
