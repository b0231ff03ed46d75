"""The benchmark's output helpers in scripts/benchmarks/runner.py (no
progress rows above their headers, no "Mean of empty slice" warning, no RMS
over one sample): checked without running the benchmark itself."""

import importlib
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
