"""The documentation the code cites is in the repository.

The code's comments cite the algorithm pages by file and section
(``lwpr.md`` §4e, ``rlwpr.md`` §2-3, ``docs/algorithm/tsk.md``). Every cited file
must exist under ``docs/`` (a bare name is looked up in ``docs/algorithm/``, then
``docs/``), and every cited section must be a heading of that page (``## 4.``,
``### 4e.``). The docs index lists every page, and relative links between pages
resolve. Plain text scans: well under a second.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
DOCS = ROOT / "docs"

#: ``.md`` names in the code that are files the code writes, not documentation.
OUTPUT_FILES = {"report.md"}

# a file reference, optionally followed (after closing quotes) by a run of sections
_REF = re.compile(r"(?P<path>[A-Za-z0-9_./-]*[A-Za-z0-9_-]\.md)(?P<rest>[^\n]*)")
_SECTIONS = re.compile(r"^[`'\"]*[ \t]*(?P<run>§[0-9][^\s),;:]*)")
_TITLE = re.compile(r'^[`\'"]*,[ \t]*"(?P<title>[^"]+)"')
_ITEM = re.compile(r"^§?(?P<a>[0-9]+)(?P<al>[a-z]?)(?:[-–]§?(?P<b>[0-9]+)(?P<bl>[a-z]?))?$")
_HEADING = re.compile(r"^#{1,6}[ \t]+(?P<text>.+?)[ \t]*$", re.MULTILINE)
_LINK = re.compile(r"\]\((?P<target>[^)#\s]+\.md)(?:#[^)]*)?\)")


def sections(run: str) -> set[str]:
    """The section ids a run such as ``§4-§7``, ``§2-3``, ``§4a-4d`` or ``§4d/§7`` cites."""
    out: set[str] = set()
    for item in re.split(r"[/,]", run.rstrip(".")):
        m = _ITEM.match(item.strip())
        if m is None:
            raise ValueError(f"cannot parse section reference {run!r}")
        a, al, b, bl = m["a"], m["al"], m["b"], m["bl"]
        if b is None:
            out.add(a + al)
        elif not al and not bl:  # §1-3: every section in between
            out.update(str(i) for i in range(int(a), int(b) + 1))
        elif a == b and al and bl:  # §4a-4d: every subsection in between
            out.update(a + chr(c) for c in range(ord(al), ord(bl) + 1))
        else:
            out.update({a + al, b + bl})
    return out


def heading_ids(page: Path) -> tuple[set[str], set[str]]:
    """(section ids, heading texts) of a Markdown page: ``### 4e. The …`` gives ``4e``."""
    ids, titles = set(), set()
    for m in _HEADING.finditer(page.read_text(encoding="utf-8")):
        text = m["text"]
        titles.add(text)
        first = re.match(r"^§?([0-9]+[a-z]?)[.)]?(?:\s|$)", text)
        if first:
            ids.add(first.group(1))
    return ids, titles


def resolve(ref: str) -> Path | None:
    """The page a reference names: ``docs/…`` from the root, a bare name under docs/."""
    if ref.startswith("docs/"):
        p = ROOT / ref
        return p if p.is_file() else None
    name = ref.rsplit("/", 1)[-1]
    for base in (DOCS / "algorithm", DOCS, ROOT):
        if (base / name).is_file():
            return base / name
    return None


def code_references() -> list[tuple[str, int, str, set[str], str | None]]:
    """(file, line, reference, cited sections, cited title) for every .md reference in src/."""
    refs = []
    for f in sorted(SRC.rglob("*.py")):
        for no, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1):
            for m in _REF.finditer(line):
                ref = m["path"]
                if ref.rsplit("/", 1)[-1] in OUTPUT_FILES:
                    continue
                s = _SECTIONS.match(m["rest"])
                t = _TITLE.match(m["rest"])
                refs.append((str(f.relative_to(ROOT)), no, ref,
                             sections(s["run"]) if s else set(), t["title"] if t else None))
    return refs


def test_section_parser():
    assert sections("§4e") == {"4e"}
    assert sections("§2-3") == {"2", "3"}
    assert sections("§4-§7") == {"4", "5", "6", "7"}
    assert sections("§4a-4d") == {"4a", "4b", "4c", "4d"}
    assert sections("§4d/§7") == {"4d", "7"}
    assert sections("§1.") == {"1"}
    with pytest.raises(ValueError):
        sections("§x")


def test_every_cited_page_and_section_exists():
    refs = code_references()
    # the code cites the algorithm pages dozens of times; finding none means the scan broke
    assert len(refs) >= 25, refs
    assert sum(1 for r in refs if r[3]) >= 15
    problems = []
    for where, no, ref, secs, title in refs:
        page = resolve(ref)
        if page is None:
            problems.append(f"{where}:{no}: {ref} is not under docs/")
            continue
        ids, titles = heading_ids(page)
        missing = sorted(secs - ids)
        if missing:
            problems.append(f"{where}:{no}: {ref} has no section {', '.join(missing)}")
        if title is not None and title not in titles:
            problems.append(f"{where}:{no}: {ref} has no heading {title!r}")
    assert not problems, "\n".join(problems)


def test_docs_index_lists_every_page():
    index = DOCS / "README.md"
    text = index.read_text(encoding="utf-8")
    linked = {(index.parent / m["target"]).resolve() for m in _LINK.finditer(text)}
    pages = {p.resolve() for p in DOCS.rglob("*.md")} - {index.resolve()}
    assert pages, "no documentation pages found"
    unlisted = sorted(str(p.relative_to(ROOT)) for p in pages - linked)
    assert not unlisted, f"pages missing from docs/README.md: {unlisted}"


def test_relative_links_between_pages_resolve():
    broken = []
    for page in [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]:
        for m in _LINK.finditer(page.read_text(encoding="utf-8")):
            target = m["target"]
            if "://" in target:
                continue
            if not (page.parent / target).is_file():
                broken.append(f"{page.relative_to(ROOT)} -> {target}")
    assert not broken, broken
