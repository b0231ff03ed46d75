"""The benchmark's output helpers in scripts/benchmarks/runner.py (no
progress rows above their headers, no "Mean of empty slice" warning, no RMS
over one sample): checked without running the benchmark itself."""

import importlib
import os
import subprocess
import sys
import types
import warnings
from pathlib import Path

import numpy as np
import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


@pytest.fixture(scope="module")
def benchmark():
    """scripts/benchmarks/runner.py, what every table prints and computes
    with."""
    sys.path.insert(0, str(SCRIPTS))
    try:
        yield importlib.import_module("benchmarks.runner")
    finally:
        sys.path.remove(str(SCRIPTS))
        for name in [m for m in sys.modules
                     if m == "benchmarks" or m.startswith("benchmarks.")]:
            del sys.modules[name]


def test_tables_print_header_then_rows_on_stdout_only(benchmark, capsys):
    table = benchmark.Table("T", ["a", "b"])
    table.row(1, "x")
    table.row(2, "y")
    out, err = capsys.readouterr()
    assert err == ""
    lines = [line for line in out.splitlines() if line]
    assert lines == ["## T", "| a | b |", "|---|---|", "| 1 | x |",
                     "| 2 | y |"]


def test_rms_is_over_the_second_half_of_a_short_run(benchmark):
    """A 2 s run logged every 10 ms: the RMS averages the 101 samples of
    [1, 2] s (the old "after 2 s" window held one sample, or none)."""
    t = np.linspace(0.0, 2.0, 201)
    e = np.column_stack([np.where(t >= 1.0, 3.0, 100.0), np.zeros_like(t)])
    log = types.SimpleNamespace(t=t, e=e)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert benchmark.rms_second_half(log, 2.0) == pytest.approx(3.0)
    e[t >= 1.0, 0] = np.where(t[t >= 1.0] > 1.5, 4.0, 0.0)
    second = t >= 1.0
    expected = np.sqrt(np.mean(e[second, 0] ** 2))
    assert benchmark.rms_second_half(log, 2.0) == pytest.approx(expected)


def test_the_tables_find_the_files_they_load(benchmark):
    """The stiff table loads tests/stiff_arm.py and --campaign loads
    scripts/benchmark_campaign.py, from the package's own place."""
    assert (benchmark.TESTS / "stiff_arm.py").is_file()
    assert (benchmark.SCRIPTS / "benchmark_campaign.py").is_file()
    assert benchmark.SCRIPTS == SCRIPTS


def test_every_table_is_a_module_the_command_line_offers(benchmark):
    cli = importlib.import_module("benchmarks.__main__")
    modules = {path.stem for path in (SCRIPTS / "benchmarks").glob("*.py")}
    assert set(cli.TABLES) | {"targets", "runner", "__init__",
                              "__main__"} == modules
    for name in cli.TABLES + ("targets",):
        module = importlib.import_module(f"benchmarks.{name}")
        assert callable(getattr(module, f"{name}_table")), name


def test_the_documented_command_still_runs(tmp_path):
    """``python scripts/benchmark.py --help`` (docs/performance.md) lists
    every table."""
    root = SCRIPTS.parent
    env = {**os.environ, "PYTHONPATH": str(root)}
    result = subprocess.run(
        [sys.executable, str(SCRIPTS / "benchmark.py"), "--help"],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert result.returncode == 0, result.stderr
    for name in ("harness", "closed_loop", "evaluation", "duration",
                 "sampled", "anatomy", "sampled_discrete", "stiff",
                 "stiff_campaign"):
        assert name in result.stdout
