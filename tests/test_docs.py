"""Every relative link in README.md and docs/ resolves: the file (or folder) exists and, for ``page.md#anchor``, the
page has a heading with that anchor (GitHub's rule: lower case, punctuation dropped, spaces to hyphens), so a page
or section that moves cannot leave a dead link behind."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.MULTILINE | re.DOTALL)
INLINE_CODE = re.compile(r"`[^`\n]*`")
HEADING = re.compile(r"^#{1,6}\s+(.*?)\s*#*\s*$", re.MULTILINE)


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: markup and punctuation dropped, lower case, spaces to hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link in a heading keeps its text
    text = text.replace("`", "").replace("*", "").lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """The anchors of a page's headings, duplicates numbered as GitHub numbers them (``-1``, ``-2``, ...)."""
    seen: dict[str, int] = {}
    found = set()
    for heading in HEADING.findall(FENCE.sub("", page.read_text())):
        base = slug(heading)
        count = seen.get(base, 0)
        seen[base] = count + 1
        found.add(base if count == 0 else f"{base}-{count}")
    return found


def relative_links(page: Path) -> list[str]:
    text = INLINE_CODE.sub("", FENCE.sub("", page.read_text()))
    return [t for t in LINK.findall(text) if not re.match(r"^[a-z][a-z0-9+.-]*:", t)]


def test_the_slug_follows_github():
    assert slug("Results: T-DIRL against DIRL (`bash scripts/irl_pipeline.sh out/irl60 60`)") == (
        "results-t-dirl-against-dirl-bash-scriptsirl_pipelinesh-outirl60-60")
    assert slug("How wide can the margin be?") == "how-wide-can-the-margin-be"
    assert slug("The paper's training scene (the hall)") == "the-papers-training-scene-the-hall"


def test_a_dead_link_is_found(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("# Top\n[ok](#top) [gone](missing.md) [bad anchor](#nowhere)\n```\n[in code](x.md)\n```\n")
    assert relative_links(page) == ["#top", "missing.md", "#nowhere"]
    assert anchors(page) == {"top"}


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(REPO)) for p in PAGES])
def test_every_relative_link_resolves(page: Path):
    dead = []
    for target in relative_links(page):
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            dead.append(f"{target} (no such file)")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            dead.append(f"{target} (no heading #{anchor} in {dest.relative_to(REPO)})")
    assert not dead, f"{page.relative_to(REPO)}: dead links: {', '.join(dead)}"


def python_blocks(page: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", page.read_text(), re.MULTILINE | re.DOTALL)


def test_the_architecture_examples_run():
    """docs/architecture.md's examples (a layer, a policy, a scenario, ...) run as written, each in a fresh process
    (they register entries, which must not leak into other tests)."""
    blocks = python_blocks(REPO / "docs" / "architecture.md")
    assert len(blocks) >= 4
    for block in blocks:
        result = subprocess.run([sys.executable, "-c", block], cwd=REPO, capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, f"this example fails:\n{block}\n{result.stderr[-2000:]}"
