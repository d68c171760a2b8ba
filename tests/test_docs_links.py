"""Every relative link of README.md and docs/*.md resolves: the file or folder exists, and a
``#anchor`` names a heading of the Markdown file it points to (GitHub's heading ids)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)
CODE = re.compile(r"`[^`\n]*`")


def prose(text: str) -> str:
    """The Markdown without fenced blocks and inline code, where links are not links."""
    return CODE.sub("", FENCE.sub("", text))


def slug(heading: str) -> str:
    """GitHub's id of a heading: lower case, markup and punctuation dropped, spaces -> '-'."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """Heading ids of a Markdown page, with GitHub's -1, -2 ... for repeated headings."""
    seen: dict[str, int] = {}
    out = set()
    for line in FENCE.sub("", page.read_text()).splitlines():
        found = re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)
        if found:
            base = slug(found[1])
            n = seen.get(base, 0)
            seen[base] = n + 1
            out.add(base if n == 0 else f"{base}-{n}")
    return out


def links(page: Path) -> list[str]:
    return [t for t in LINK.findall(prose(page.read_text())) if not re.match(r"\w+:", t)]


def broken(page: Path) -> list[str]:
    out = []
    for target in links(page):
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            out.append(f"{target}: no such file")
        elif anchor and (dest.suffix != ".md" or anchor not in anchors(dest)):
            where = dest.relative_to(REPO) if dest.is_relative_to(REPO) else dest.name
            out.append(f"{target}: no heading #{anchor} in {where}")
    return out


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_resolves(page):
    assert broken(page) == []


def test_the_docs_pages_exist_and_are_linked_from_the_readme():
    readme = set(links(REPO / "README.md"))
    for name in ("architecture", "real-data", "loop-closing", "denoising", "training",
                 "benchmarks"):  # fmt: skip
        assert (REPO / "docs" / f"{name}.md").is_file()
        assert f"docs/{name}.md" in readme


def test_the_check_finds_a_broken_link_and_a_missing_anchor(tmp_path):
    (tmp_path / "other.md").write_text("# A title\n\n## Some `code`, here\n")
    page = tmp_path / "page.md"
    page.write_text(
        "[ok](other.md) [ok](other.md#some-code-here) [ok](#top) [web](https://x.org/a)\n"
        "`[not a link](nowhere.md)`\n[gone](missing.md) [bad](other.md#nope)\n\n# Top\n"
    )
    assert broken(page) == [
        "missing.md: no such file",
        "other.md#nope: no heading #nope in other.md",
    ]
