"""Scenario files: the shipped library, strict loading, running."""

import textwrap

import numpy as np
import pytest

from rsdac_drake.scenarios import (CONTROLLER_KINDS, CsvTable, MinimumJerk,
                                   ScenarioError, Sinusoids, list_scenarios,
                                   load_scenario, make_trajectory,
                                   make_uncertainty, run_scenario,
                                   scenarios_path)

SHIPPED = [name for name, _ in list_scenarios()]

TINY = """\
description: "tiny test scenario"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
controllers:
  - {kind: rdac}
  - {kind: idc}
duration: 0.3
settle_time: 0.1
initial_error: [0.05, -0.05]
"""


def write(tmp_path, text, name="s.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def test_the_library_covers_what_users_need():
    assert len(SHIPPED) >= 8
    scenarios = {name: load_scenario(name) for name in SHIPPED}
    for name, scenario in scenarios.items():
        assert scenario.description, name
    robots = {s.robot.nominal_model for s in scenarios.values()}
    assert any("iiwa14" in url for url in robots)
    modes = {(s.gains.xi_alpha > 0, s.gains.xi_beta > 0)
             for s in scenarios.values()}
    assert modes >= {(False, False), (True, False), (True, True)}
    kinds = {type(s.trajectory) for s in scenarios.values()}
    assert kinds == {Sinusoids, MinimumJerk, CsvTable}
    # The discontinuous and decaying-ξ modes run sampled (issue: fixed cost).
    for s in scenarios.values():
        if s.gains.xi_alpha == 0.0 or s.gains.xi_beta > 0.0:
            rdac = [c for c in s.controllers if c.kind == "rdac"]
            assert rdac and all(c.sample_period > 0 for c in rdac)


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_builds(name):
    scenario = load_scenario(name)
    n = 7 if "iiwa14" in scenario.robot.nominal_model else 2
    trajectory = make_trajectory(scenario, n)
    q, v, a = trajectory.eval(0.5)
    assert q.shape == v.shape == a.shape == (n,)
    assert np.all(np.isfinite(np.concatenate([q, v, a])))
    assert make_uncertainty(scenario, n).num_input_ports() == 1
    assert all(c.kind in CONTROLLER_KINDS for c in scenario.controllers)
    assert (scenarios_path() / f"{name}.yaml").is_file()


@pytest.mark.parametrize("text, expected", [
    ("durration: 3\n", r"unknown key 'durration'.*valid keys: description"),
    ("robot: {mass: 3}\n", r"unknown key 'robot.mass'.*nominal_model"),
    ("robot: {mismatch: {scale: 2}}\n",
     r"unknown key 'robot.mismatch.scale'.*mass_scale"),
    ("controllers: [{kind: rdac, gain: 3}]\n",
     r"unknown key 'controllers\[0\].gain'.*sample_period"),
    ("trajectory: !Spiral {}\n", r"!Spiral.*!Sinusoids, !MinimumJerk, "
     r"!CsvTable"),
    ("trajectory: !MinimumJerk {points: []}\n",
     r"unknown key 'trajectory.points'.*waypoints"),
    ("duration: soon\n", r"duration|float"),
    ("seed: 1.5\n", r"seed"),
    ("duration: -1\n", r"'duration' must be > 0"),
    ("controllers: [{kind: magic}]\n",
     r"controllers\[0\].kind.*rdac, rdac_nominal, idc, pd_gravity, "
     r"sliding_mode"),
    ("controllers: [{kind: rdac}, {kind: rdac}]\n", r"unique name"),
    ("controllers: []\n", r"at least one controller"),
    ("gains: {mu: -1}\n", r"RdacParams.mu"),
    ("robot: {mismatch: {mass_scale: 0}}\n", r"Mismatch.mass_scale"),
    ("trajectory: !CsvTable {path: nowhere.csv}\n",
     r"trajectory.path.*missing file.*nowhere.csv"),
    ("- just a list\n", r"top level must be a mapping"),
])
def test_bad_scenarios_are_refused_with_the_reason(tmp_path, text, expected):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError, match=expected) as info:
        load_scenario(path)
    assert str(path) in str(info.value)


def test_missing_file_and_unknown_name():
    with pytest.raises(ScenarioError, match="not found: .*nope.yaml"):
        load_scenario("/tmp/definitely/nope.yaml")
    with pytest.raises(ScenarioError, match="shipped scenarios: .*iiwa14"):
        load_scenario("no_such_scenario")


def test_csv_path_is_relative_to_the_scenario_file(tmp_path):
    (tmp_path / "traj.csv").write_text("t,q1,q2\n0,0,0\n1,0.5,0.2\n2,0,0\n")
    path = write(tmp_path, "trajectory: !CsvTable {path: traj.csv}\n")
    trajectory = make_trajectory(load_scenario(path), 2)
    np.testing.assert_allclose(trajectory.eval(1.0)[0], [0.5, 0.2])


def test_run_scenario_runs_each_controller(tmp_path):
    scenario = load_scenario(write(tmp_path, TINY))
    logs = run_scenario(scenario)
    assert list(logs) == ["rdac", "idc"]
    for log in logs.values():
        assert log.t[-1] == pytest.approx(0.3)
        assert not log.diverged
    assert "adaptive_state" in logs["rdac"].diagnostics
    with pytest.raises(ScenarioError, match="its controllers: rdac, idc"):
        run_scenario(scenario, ["pd"])


def test_a_diverging_controller_does_not_stop_the_others(tmp_path):
    text = TINY.replace("duration: 0.3", "duration: 1.0").replace(
        "  - {kind: idc}",
        "  - {kind: idc, name: weak_idc, gains: {mu: 0.1, k_a: 0.1}}"
    ) + "error_cap: 0.1\n"
    logs = run_scenario(load_scenario(write(tmp_path, text)))
    assert logs["weak_idc"].diverged
    assert logs["weak_idc"].t[-1] < 1.0
    assert not logs["rdac"].diverged
    assert logs["rdac"].t[-1] == pytest.approx(1.0)


def test_every_key_is_documented():
    import dataclasses
    from pathlib import Path

    from rsdac_drake import scenarios
    from rsdac_drake.robots import Mismatch
    text = (Path(__file__).resolve().parents[1] / "docs" /
            "scenarios.md").read_text(encoding="utf-8")
    schemas = [scenarios.Scenario, scenarios.RobotConfig, Mismatch,
               scenarios.Sinusoids, scenarios.MinimumJerk, scenarios.CsvTable,
               scenarios.UncertaintyConfig, scenarios.Friction,
               scenarios.StepTorque, scenarios.SinusoidalTorque,
               scenarios.RandomTorque, scenarios.Noise, scenarios.Gains,
               scenarios.ControllerConfig]
    missing = [f"{schema.__name__}.{field.name}" for schema in schemas
               for field in dataclasses.fields(schema)
               if field.name not in text]
    assert not missing
    for name in SHIPPED:
        assert f"`{name}`" in text


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_runs_briefly(name):
    # Every controller of every shipped scenario, 0.2 s: no error, finite
    # logs, nothing diverged.
    scenario = load_scenario(name)
    scenario.duration = 0.2
    scenario.events = [e for e in scenario.events if e.at < 0.2]
    logs = run_scenario(scenario)
    assert list(logs) == [c.label for c in scenario.controllers]
    for label, log in logs.items():
        assert not log.diverged, (label, log.divergence_reason)
        assert log.t[-1] == pytest.approx(0.2)
        assert np.all(np.isfinite(log.q)) and np.all(np.isfinite(log.tau))
