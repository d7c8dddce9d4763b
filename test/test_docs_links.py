"""The documents' relative links resolve: every file a link names exists and every
``#anchor`` names a heading of its target, in the README, docs/findings.md, msg_docs and
every run folder's README, so moving a section cannot leave a reader at a dead link."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = sorted([ROOT / "README.md", *ROOT.glob("docs/*.md"), *ROOT.glob("msg_docs/*.md"),
                    *ROOT.glob("docs/results/**/*.md")])
LINK = re.compile(r"\]\(([^)\s]+)\)")
FENCE = re.compile(r"```.*?```", re.S)


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    text = FENCE.sub("", path.read_text())
    return {slug(line.lstrip("#")) for line in text.splitlines() if line.startswith("#")}


def broken_links(path: Path) -> list[str]:
    broken = []
    for link in LINK.findall(FENCE.sub("", path.read_text())):
        if re.match(r"[a-z]+:", link):  # http:, https:, mailto:
            continue
        name, _, anchor = link.partition("#")
        target = (path.parent / name).resolve() if name else path
        if not target.exists():
            broken.append(f"{link} (no such file)")
        elif anchor and target.suffix == ".md" and anchor not in anchors(target):
            broken.append(f"{link} (no heading #{anchor} in {target.name})")
    return broken


def test_slug_follows_github():
    assert slug(" The robot cell (`mixadv_ros/cell/`, no ROS)") == \
        "the-robot-cell-mixadv_roscell-no-ros"
    assert slug("Results beside the paper: the paper's own setting") == \
        "results-beside-the-paper-the-papers-own-setting"


def test_a_dead_link_is_found(tmp_path):
    doc = tmp_path / "a.md"
    (tmp_path / "b.md").write_text("# Here\n")
    doc.write_text("# Top\n[ok](b.md#here) [self](#top) [gone](c.md) [moved](b.md#there)\n"
                   "```\n[in code](nowhere.md)\n```\n")
    assert broken_links(doc) == ["c.md (no such file)", "b.md#there (no heading #there in b.md)"]


def test_every_relative_link_resolves():
    assert len(DOCUMENTS) > 3
    broken = [f"{path.relative_to(ROOT)}: {link}" for path in DOCUMENTS
              for link in broken_links(path)]
    assert broken == []
