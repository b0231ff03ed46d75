"""The docs speak to users about the program, never about how it was made:
no doc under docs/ nor README.md mentions tickets of a tracker, working
sessions or branches being merged; no code comment cites a ticket by
number."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Built from pieces so that this file does not match itself.
DOC_WORDS = [re.compile(pattern, re.IGNORECASE) for pattern in (
    r"\bissue" + r"s?\b", r"\bsession" + r"s?\b", r"\bmerg(ed|ing) " + "main",
    r"\bthis " + r"branch\b")]
CODE_WORDS = [re.compile(pattern, re.IGNORECASE) for pattern in (
    r"\bissue" + r"\s+\d", r"\bissue" + r"'s\b", r"\(issue" + r"[:)]",
    r"\bthe " + r"issue\b")]


def _hits(paths, patterns):
    hits = []
    for path in paths:
        text = path.read_text(encoding="utf-8")
        for number, line in enumerate(text.splitlines(), 1):
            if any(p.search(line) for p in patterns):
                hits.append(f"{path.relative_to(ROOT)}:{number}: {line}")
    return hits


def test_docs_do_not_speak_of_issues_or_sessions():
    docs = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    assert len(docs) > 3
    hits = _hits(docs, DOC_WORDS)
    assert not hits, ("docs speak to users: say what the program does, "
                      "not which ticket or session it came from:\n"
                      + "\n".join(hits))


def test_code_comments_cite_no_ticket():
    code = [path for folder in ("rsdac_drake", "scripts", "tests")
            for path in sorted((ROOT / folder).rglob("*.py"))
            if path != Path(__file__).resolve()]
    hits = _hits(code, CODE_WORDS)
    assert not hits, ("say what the code does and why, not which ticket "
                      "asked for it:\n" + "\n".join(hits))


def test_the_patterns_catch_what_they_are_for():
    assert _matches(DOC_WORDS, "as the Issue asks") and _matches(
        DOC_WORDS, "in the last session") and _matches(
        DOC_WORDS, "after merging main")
    assert not _matches(DOC_WORDS, "the tissue of a model")
    assert _matches(CODE_WORDS, "the gains of issue 10") and _matches(
        CODE_WORDS, "(issue: fixed cost)") and _matches(
        CODE_WORDS, "the issue's targets")
    assert not _matches(CODE_WORDS, '@pytest.fixture(scope="session")')


def _matches(patterns, text):
    return any(p.search(text) for p in patterns)
