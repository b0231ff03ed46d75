"""The rsdac-drake command line, end to end on a short scenario."""

import csv
import json
import logging
import re
import subprocess
import sys

import numpy as np
import pytest

from rsdac_drake.study import cli
from rsdac_drake.analysis.metrics import METRIC_KEYS
from rsdac_drake.study.scenarios import list_scenarios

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
    scenarios, campaigns = capsys.readouterr().out.strip().split("\n\n")
    scenarios, campaigns = scenarios.splitlines(), campaigns.splitlines()
    assert scenarios[0].startswith("Scenarios")
    assert [line.split()[0] for line in scenarios[1:]] == [
        name for name, _ in list_scenarios()]
    assert campaigns[0].startswith("Campaigns")
    assert [line.split()[0] for line in campaigns[1:]] == [
        "iiwa14_box", "two_link_gain_sweep"]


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
    for png in ("tracking", "tracking_error", "error_norm", "torques",
                "adaptive_gains", "bound_estimates", "certificate_rdac"):
        assert (out / f"{png}.png").read_bytes()[:8] == PNG_SIGNATURE
    assert "nominal_model" in (out / "scenario.yaml").read_text()
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


def test_run_one_controller(scenario_file, tmp_path):
    out = tmp_path / "one"
    assert cli.main(["run", str(scenario_file), "--controller", "idc",
                     "--out", str(out), "--duration", "0.2", "--settle-time", "0.1"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert list(metrics["controllers"]) == ["idc"]
    assert metrics["duration"] == pytest.approx(0.2)
    # The plant's joints, in Drake's order, with their units.
    assert metrics["joints"] == [
        {"name": f"joint{i}", "type": "revolute", "position_unit": "rad",
         "velocity_unit": "rad/s", "effort_unit": "N m"} for i in (1, 2)]
    assert not (out / "adaptive_gains.png").exists()  # IDC has no â, b̂


def _idc(scenario_file, out, *extra):
    return cli.main(["run", str(scenario_file), "--controller", "idc",
                     "--duration", "0.1", "--settle-time", "0.05", "--out", str(out), *extra])


# The folder rule (--force, --out ., modes) is tested for every verb in
# tests/test_output_folders.py.


def test_an_interrupted_write_leaves_no_complete_looking_folder(
        scenario_file, tmp_path, monkeypatch, capsys):
    def broken(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(cli, "plot_torques", broken)
    out = tmp_path / "out"
    assert cli.main(["run", str(scenario_file), "--controller", "idc",
                     "--out", str(out)]) == 130
    assert capsys.readouterr().err.splitlines()[-1] == (
        "rsdac-drake: interrupted; no results were written (an existing "
        "--out folder is left as it was)")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [scenario_file]


def test_diverged_run_is_reported_with_partial_logs(scenario_file, tmp_path,
                                                    capsys):
    text = SCENARIO.replace("  - {kind: idc}", "  - {kind: idc, name: weak,"
                            " gains: {mu: 0.1, k_a: 0.1}}").replace(
        "duration: 0.4", "duration: 1.5") + "error_cap: 0.1\n"
    scenario_file.write_text(text)
    out = tmp_path / "out"
    # A diverged run makes the exit code 1; the folder is still written.
    assert cli.main(["compare", str(scenario_file), "--out", str(out)]) == 1
    assert "weak diverged" in capsys.readouterr().out
    metrics = json.loads((out / "metrics.json").read_text())
    weak = metrics["controllers"]["weak"]
    assert weak["diverged"] is True and "cap" in weak["divergence_reason"]
    assert weak["simulated_time"] < 1.5
    logs = np.load(out / "logs" / "weak.npz")
    assert len(logs["t"]) > 1
    assert metrics["controllers"]["rdac"]["diverged"] is False
    # The sample that crossed the cap is the log's last, at the time and
    # with the ‖e‖ the message gives, and the metrics see it.
    found = re.search(r"‖e‖ = (\S+) rad exceeded the cap 0.1 at t = (\S+) s",
                      weak["divergence_reason"])
    e_last = float(np.linalg.norm(logs["q"][-1] - logs["q_d"][-1]))
    assert e_last > 0.1
    assert f"{e_last:.3g}" == found.group(1)
    assert f"{logs['t'][-1]:.4g}" == found.group(2)
    assert weak["metrics"]["max_error_whole_run"] == pytest.approx(e_last)
    assert weak["status"] == "diverged"
    assert weak["stopped_at"] == pytest.approx(logs["t"][-1])
    summary = (out / "summary.md").read_text()
    assert f"| weak | diverged at t = {logs['t'][-1]:.4g} s |" in summary
    if logs["t"][-1] < 0.2:  # stopped before settle_time: "n/a"
        assert weak["metrics"]["rms_error"] is None
        assert weak["metrics"]["max_error"] is None
    assert metrics["controllers"]["rdac"]["status"] == "finished"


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
                     "--out", str(tmp_path / "out"), "--duration", "0.2", "--settle-time", "0.1",
                     "--html", str(html)]) == 0
    assert html.read_text().startswith("<!DOCTYPE html>")
    assert html.stat().st_size > 100_000


def test_html_alone_does_not_announce_a_meshcat_server(scenario_file,
                                                       tmp_path, capsys,
                                                       caplog):
    caplog.set_level(logging.INFO, logger="drake")
    html = tmp_path / "replay.html"
    assert cli.main(["run", str(scenario_file), "--controller", "idc",
                     "--out", str(tmp_path / "out"), "--duration", "0.05", "--settle-time", "0.02",
                     "--html", str(html)]) == 0
    printed = capsys.readouterr()
    text = printed.out + printed.err + caplog.text
    assert "Meshcat listening" not in text and "localhost" not in text
    assert f"wrote the Meshcat replay {html}" in printed.out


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
    # The last drawing: the whole bar, the whole duration, one line.
    last = Stream.text.split("\r")[-1]
    assert last.endswith("\n") and last.count("\n") == 1
    assert last.lstrip().startswith("rdac |" + "#" * 30 + "|")
    assert "2.00 / 2 s" in last


def test_progress_bar_gives_each_run_its_line_and_ends_a_short_one():
    import io
    stream = io.StringIO()
    bar = cli.ProgressBar(stream, always=True)
    bar("rdac", 0.0, 2.0)
    bar("rdac", 0.7, 2.0)  # diverged at 0.7 s: the next run starts
    bar("idc", 0.0, 2.0)
    bar("idc", 2.0, 2.0)
    bar.close()
    lines = stream.getvalue().split("\n")
    assert len(lines) == 3 and lines[2] == ""
    assert "0.70 / 2 s" in lines[0].split("\r")[-1]
    assert "idc |" in lines[1] and "2.00 / 2 s" in lines[1].split("\r")[-1]


def test_progress_bar_is_silent_off_a_terminal():
    import io
    stream = io.StringIO()  # isatty() is False
    bar = cli.ProgressBar(stream)
    for t in np.linspace(0.0, 2.0, 5):
        bar("rdac", t, 2.0)
    bar.close()
    assert stream.getvalue() == ""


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
                     "--out", str(tmp_path / "out"), "--duration", "0.1", "--settle-time", "0.05",
                     "--meshcat"]) == 0
    assert seen["realtime"] == 1.0 and seen["record"] is True
    assert seen["meshcat"] is not None
    assert "Meshcat: open http://" in capsys.readouterr().out


