"""A campaign draw is scored exactly as ``run`` and ``compare`` score a run
(rsdac_drake.study.post_run.score_run): the same scenario through
``compare`` and as a one-draw campaign with the same values gives the same
metrics and the same status, on the four-joint arm of tests/arm4.py."""

import pytest

from arm4 import write_arm4, write_arm4_scenario
from rsdac_drake.analysis.metrics import METRIC_KEYS
from rsdac_drake.study import campaign as cp
from rsdac_drake.control.plant_facts import effort_limits_of
from rsdac_drake.sim.robots import load_true_plant
from rsdac_drake.study.cli import collect_metrics
from rsdac_drake.study.scenarios import (load_scenario, model_location,
                                         run_scenario)
from rsdac_drake.study.campaign_worker import run_task

CONTROLLERS = "controllers: [{kind: rdac, name: rdac_500hz, sample_period: 0.002}, {kind: idc}]"


def _scenario(folder, duration, extra):
    write_arm4(folder)
    path = write_arm4_scenario(folder, duration=duration, extra=extra)
    text = path.read_text(encoding="utf-8").replace(
        "controllers: [{kind: rdac}, {kind: idc}]", CONTROLLERS)
    path.write_text(text, encoding="utf-8")
    return path


def _one_draw_campaign(folder, scenario, name, value):
    path = folder / "one.yaml"
    path.write_text(f"""\
scenario: {scenario.name}
draws: 1
dimensions:
  - {{name: {name}, choices: [{value}]}}
controllers: [rdac_500hz, idc]
""", encoding="utf-8")
    campaign, base = cp.load_campaign(path)
    tasks = cp.make_tasks(campaign, base, cp.draw_values(campaign))
    return {t["controller"]: run_task(t) for t in tasks}


def _compare(path):
    """The controllers' metrics.json entries as ``compare`` scores them
    (run_scenario, then collect_metrics against the true robot's limits),
    without its plots."""
    scenario = load_scenario(path)
    logs = run_scenario(scenario, warn=lambda message: None)
    true_plant, _ = load_true_plant(model_location(scenario, "true_model"),
                                    scenario.robot.mismatch)
    metrics = collect_metrics("arm4", scenario, logs, {},
                              effort_limits_of(true_plant))
    return metrics["controllers"]


def _same(row, entry):
    for key in METRIC_KEYS:
        expected = entry["metrics"][key]
        got = row[key]
        if key == "diverged":
            assert got is expected, key
        elif expected is None:  # "n/a" in metrics.json, NaN in the table
            assert got != got, (key, got)
        else:
            assert got == pytest.approx(expected, rel=1e-9, abs=1e-12), key


def test_a_saturating_sampled_draw_is_scored_as_compare_scores_it(tmp_path):
    # A 1 kg tool and 0.1 rad of initial error on limits of 60/60/30/10 N m:
    # the torque saturates; the sampled RDAC's torque metrics come from its
    # holds and saturation from the limits.
    scenario = _scenario(tmp_path, 0.3, "uncertainty: {torque_limits: true}\n"
                         "initial_error: [0.1, -0.1, 0.1, 0.2]\n")
    compare = _compare(scenario)
    rows = _one_draw_campaign(tmp_path, scenario, "robot.time_step", 0.0)
    rdac = compare["rdac_500hz"]
    assert compare["rdac_500hz"]["torque_metrics"]["from"] == "holds"
    assert rdac["metrics"]["saturation_fraction"] > 0.0
    for label, entry in compare.items():
        _same(rows[label], entry)
        status = rows[label]["status"]
        assert {"ok": "finished"}.get(status, status) == entry["status"]


def test_a_draw_stopped_before_settle_time_has_no_settled_metrics(tmp_path):
    # error_cap 0.05 against an initial error of 0.2 on the wrist: every run
    # diverges at once, long before settle_time (0.15 s).
    scenario = _scenario(tmp_path, 0.3, "initial_error: [0, 0, 0, 0.04]\n"
                         "error_cap: 0.05\n")
    compare = _compare(scenario)
    rows = _one_draw_campaign(tmp_path, scenario, "error_cap", 0.05)
    for label, entry in compare.items():
        assert entry["status"] == "diverged"
        assert entry["stopped_at"] < 0.15
        assert entry["metrics"]["rms_error"] is None
        assert rows[label]["status"] == "diverged"
        _same(rows[label], entry)
        # The sample that crossed the cap is in both (max ‖e‖ > cap).
        assert rows[label]["max_error_whole_run"] > 0.05
