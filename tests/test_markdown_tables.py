"""Every Markdown table the project writes (summary.md and the printed
summary, the demo's table, the README and docs tables) is a valid table:
every row has as many cells as the header, pipes inside cells escaped."""

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from markdown_tables import cells, check_table, tables
from rsdac_drake.study.demo import metrics_table
from rsdac_drake.analysis.metrics import METRIC_KEYS
from rsdac_drake.study.results import (SUMMARY_COLUMNS, markdown_cell,
                                 markdown_rows, markdown_table)

ROOT = Path(__file__).resolve().parents[1]


def test_the_reader_splits_like_gfm():
    assert cells("| a | b \\| c | `x|y` |") == ["a", "b \\| c", "`x", "y`"]
    assert len(tables("| a | b |\n|---|---|\n| 1 | 2 |\n")) == 1
    assert tables("a | b\nno separator\n") == []
    with pytest.raises(AssertionError):
        check_table(tables("| peak |T| | b |\n|---|---|\n| 1 | 2 |\n")[0])


def _metrics(labels):
    entry = {key: 0.5 for key in METRIC_KEYS}
    entry.update(diverged=False, settling_time=None, saturation_fraction=None)
    return {"scenario": "s", "description": "d", "controllers": {
        label: {"metrics": dict(entry), "diverged": False, "wall_time": 1.0,
                "certificate": {"holds": True}} for label in labels}}


def test_the_summary_table_is_valid_with_pipes_in_titles_and_names():
    assert any("|" in title for _, title in SUMMARY_COLUMNS)  # |T| headers
    text = markdown_table(_metrics(["rdac", "a|b"]))
    (table,) = tables(text)
    check_table(table)
    assert len(table) == 4 and len(table[0]) == len(SUMMARY_COLUMNS)
    assert table[0][5] == "peak \\|T\\| (N m)"
    assert table[3][0] == "a\\|b"
    assert table[2][SUMMARY_COLUMNS.index(
        ("settling_time", "time into the ball (s)"))] == "never"


def test_markdown_rows_refuses_a_ragged_row():
    with pytest.raises(ValueError, match="2 cells, the header 3"):
        markdown_rows(["a", "b", "c"], [["1", "2"]])
    assert markdown_cell("x|y\nz") == "x\\|y z"


def test_the_demo_table_is_valid():
    t = np.linspace(0.0, 1.0, 11)
    log = SimpleNamespace(t=t, e=np.ones((11, 2)) * 0.01,
                          tau=np.ones((11, 2)), wall_time=0.5)
    (table,) = tables(metrics_table({"rdac": log, "x|y": log}, 0.5))
    check_table(table)
    assert len(table) == 4 and table[3][0] == "x\\|y"


def test_the_results_folder_and_printed_tables_are_valid(tmp_path, capsys):
    # summary.md and the printed table, from a real (short) run.
    from rsdac_drake.study import cli
    scenario = tmp_path / "s.yaml"
    scenario.write_text("controllers: [{kind: idc}, {kind: pd_gravity}]\n"
                        "duration: 0.05\nsettle_time: 0.0\n")
    out = tmp_path / "out"
    assert cli.main(["compare", str(scenario), "--out", str(out)]) == 0
    for text in (capsys.readouterr().out,
                 (out / "summary.md").read_text(encoding="utf-8")):
        (table,) = tables(text)
        check_table(table)
        assert [row[0] for row in table[2:]] == ["idc", "pd_gravity"]


@pytest.mark.parametrize("path", sorted(
    str(p.relative_to(ROOT)) for p in ROOT.glob("**/*.md")
    # The project's own files: not .git, virtual environments (.venv*) or
    # other hidden folders, nor build metadata.
    if not any(part.startswith(".") for part in p.relative_to(ROOT).parts)
    and "egg-info" not in str(p)))
def test_every_table_in_the_docs_is_valid(path):
    for table in tables((ROOT / path).read_text(encoding="utf-8")):
        check_table(table)