# ---- a user's own robot from the command line -------------------------------
def test_compare_on_a_users_three_link_urdf(tmp_path, monkeypatch, capsys):
    from user_arm import three_link_urdf
    folder = tmp_path / "mine"
    folder.mkdir()
    three_link_urdf(folder, "arm3_nominal.urdf")
    true = three_link_urdf(folder, "arm3_true.urdf", scale=1.3)
    (folder / "arm3.yaml").write_text(f"""\
robot: {{nominal_model: arm3_nominal.urdf, true_model: "file://{true}"}}
trajectory: !Sinusoids {{q0: 0.2, amplitude: 0.3, frequency: 0.4}}
uncertainty: {{friction: {{viscous: 0.2, coulomb: 0.5}}}}
controllers: [{{kind: rdac}}, {{kind: idc}}]
duration: 0.5
settle_time: 0.25
""", encoding="utf-8")
    monkeypatch.chdir(tmp_path)  # the scenario's paths start at its folder
    assert cli.main(["compare", "mine/arm3.yaml", "--out", "res"]) == 0
    metrics = json.loads((tmp_path / "res" / "metrics.json").read_text())
    rdac = metrics["controllers"]["rdac"]["metrics"]
    idc = metrics["controllers"]["idc"]["metrics"]
    assert rdac["rms_error"] < 0.02 and not rdac["diverged"]
    assert rdac["rms_error"] < idc["rms_error"]  # 30 % heavier than modelled
    log = np.load(tmp_path / "res" / "logs" / "rdac.npz")
    assert log["q"].shape[1] == 3
    # The scenario as run reproduces from the results folder, from anywhere.
    from rsdac_drake.study.scenarios import load_scenario
    again = load_scenario(tmp_path / "res" / "scenario.yaml")
    assert again.robot.nominal_model == str(folder / "arm3_nominal.urdf")
    assert again.robot.true_model == str(true)


