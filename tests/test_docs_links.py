"""The README and docs/ point at things that exist: every relative link and image resolves
(a ``#fragment`` to a heading of the file it names), and every repository path they quote
(``app/…``, ``tests/…``, ``robots/…`` …) is a file or folder of this checkout."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = sorted([REPO / "README.md", *(REPO / "docs").glob("**/*.md")])

FENCE = re.compile(r"^ {0,3}```.*?^ {0,3}```[^\n]*$", re.S | re.M)
CODE = re.compile(r"`[^`\n]*`")
LINK = re.compile(r"!?\[(?:[^\]\n]|\n(?!\n))*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HTML_SRC = re.compile(r"""<(?:img|a)\b[^>]*\b(?:src|href)=["']([^"']+)["']""", re.I)
HEADING = re.compile(r"^ {0,3}#{1,6}\s+(.+?)\s*#*\s*$", re.M)
QUOTED_PATH = re.compile(
    r"`((?:app|tests|robots|calibration|frontend_assets|docs|\.ci)/[^`\s*?<>…]*?)`")


def _prose(text: str) -> str:
    """The text without code: links inside code blocks and spans are not links."""
    return CODE.sub("", FENCE.sub("", text))


def _slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)    # a link's text only
    text = text.replace("`", "").strip().lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    anchors = set()
    for heading in HEADING.findall(FENCE.sub("", path.read_text(encoding="utf-8"))):
        slug = _slug(heading)
        count = seen.get(slug, 0)
        seen[slug] = count + 1
        anchors.add(slug if count == 0 else f"{slug}-{count}")
    return anchors


def _targets(path: Path) -> list[str]:
    prose = _prose(path.read_text(encoding="utf-8"))
    return LINK.findall(prose) + HTML_SRC.findall(prose)


def _relative(target: str) -> bool:
    return not re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I)      # http:, mailto: …


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_and_image_resolves(doc: Path) -> None:
    broken = []
    for target in _targets(doc):
        if not _relative(target):
            continue
        file_part, _, fragment = target.partition("#")
        resolved = (doc.parent / file_part).resolve() if file_part else doc
        if not resolved.exists():
            broken.append(f"{target}: no such file {resolved.relative_to(REPO)}")
        elif fragment and resolved.suffix == ".md" and fragment not in _anchors(resolved):
            broken.append(f"{target}: no heading #{fragment} in "
                          f"{resolved.relative_to(REPO)}")
    assert not broken, f"{doc.relative_to(REPO)}:\n  " + "\n  ".join(broken)


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_every_quoted_repository_path_exists(doc: Path) -> None:
    text = FENCE.sub("", doc.read_text(encoding="utf-8"))
    missing = sorted({quoted for quoted in QUOTED_PATH.findall(text)
                      if not (REPO / quoted.split(":")[0].rstrip("/")).exists()})
    assert not missing, f"{doc.relative_to(REPO)} names paths that do not exist: {missing}"


def test_the_readme_shows_a_picture_and_links_every_doc() -> None:
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    targets = set(_targets(REPO / "README.md"))
    assert any(t.startswith("docs/img/") for t in targets), "the README lost its picture"
    for doc in (REPO / "docs").glob("*.md"):
        assert f"docs/{doc.name}" in targets, f"the README does not link docs/{doc.name}"
    assert "<!-- run-command -->" in readme and "<!-- test-command -->" in readme
