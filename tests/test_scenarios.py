"""Scenario files: the shipped library, strict loading, running."""

import textwrap

import numpy as np
import pytest

from rsdac_drake.study.scenarios import (CONTROLLER_KINDS, CsvTable, MinimumJerk,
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
    # The discontinuous and decaying-ξ modes run sampled (a fixed cost per step).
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
    ("duration: -1\n", r"'duration' must be a finite number > 0; got -1"),
    ("controllers: [{kind: magic}]\n",
     r"controllers\[0\].kind.*rdac, rdac_nominal, idc, pd_gravity, "
     r"sliding_mode"),
    ("controllers: [{kind: rdac}, {kind: rdac}]\n", r"unique name"),
    ("controllers: []\n", r"at least one controller"),
    ("gains: {mu: -1}\n", r"'gains.mu' must be a finite number > 0; got -1"),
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

    from rsdac_drake.study import scenarios
    from rsdac_drake.sim.robots import Mismatch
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


# ---- one number where a per-joint list is accepted; typed errors ----------
SCALARS = """\
trajectory: !Sinusoids {q0: 0.3, amplitude: 0.5, frequency: 0.25, phase: 0}
uncertainty:
  friction: {viscous: 0.4, coulomb: 1.5}
  steps: [{time: 1, torque: 2}]
  sinusoids: [{amplitude: 1, frequency: 0.5, phase: 0.1, offset: 0.2}]
  random: {std: 0.5}
gains: {a_hat0: 0.5, b_hat0: 0.25}
controllers: [{kind: sliding_mode, sliding_bound: 30}]
initial_error: 0.05
"""

LISTS = """\
trajectory: !Sinusoids {q0: [0.3, 0.3], amplitude: [0.5, 0.5],
                        frequency: [0.25, 0.25], phase: [0, 0]}
uncertainty:
  friction: {viscous: [0.4, 0.4], coulomb: [1.5, 1.5]}
  steps: [{time: 1, torque: [2, 2]}]
  sinusoids: [{amplitude: [1, 1], frequency: [0.5, 0.5], phase: [0.1, 0.1],
               offset: [0.2, 0.2]}]
  random: {std: [0.5, 0.5]}
gains: {a_hat0: [0.5, 0.5, 0.5], b_hat0: [0.25, 0.25, 0.25]}
controllers: [{kind: sliding_mode, sliding_bound: [30]}]
initial_error: [0.05, 0.05]
"""


def test_a_scalar_means_the_same_value_for_every_joint(tmp_path):
    scalar = load_scenario(write(tmp_path, SCALARS, "a.yaml"))
    listed = load_scenario(write(tmp_path, LISTS, "b.yaml"))
    for t in (0.0, 0.7, 1.3):
        for x, y in zip(make_trajectory(scalar, 2).eval(t),
                        make_trajectory(listed, 2).eval(t)):
            np.testing.assert_array_equal(x, y)
    torques = []
    for scenario in (scalar, listed):
        block = make_uncertainty(scenario, 2)
        context = block.CreateDefaultContext()
        context.SetTime(1.3)
        block.get_input_port(0).FixValue(context, [0.1, -0.2, 0.7, -0.4])
        torques.append(block.get_output_port(0).Eval(context))
    np.testing.assert_allclose(torques[0], torques[1], rtol=0, atol=1e-15)
    assert np.all(np.abs(torques[0]) > 0.1)
    params = scalar.gains.to_params()
    np.testing.assert_array_equal(params.a_hat0, [0.5, 0.5, 0.5])
    np.testing.assert_array_equal(params.b_hat0, [0.25, 0.25, 0.25])
    assert params == listed.gains.to_params()
    assert scalar.uncertainty.friction.viscous == [0.4]
    assert scalar.uncertainty.steps[0].torque == [2.0]
    assert scalar.controllers[0].sliding_bound == [30.0]
    assert scalar.initial_error == [0.05]


@pytest.mark.parametrize("text, expected", [
    ("duration: long\n", r"'duration' must be a number; got 'long' \(str\)"),
    ("seed: 1.5\n", r"'seed' must be an integer; got 1.5"),
    ("description: 3\n", r"'description' must be a string; got 3 \(int\)"),
    ("uncertainty: {torque_limits: 3}\n",
     r"'uncertainty.torque_limits' must be true or false; got 3"),
    ("uncertainty: {friction: {viscous: lots}}\n",
     r"'uncertainty.friction.viscous' must be a number or a list of "
     r"numbers; got 'lots'"),
    ("uncertainty: {steps: [{time: 1, torque: [1, x]}]}\n",
     r"'uncertainty.steps\[0\].torque' must be a number or a list"),
    ("uncertainty: {steps: {time: 1, torque: 2}}\n",
     r"'uncertainty.steps' must be a list of mappings"),
    ("robot: 3\n", r"'robot' must be a mapping of keys \(RobotConfig\)"),
    ("robot: {time_step: x}\n", r"'robot.time_step' must be a number"),
    ("simulator: {accuracy: high}\n",
     r"'simulator.accuracy' must be a number; got 'high'"),
    ("simulator: {integrator: rk3}\n",
     r"unknown key 'simulator.integrator' \(SimulatorConfig\).*"
     r"integration_scheme"),
    ("trajectory: !MinimumJerk {waypoints: [[0, a]], durations: 1}\n",
     r"'trajectory.waypoints\[0\]' must be a number or a list"),
    ("controllers: [{kind: rdac, sample_period: [1]}]\n",
     r"'controllers\[0\].sample_period' must be a number; got \[1\]"),
    ("gains: {p: two}\n", r"'gains.p' must be an integer"),
])
def test_a_wrong_type_names_the_key_and_the_expected_type(tmp_path, text,
                                                           expected):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError, match=expected) as info:
        load_scenario(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("text, expected", [
    ("trajectory: !Sinusoids {q0: [1, 2, 3]}\n",
     r"'trajectory.q0' needs 1 value \(for every joint\) or 2 \(one per "
     r"joint of the robot\); got 3"),
    ("uncertainty: {steps: [{time: 1, torque: 1}, {time: 2, torque: "
     "[1, 2, 3]}]}\n", r"'uncertainty.steps\[1\].torque' needs 1 value"),
    ("uncertainty: {friction: {coulomb: [1, 2, 3]}}\n",
     r"'uncertainty.friction.coulomb' needs"),
    ("initial_error: [0.1, 0.1, 0.1]\n", r"'initial_error' needs"),
    ("trajectory: !MinimumJerk {waypoints: [[0, 0], [1, 1, 1]], "
     "durations: [1]}\n",
     r"'trajectory.waypoints\[1\]' has 3 positions; the robot has 2"),
    ("robot: {true_model: package://rsdac_drake/iiwa14/iiwa14_true.urdf}\n",
     r"'robot.true_model' .* has 7 joints, 'robot.nominal_model' .* 2"),
])
def test_a_wrong_joint_count_names_the_file_and_the_key(tmp_path, text,
                                                        expected):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError, match=expected) as info:
        load_scenario(path)
    assert str(path) in str(info.value)