def test_the_scenario_as_run_reloads_from_the_results_folder(tmp_path):
    # A CSV table given relative to the scenario file.
    out = tmp_path / "out"
    assert cli.main(["run", "two_link_csv_table", "--controller", "idc",
                     "--duration", "0.05", "--settle-time", "0.02", "--out", str(out)]) == 0
    from rsdac_drake.study.scenarios import load_scenario, make_trajectory
    again = load_scenario(out / "scenario.yaml")
    original = load_scenario("two_link_csv_table")
    np.testing.assert_array_equal(make_trajectory(again, 2).eval(1.0)[0],
                                  make_trajectory(original, 2).eval(1.0)[0])


@pytest.mark.parametrize("model, expected", [
    ("arm3_nominl.urdf", r"'robot.nominal_model': model file not found: "
     r".*arm3_nominl.urdf .*holds: arm3_nominal.urdf"),
    ("package://rsdac_drake/two_link/two_link_tru.urdf",
     r"'robot.nominal_model': .*has no file 'two_link/two_link_tru.urdf'"),
    ("package://my_robots/arm.urdf", r"no package named 'my_robots'"),
])
def test_a_missing_model_is_a_one_line_error(tmp_path, capsys, model,
                                             expected):
    from user_arm import three_link_urdf
    three_link_urdf(tmp_path, "arm3_nominal.urdf")
    path = tmp_path / "bad.yaml"
    path.write_text(f"robot: {{nominal_model: {model}}}\n")
    assert cli.main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rsdac-drake: error: ") and "Traceback" not in err
    assert re.search(expected, err), err
    assert not (tmp_path / "o").exists()


def test_version_names_this_package_and_drake(capsys):
    import importlib.metadata
    import tomllib
    from pathlib import Path
    try:
        own = importlib.metadata.version("rsdac-drake")
    except importlib.metadata.PackageNotFoundError:  # a source tree
        pyproject = Path(cli.__file__).resolve().parents[2] / "pyproject.toml"
        own = tomllib.loads(pyproject.read_text(encoding="utf-8"))[
            "project"]["version"]
    drake = importlib.metadata.version("drake")
    with pytest.raises(SystemExit) as stop:
        cli.main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out == f"rsdac-drake {own} (drake {drake})\n"


def test_controller_help_says_it_takes_a_label_and_lists_the_kinds(capsys):
    from rsdac_drake.study.scenarios import CONTROLLER_KINDS
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    start = text.index("--controller LABEL run only")
    entry = text[start:text.index("--meshcat", start)]
    assert "label" in entry and "`name`" in entry and "`kind`" in entry
    assert entry.rstrip().endswith(
        "The kinds: " + ", ".join(CONTROLLER_KINDS))


