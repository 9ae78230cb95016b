"""The documentation holds together.

- docs/studies.md is what docs/make_studies.py makes from docs/studies.template.md and the
  current docs/studies/*/*/table.md: a re-run study whose table changed forces a regeneration.
- every study table is in the report, and every marker names a table that exists.
- every relative link (and image) in README.md and docs/**/*.md points to a file that exists,
  and a link to a heading (`page.md#heading`, `#heading`) to a heading that exists. Nothing is
  skipped: a page that does not exist yet is not linked.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"


def _generator():
    spec = importlib.util.spec_from_file_location("make_studies", DOCS / "make_studies.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_studies_md_is_generated_from_the_current_tables():
    gen = _generator()
    want = gen.render(gen.TEMPLATE.read_text(encoding="utf-8"))
    have = gen.OUT.read_text(encoding="utf-8")
    assert have == want, ("docs/studies.md is not what docs/make_studies.py makes from the "
                          "current tables and template: run python docs/make_studies.py")


def test_every_study_table_is_in_the_report():
    gen = _generator()
    named = {(s, e) for _, s, e in gen.markers(gen.TEMPLATE.read_text(encoding="utf-8"))}
    tables = {(p.parent.parent.name, p.parent.name) for p in gen.TABLES.glob("*/*/table.md")}
    assert tables - named == set(), f"tables not in docs/studies.template.md: {tables - named}"
    assert named - tables == set(), f"markers without a table file: {named - tables}"


def test_the_generator_inserts_a_table_where_its_marker_is(tmp_path):
    gen = _generator()
    (tmp_path / "s" / "e").mkdir(parents=True)
    (tmp_path / "s" / "e" / "table.md").write_text("| a |\n|---|\n| 1 |\n")
    text = gen.render("before\n<!-- table: s/e -->\nafter\n", tmp_path)
    assert text.endswith("before\n<!-- from " + tmp_path.name + "/s/e/table.md -->\n"
                         "| a |\n|---|\n| 1 |\nafter\n")
    assert gen.markers("x\n  <!-- table: s/e --> trailing\n") == []  # alone on its line only


# ---------------------------------------------------------------------------------- links

FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.M | re.S)
CODE_SPAN = re.compile(r"`[^`\n]*`")
# [text](target "title") and ![alt](target); the text may hold one level of brackets (images)
INLINE = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REFERENCE = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+\"[^\"]*\")?\s*$", re.M)
HTML = re.compile(r"<(?:a|img)\b[^>]*?\b(?:href|src)\s*=\s*\"([^\"]+)\"", re.I)
EXTERNAL = re.compile(r"^[a-z][a-z0-9+.-]*:", re.I)  # http:, https:, mailto:, ...
#: A template's headings partly come from what it includes: its links to headings are checked
#: against the page it renders to (same folder, so its file links resolve the same).
RENDERED = {DOCS / "studies.template.md": DOCS / "studies.md"}


def pages() -> list[Path]:
    return [ROOT / "README.md"] + sorted(DOCS.rglob("*.md"))


def prose(text: str) -> str:
    """The page without code blocks and code spans (paths there are not links)."""
    return CODE_SPAN.sub("", FENCE.sub("", text))


def links(text: str) -> list[str]:
    body = prose(text)
    return INLINE.findall(body) + REFERENCE.findall(body) + HTML.findall(body)


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link keeps its text
    text = re.sub(r"[^\w\- ]", "", text.strip().lower())
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for line in FENCE.sub("", path.read_text(encoding="utf-8")).splitlines():
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        s = slug(m.group(1))
        k = seen.get(s, 0)
        seen[s] = k + 1
        out.add(s if k == 0 else f"{s}-{k}")
    return out


def _show(path: Path, root: Path) -> str:
    return str(path.relative_to(root)) if path.is_relative_to(root) else str(path)


def broken_links(page: Path, root: Path = ROOT) -> list[str]:
    bad = []
    for target in links(page.read_text(encoding="utf-8")):
        if EXTERNAL.match(target):
            continue
        file_part, _, fragment = target.partition("#")
        dest = (page.parent / file_part).resolve() if file_part else page.resolve()
        dest = RENDERED.get(dest, dest)
        where = f"{_show(page, root)}: {target}"
        if not dest.exists():
            bad.append(f"{where}: no such file {_show(dest, root)}")
        elif fragment and dest.suffix == ".md" and fragment not in anchors(dest):
            bad.append(f"{where}: no heading #{fragment} in {_show(dest, root)}")
    return bad


def test_every_relative_link_points_to_a_file_that_exists():
    bad = [b for p in pages() for b in broken_links(p)]
    assert not bad, "broken links:\n" + "\n".join(bad)


def test_the_link_check_sees_a_broken_link(tmp_path):
    """The check above can fail: a missing file, a missing heading and an image are caught;
    a link inside code is not a link."""
    (tmp_path / "a.md").write_text("# Top\n\n## The A-team's page (v2)\n")
    page = tmp_path / "p.md"
    page.write_text("[ok](a.md#the-a-teams-page-v2) [top](#p) ![img](missing.png)\n"
                    "[gone](nowhere.md) [bad](a.md#nope) `[code](ignored.md)`\n"
                    "```\n[fenced](ignored.md)\n```\n# P\n")
    tmp_path = tmp_path.resolve()
    bad = broken_links(tmp_path / "p.md", tmp_path)
    assert len(bad) == 3 and all(("missing.png" in b) or ("nowhere.md" in b) or ("#nope" in b)
                                 for b in bad), bad
