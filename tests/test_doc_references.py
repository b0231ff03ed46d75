"""Every reference to a doc in the tree (code, tests, scripts, README and
the docs themselves) names a file that exists, and where it names a
section in quotes ('docs/sampled.md, "Discrete plants"'), a heading of
that file that starts with it."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = re.compile(
    r"(?<![\w/])(docs/[\w/.-]+?\.md)(?:,?\s*\"([A-Z][^\"]{0,80})\")?")


def _sources():
    for folder in ("rsdac_drake", "tests", "scripts", "docs"):
        yield from sorted((ROOT / folder).rglob("*.py"))
        yield from sorted((ROOT / folder).rglob("*.md"))
    yield ROOT / "README.md"


def _flat(text):
    # Join wrapped lines, dropping the comment markers of wrapped comments.
    return re.sub(r"\n\s*(?:#\s*)?", " ", text)


def _headings(path):
    return [re.sub(r"^#+\s*", "", line).strip()
            for line in path.read_text(encoding="utf-8").splitlines()
            if re.match(r"^#{1,6} ", line)]


def _broken(text, root=ROOT):
    broken = []
    for match in REFERENCE.finditer(_flat(text)):
        name, section = match.group(1), match.group(2)
        target = root / name
        if not target.is_file():
            broken.append(f"{name}: no such file")
        elif section and not any(h.startswith(section.strip())
                                 for h in _headings(target)):
            broken.append(f'{name}: no section "{section}"')
    return broken


def test_every_doc_reference_resolves():
    hits = []
    for path in _sources():
        if path == Path(__file__).resolve():
            continue
        hits += [f"{path.relative_to(ROOT)}: {b}"
                 for b in _broken(path.read_text(encoding="utf-8"))]
    assert not hits, ("a doc or section moved: update the reference or the "
                      "heading:\n" + "\n".join(hits))


def test_the_parser_finds_what_it_is_for(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "guide.md").write_text(
        "# Guide\n\n## Discrete plants\n\ntext\n", encoding="utf-8")
    assert _broken('see docs/guide.md, "Discrete plants".', tmp_path) == []
    assert _broken('(docs/guide.md, "Discrete\n    plants")', tmp_path) == []
    assert _broken('# docs/guide.md "Discrete\n# plants"', tmp_path) == []
    assert _broken('docs/guide.md, "Continuous plants"', tmp_path) == [
        'docs/guide.md: no section "Continuous plants"']
    assert _broken("docs/other.md says so", tmp_path) == [
        "docs/other.md: no such file"]