def test_no_local_cluster_asks_for_a_dashboard_port():
    """Every LocalCluster the package, the tests and the scripts make puts
    its HTTP server on a free port of 127.0.0.1 ("127.0.0.1:0"):
    dashboard_address=None still binds it to 8787 (and warns that the port
    is in use when another cluster holds it). The tests and scripts use
    campaign.start_client's."""
    import ast
    from pathlib import Path
    root = Path(cli.__file__).resolve().parents[2]
    calls = []
    for folder in ("rsdac_drake", "tests", "scripts"):
        for path in sorted((root / folder).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for node in ast.walk(tree):
                if not isinstance(node, ast.Call):
                    continue
                func = node.func
                name = getattr(func, "attr", getattr(func, "id", None))
                if name != "LocalCluster":
                    continue
                given = {k.arg: k.value for k in node.keywords}
                value = given.get("dashboard_address")
                calls.append(path.name)
                assert isinstance(value, ast.Constant) and value.value == (
                    "127.0.0.1:0"), (f"{path.name}:{node.lineno}: "
                                     "LocalCluster without a free port")
    assert calls == ["campaign.py"], calls


def test_a_failing_certificate_and_plot_lose_no_results(scenario_file,
                                                        tmp_path,
                                                        monkeypatch, capsys):
    # After the simulations, a failure is recorded for what failed and
    # everything else is written; the exit code says something is missing.
    def failing_certificate(*args, **kwargs):
        raise RuntimeError("the quadratic program failed (test)")

    def failing_plot(*args, **kwargs):
        raise ValueError("no torques to draw (test)")

    monkeypatch.setattr(cli, "certify_run", failing_certificate)
    monkeypatch.setattr(cli, "plot_torques", failing_plot)
    out = tmp_path / "out"
    assert cli.main(["compare", str(scenario_file), "--out", str(out),
                     "--duration", "0.2", "--settle-time", "0.1"]) == 1
    captured = capsys.readouterr()
    assert "the quadratic program failed (test)" in captured.out
    metrics = json.loads((out / "metrics.json").read_text())
    assert list(metrics["controllers"]) == ["rdac", "idc", "sliding_mode"]
    rdac = metrics["controllers"]["rdac"]
    assert rdac["certificate"]["verdict"] == "not available"
    assert rdac["not_available"]["certificate"] == (
        "not available: RuntimeError: the quadratic program failed (test)")
    assert metrics["not_available"]["figure torques.png"] == (
        "not available: ValueError: no torques to draw (test)")
    for label, entry in metrics["controllers"].items():
        assert set(entry["metrics"]) == set(METRIC_KEYS)
        assert entry["metrics"]["rms_error"] is not None
        assert (out / "logs" / f"{label}.npz").exists()
    summary = (out / "summary.md").read_text()
    assert ("- rdac: certificate not available: RuntimeError: the quadratic "
            "program failed (test)") in summary
    assert ("- figure torques.png not available: ValueError: no torques to "
            "draw (test)") in summary
    assert not (out / "torques.png").exists()
    for png in ("tracking", "tracking_error", "error_norm", "adaptive_gains"):
        assert (out / f"{png}.png").read_bytes()[:8] == PNG_SIGNATURE
    assert "torques.png" not in (out / "rsdac_drake_results.json").read_text()


def test_a_failing_metric_is_recorded_for_its_controller(scenario_file,
                                                         tmp_path,
                                                         monkeypatch):
    from rsdac_drake.study import post_run
    real = post_run.all_metrics

    calls = []

    def failing_for_the_second_run(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:  # the second run, idc
            raise FloatingPointError("overflow (test)")
        return real(*args, **kwargs)
    monkeypatch.setattr(post_run, "all_metrics", failing_for_the_second_run)
    out = tmp_path / "out"
    assert cli.main(["compare", str(scenario_file), "--out", str(out),
                     "--duration", "0.2", "--settle-time", "0.1"]) == 1
    metrics = json.loads((out / "metrics.json").read_text())
    idc = metrics["controllers"]["idc"]
    assert idc["not_available"] == {
        "metrics": "not available: FloatingPointError: overflow (test)"}
    assert set(idc["metrics"]) == set(METRIC_KEYS)
    assert all(value is None for key, value in idc["metrics"].items()
               if key != "diverged")
    assert idc["metrics"]["diverged"] is False
    assert metrics["controllers"]["rdac"]["metrics"]["rms_error"] > 0.0
    assert metrics["controllers"]["rdac"]["certificate"]["verdict"] in (
        "holds", "fails")
    assert "- idc: metrics not available" in (out / "summary.md").read_text()
