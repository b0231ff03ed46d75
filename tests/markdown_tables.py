"""A reader of GitHub-flavoured Markdown tables, for the tests: finds every
table in a text and splits its rows into cells the way GFM does (at every
``|`` not escaped by a backslash, code spans included)."""

import re

_SEPARATOR = re.compile(r"^\|?\s*:?-{3,}:?\s*(\|\s*:?-{3,}:?\s*)*\|?$")


def cells(line: str) -> list[str]:
    """The cells of one table row."""
    text = line.strip()
    if text.startswith("|"):
        text = text[1:]
    if text.endswith("|") and not text.endswith("\\|"):
        text = text[:-1]
    return [c.strip() for c in re.split(r"(?<!\\)\|", text)]


def tables(text: str) -> list[list[list[str]]]:
    """Every table of ``text``: a list of rows (the header, the separator,
    then the body), each a list of cells. A table is a header line followed
    by a separator line (|---|---|), then the lines that start with |."""
    lines = text.splitlines()
    found = []
    in_code = False
    for i, line in enumerate(lines):
        if line.lstrip().startswith("```"):
            in_code = not in_code
        if in_code or i + 1 >= len(lines):
            continue
        if "|" in line and _SEPARATOR.match(lines[i + 1].strip()):
            rows = [line, lines[i + 1]]
            for next_line in lines[i + 2:]:
                if not next_line.strip().startswith("|"):
                    break
                rows.append(next_line)
            found.append(rows)
    return [[cells(r) for r in rows] for rows in found]


def check_table(rows: list[list[str]]) -> None:
    """Asserts a GFM table: every row, the separator too, has as many
    cells as the header."""
    width = len(rows[0])
    for row in rows:
        assert len(row) == width, (
            f"a row has {len(row)} cells, the header {width}: {row}")
