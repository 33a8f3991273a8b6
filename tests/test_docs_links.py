"""The user's guide stays short and its links resolve.

Every relative link in README.md and docs/**/*.md (markdown ``[text](target)`` and ``![alt](target)``)
must name a file that exists, relative to the file that holds the link; ``http(s)://`` and
``mailto:`` links are not checked. A ``#fragment`` into a markdown file (or a pure ``#anchor`` into
the file itself) must name one of its headings, slugged as GitHub does: lower case, punctuation
other than ``-`` and ``_`` dropped, spaces to ``-``, a repeated heading's slug suffixed ``-1``,
``-2``. Studies live in docs/, so README.md holds at most ``MAX_README_LINES`` lines.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAX_README_LINES = 350

#: ``[text](target)`` or ``![alt](target)``; the target ends at whitespace or ``)`` (an optional
#: ``"title"`` after it is ignored)
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)
HEADING = re.compile(r"^#{1,6}[ \t]+(.+?)[ \t#]*$", re.M)
EXTERNAL = ("http://", "https://", "mailto:")


def markdown_files(root: Path) -> list[Path]:
    return [root / "README.md", *sorted((root / "docs").rglob("*.md"))]


def link_targets(text: str) -> list[str]:
    """The targets of a markdown text's links that are not external, as written (code blocks skipped)."""
    return [m.group(1) for m in LINK.finditer(FENCE.sub("", text)) if not m.group(1).startswith(EXTERNAL)]


def relative_links(text: str) -> list[str]:
    """The file targets of a markdown text's relative links, fragments stripped (code blocks skipped)."""
    return [t.split("#", 1)[0] for t in link_targets(text) if not t.startswith("#")]


def broken_links(root: Path) -> list[str]:
    """``FILE: TARGET`` for every relative link below ``root``'s markdown whose target does not exist."""
    broken = []
    for path in markdown_files(root):
        for target in relative_links(path.read_text(encoding="utf-8")):
            if not (path.parent / target).exists():
                broken.append(f"{path.relative_to(root)}: {target}")
    return broken


def slug(heading: str) -> str:
    """GitHub's anchor of a heading's text."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(text: str) -> set[str]:
    """The anchors of a markdown text's headings (code blocks skipped), repeats suffixed."""
    seen: dict[str, int] = {}
    out = set()
    for match in HEADING.finditer(FENCE.sub("", text)):
        s = slug(match.group(1))
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else f"{s}-{n}")
    return out


def broken_anchors(root: Path) -> list[str]:
    """``FILE: TARGET`` for every link below ``root``'s markdown whose ``#fragment`` names no
    heading of the markdown file it points into (itself for a pure ``#anchor``)."""
    broken, headings = [], {}
    for path in markdown_files(root):
        for target in link_targets(path.read_text(encoding="utf-8")):
            if "#" not in target:
                continue
            name, fragment = target.split("#", 1)
            into = (path.parent / name if name else path).resolve()
            if into.suffix != ".md" or not into.exists():
                continue
            if into not in headings:
                headings[into] = anchors(into.read_text(encoding="utf-8"))
            if fragment not in headings[into]:
                broken.append(f"{path.relative_to(root)}: {target}")
    return broken


def test_every_relative_link_in_the_readme_and_docs_resolves():
    assert (ROOT / "docs" / "index.md") in markdown_files(ROOT)
    broken = broken_links(ROOT)
    assert not broken, "broken relative links:\n  " + "\n  ".join(broken)


def test_every_anchor_names_a_heading():
    broken = broken_anchors(ROOT)
    assert not broken, "links to no heading:\n  " + "\n  ".join(broken)


def test_the_readme_is_at_most_350_lines():
    n = len((ROOT / "README.md").read_text(encoding="utf-8").splitlines())
    assert n <= MAX_README_LINES, f"README.md has {n} lines, at most {MAX_README_LINES} allowed"


def test_the_link_checker_finds_a_broken_link(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "bench").mkdir()
    (tmp_path / "bench" / "plot.png").write_bytes(b"")
    (tmp_path / "README.md").write_text(
        "See [the study](docs/study.md#table), [a missing page](docs/missing.md),\n"
        "[the web](https://example.org/x.md), [mail](mailto:a@b.c), [here](#anchor).\n"
        "```\n[inside a code block](docs/not-a-link.md)\n```\n")
    (tmp_path / "docs" / "study.md").write_text(
        "![plot](../bench/plot.png) ![gone](../bench/gone.png) [back](../README.md \"title\")\n")
    assert relative_links((tmp_path / "README.md").read_text()) == ["docs/study.md", "docs/missing.md"]
    assert broken_links(tmp_path) == ["README.md: docs/missing.md", "docs/study.md: ../bench/gone.png"]


def test_the_anchor_checker_slugs_as_github_and_finds_a_missing_heading(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text(
        "[ok](docs/study.md#the-swing-guard-simulationmax_slip) [again](docs/study.md#results-1)\n"
        "[gone](docs/study.md#no-such-heading) [self](#the-guide) [nowhere](#missing)\n# The guide\n")
    (tmp_path / "docs" / "study.md").write_text(
        "## The swing guard (`simulation.max_slip`)\n## Results\n### Results\n"
        "```\n# not a heading\n```\n")
    assert anchors((tmp_path / "docs" / "study.md").read_text()) == {
        "the-swing-guard-simulationmax_slip", "results", "results-1"}
    assert broken_anchors(tmp_path) == ["README.md: docs/study.md#no-such-heading", "README.md: #missing"]