def test_models_by_relative_path_file_url_and_package_url(tmp_path,
                                                          monkeypatch):
    from user_arm import three_link_urdf
    (tmp_path / "robots").mkdir()
    three_link_urdf(tmp_path / "robots", "nominal.urdf")
    true = three_link_urdf(tmp_path / "robots", "true.urdf", scale=1.3)
    scenario_path = write(tmp_path, f"""\
        robot: {{nominal_model: robots/nominal.urdf,
                 true_model: "file://{true}"}}
        trajectory: !Sinusoids {{q0: 0.2, amplitude: 0.3, frequency: 0.3}}
        """)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # relative to the file, not the cwd
    scenario = load_scenario(scenario_path)
    assert scenario.robot.nominal_model == str(
        tmp_path / "robots" / "nominal.urdf")
    assert make_trajectory(scenario, 3).num_joints == 3
    with pytest.raises(ScenarioError,
                       match=r"'robot.nominal_model': model file not found: "
                       r".*robots/nominl.urdf \(given as 'robots/nominl.urdf'"
                       r"\); .*robots holds: nominal.urdf, true.urdf"):
        load_scenario(write(tmp_path, "robot: {nominal_model: "
                            "robots/nominl.urdf}\n", "bad.yaml"))
    with pytest.raises(ScenarioError, match=r"'robot.true_model': package://"
                       r"rsdac_drake/two_link/two_link_tru.urdf: .*holds: "
                       r"two_link_nominal.urdf, two_link_true.urdf"):
        load_scenario(write(tmp_path, "robot: {true_model: package://"
                            "rsdac_drake/two_link/two_link_tru.urdf}\n",
                            "bad2.yaml"))


def test_an_exponent_without_a_dot_is_a_number(tmp_path):
    # YAML 1.1 reads 1e-5 as a string; users write it, and Drake reads it
    # as a number, so the scenario loader must too.
    dotted = load_scenario(write(tmp_path, TINY + "simulator: {accuracy: 1.0e-5}\n"
                                 "log_period: 2.0e-3\n", "a.yaml"))
    plain = load_scenario(write(tmp_path, TINY + "simulator: {accuracy: 1e-5}\n"
                                "log_period: 2e-3\n", "b.yaml"))
    assert plain.simulator.accuracy == dotted.simulator.accuracy == 1e-5
    assert plain.log_period == dotted.log_period == 2e-3
