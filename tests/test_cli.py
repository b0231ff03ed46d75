"""The rsdac-drake command line, end to end on a short scenario."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from rsdac_drake import cli
from rsdac_drake.metrics import METRIC_KEYS
from rsdac_drake.scenarios import list_scenarios

SCENARIO = """\
description: "short CLI test"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
  torque_limits: true
controllers:
  - {kind: rdac}
  - {kind: idc}
  - {kind: sliding_mode, sample_period: 0.001}
duration: 0.4
settle_time: 0.2
log_period: 0.002
initial_error: [0.05, -0.05]
"""

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def scenario_file(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text(SCENARIO, encoding="utf-8")
    return path


def test_list_prints_each_shipped_scenario(capsys):
    assert cli.main(["list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [line.split()[0] for line in lines] == [
        name for name, _ in list_scenarios()]


def test_compare_writes_a_complete_results_folder(scenario_file, tmp_path,
                                                  capsys):
    out = tmp_path / "out"
    assert cli.main(["compare", str(scenario_file), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| rdac |" in printed and f"wrote {out}" in printed
    metrics = json.loads((out / "metrics.json").read_text())
    assert list(metrics["controllers"]) == ["rdac", "idc", "sliding_mode"]
    for label, entry in metrics["controllers"].items():
        assert set(entry["metrics"]) == set(METRIC_KEYS)
        assert entry["diverged"] is False
        assert entry["simulated_time"] == pytest.approx(0.4)
        log = np.load(out / "logs" / f"{label}.npz")
        assert log["q"].shape == (len(log["t"]), 2)
        e = log["q"] - log["q_d"]
        rms = np.sqrt(np.mean(np.sum(e[log["t"] >= 0.2] ** 2, axis=1)))
        assert entry["metrics"]["rms_error"] == pytest.approx(rms)
    cert = metrics["controllers"]["rdac"]["certificate"]
    assert cert["holds"] is True and cert["e_ball"] > 0
    with open(out / "summary.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert [row[0] for row in rows[1:]] == ["rdac", "idc", "sliding_mode"]
    assert "| sliding_mode |" in (out / "summary.md").read_text()
    for png in ("tracking", "error_norm", "torques", "adaptive_gains",
                "bound_estimates", "certificate_rdac"):
        assert (out / f"{png}.png").read_bytes()[:8] == PNG_SIGNATURE
    assert "nominal_model" in (out / "scenario.yaml").read_text()
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


def test_run_one_controller(scenario_file, tmp_path):
    out = tmp_path / "one"
    assert cli.main(["run", str(scenario_file), "--controller", "idc",
                     "--out", str(out), "--duration", "0.2"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert list(metrics["controllers"]) == ["idc"]
    assert metrics["duration"] == pytest.approx(0.2)
    assert not (out / "adaptive_gains.png").exists()  # IDC has no â, b̂


def test_existing_folder_needs_force(scenario_file, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("old")
    assert cli.main(["run", str(scenario_file), "--controller", "idc",
                     "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "keep.txt").exists()  # nothing ran, nothing replaced
    assert cli.main(["run", str(scenario_file), "--controller", "idc",
                     "--out", str(out), "--force"]) == 0
    assert not (out / "keep.txt").exists()
    assert (out / "metrics.json").exists()


def test_an_interrupted_write_leaves_no_complete_looking_folder(
        scenario_file, tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(cli, "plot_torques", broken)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        cli.main(["run", str(scenario_file), "--controller", "idc",
                  "--out", str(out)])
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [scenario_file]


def test_diverged_run_is_reported_with_partial_logs(scenario_file, tmp_path,
                                                    capsys):
    text = SCENARIO.replace("  - {kind: idc}", "  - {kind: idc, name: weak,"
                            " gains: {mu: 0.1, k_a: 0.1}}").replace(
        "duration: 0.4", "duration: 1.5") + "error_cap: 0.1\n"
    scenario_file.write_text(text)
    out = tmp_path / "out"
    assert cli.main(["compare", str(scenario_file), "--out", str(out)]) == 0
    assert "weak diverged" in capsys.readouterr().out
    metrics = json.loads((out / "metrics.json").read_text())
    weak = metrics["controllers"]["weak"]
    assert weak["diverged"] is True and "cap" in weak["divergence_reason"]
    assert weak["simulated_time"] < 1.5
    assert len(np.load(out / "logs" / "weak.npz")["t"]) > 1
    assert metrics["controllers"]["rdac"]["diverged"] is False


def test_bad_scenario_is_an_error_and_runs_nothing(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("duraton: 1\n")
    out = tmp_path / "out"
    assert cli.main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "unknown key 'duraton'" in err and "valid keys" in err
    assert not out.exists()


def test_html_replay(scenario_file, tmp_path):
    html = tmp_path / "replay.html"
    assert cli.main(["run", str(scenario_file), "--controller", "rdac",
                     "--out", str(tmp_path / "out"), "--duration", "0.2",
                     "--html", str(html)]) == 0
    assert html.read_text().startswith("<!DOCTYPE html>")
    assert html.stat().st_size > 100_000


def test_progress_bar_draws_to_the_end():
    class Stream:
        text = ""

        def write(self, s):
            Stream.text += s

        def flush(self):
            pass

        def isatty(self):
            return False
    bar = cli.ProgressBar(Stream(), always=True)
    for t in np.linspace(0.0, 2.0, 50):
        bar("rdac", t, 2.0)
    assert Stream.text.endswith("2.00 / 2 s\n")
    assert "#" * 30 in Stream.text


def test_python_dash_m_entry_point():
    result = subprocess.run([sys.executable, "-m", "rsdac_drake", "list"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0
    assert "two_link_payload_friction" in result.stdout


def test_meshcat_live_view_is_paced_and_recorded(scenario_file, tmp_path,
                                                 capsys, monkeypatch):
    seen = {}
    real_run = cli.run_scenario

    def spy(scenario, controllers, **kwargs):
        seen["realtime"] = scenario.simulator.target_realtime_rate
        seen["record"] = kwargs["record_meshcat"]
        seen["meshcat"] = kwargs["meshcat"]
        return real_run(scenario, controllers, **kwargs)
    monkeypatch.setattr(cli, "run_scenario", spy)
    assert cli.main(["run", str(scenario_file), "--controller", "idc",
                     "--out", str(tmp_path / "out"), "--duration", "0.1",
                     "--meshcat"]) == 0
    assert seen["realtime"] == 1.0 and seen["record"] is True
    assert seen["meshcat"] is not None
    assert "Meshcat: open http://" in capsys.readouterr().out
