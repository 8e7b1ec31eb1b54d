"""The README is a front page (short), and every link it and ``docs/`` hold leads to a file."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

#: Longest the README may be, lines: a front page, with the design notes in ``docs/``.
README_LINES = 120

def _links(page: Path) -> list[str]:
    """Relative link targets of a Markdown page (anchors and web addresses left out)."""
    targets = re.findall(r"\]\(([^)\s]+)\)", page.read_text(encoding="utf-8"))
    return [t.split("#", 1)[0] for t in targets
            if not re.match(r"^[a-z]+:", t) and not t.startswith("#")]


def test_the_readme_is_a_front_page() -> None:
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()

    assert len(lines) <= README_LINES, f"README.md has {len(lines)} lines (at most {README_LINES})"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_link_leads_to_a_file(page: Path) -> None:
    missing = [target for target in _links(page) if not (page.parent / target).exists()]

    assert missing == [], f"{page.relative_to(ROOT)} links to missing {missing}"


def test_the_pages_link_somewhere() -> None:
    assert len(_links(ROOT / "README.md")) >= 10
