"""integration_scheme: auto (rsdac_drake.sim.integrator_choice): the scheme
chosen from the loop's stiffness, on a stiff unseen arm (tests/stiff_arm.py)
and on the demo set-ups; named schemes used as named; the choice reported."""

import json
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LinearSystem

from rsdac_drake.study import campaign as cp
from rsdac_drake.study import cli
from rsdac_drake.study.campaign_worker import run_task
from rsdac_drake.sim.closed_loop import (default_simulator_config,
                                     make_controller, simulate_closed_loop)
from rsdac_drake.study.demo import iiwa_params, iiwa_setup, two_link_setup
from rsdac_drake.sim import integrator_choice
from rsdac_drake.sim.integrator_choice import (AUTO, LOOP_RATE_LIMIT,
                                           ROBUST_RATE_LIMIT, NewtonStepLimit,
                                           choose, design_note, loop_rate,
                                           predicted_rate)
from rsdac_drake.control.params import RdacParams
from rsdac_drake.sim.robots import load_plant
from rsdac_drake.study.scenarios import ScenarioError, load_scenario
from rsdac_drake.sim.uncertainty import UnstructuredUncertainty
from rsdac_drake.baselines.classical import (PdGravityController,
                                             SlidingModeController,
                                             matched_pd_gains)
from rsdac_drake.control.dynamics import ManipulatorDynamics
from stiff_arm import (stiff_arm_trajectory, write_feather_arm,
                       write_stiff_arm)


@pytest.fixture(scope="module")
def stiff_arm(tmp_path_factory):
    return write_stiff_arm(tmp_path_factory.mktemp("stiff4"))


def _run_stiff(arm, kind="rdac", duration=0.2, config=None):
    nominal_url, true_url = arm
    trajectory = stiff_arm_trajectory()
    controller = make_controller(kind, load_plant(nominal_url),
                                 RdacParams(), q_ref=trajectory.eval(0)[0])
    return simulate_closed_loop(
        true_url, controller, trajectory, duration=duration,
        uncertainty=UnstructuredUncertainty(4, viscous=0.5, coulomb=1.0),
        initial_error=np.full(4, 0.02), simulator_config=config)


def _run_demo(setup, params, kind, duration, config=None):
    controller = make_controller(kind, load_plant(setup.robot.nominal_url),
                                 params, q_ref=setup.trajectory.eval(0)[0])
    return simulate_closed_loop(
        setup.robot.true_url, controller, setup.trajectory,
        duration=duration, uncertainty=setup.make_uncertainty(),
        initial_error=setup.initial_error, simulator_config=config)


def test_auto_is_the_default():
    assert default_simulator_config().integration_scheme == AUTO


def test_loop_rate_is_the_fastest_eigenvalue_of_a_linear_system():
    # ẋ = A x with eigenvalues -3 and -2000 ± 500 i: |λ|max = 2061.55.
    a = np.array([[-3.0, 0.0, 0.0], [0.0, -2000.0, 500.0],
                  [0.0, -500.0, -2000.0]])
    builder = DiagramBuilder()
    system = builder.AddSystem(LinearSystem(a, np.zeros((3, 1)), np.eye(3),
                                            np.zeros((3, 1))))
    zero = builder.AddSystem(ConstantVectorSource([0.0]))
    builder.Connect(zero.get_output_port(), system.get_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    context.SetContinuousState([0.3, -0.2, 0.1])
    assert loop_rate(diagram, context) == pytest.approx(
        math.hypot(2000.0, 500.0), rel=1e-6)
    # The context is not changed.
    np.testing.assert_array_equal(
        context.get_continuous_state_vector().CopyToVector(),
        [0.3, -0.2, 0.1])


def test_the_rule_at_its_limits():
    config = default_simulator_config()
    assert choose(config, 0.9 * LOOP_RATE_LIMIT).scheme == "runge_kutta3"
    assert choose(config, 1.1 * LOOP_RATE_LIMIT).scheme == "radau3"
    assert choose(config, 100.0, 0.9 * ROBUST_RATE_LIMIT).scheme == \
        "runge_kutta3"
    assert choose(config, 100.0, 1.1 * ROBUST_RATE_LIMIT).scheme == "radau3"
    # The discontinuous law (ξ = 0): implicit schemes are slower there.
    choice = choose(config, 100.0, math.inf)
    assert choice.scheme == "runge_kutta3" and "ξ = 0" in choice.reason


def test_auto_runs_radau3_on_the_stiff_arm_and_agrees_with_an_accurate_run(
        stiff_arm):
    auto = _run_stiff(stiff_arm)
    assert auto.integrator.scheme == "radau3"
    assert auto.integrator.requested == AUTO
    assert "stiff" in auto.integrator.reason
    # Drake's own counts say an implicit scheme ran.
    assert auto.integrator.statistics["num_newton_raphson_iterations"] > 0
    reference = _run_stiff(stiff_arm, config=SimulatorConfig(
        integration_scheme="runge_kutta3", accuracy=1e-7,
        max_step_size=0.01))
    assert reference.integrator.scheme == "runge_kutta3"
    np.testing.assert_allclose(auto.t, reference.t)
    # Accuracy 1e-4 against 1e-7: the tracking error agrees to a few
    # 1e-4 of its size, the joint angles to 1e-5 rad.
    e_auto = np.linalg.norm(auto.e, axis=1)
    e_ref = np.linalg.norm(reference.e, axis=1)
    assert np.max(np.abs(e_auto - e_ref)) < 1e-3 * np.max(e_ref)
    assert np.max(np.abs(auto.q - reference.q)) < 1e-5
    # RK3 is held to its stability limit here: many more steps.
    assert reference.num_steps > 20 * auto.num_steps


@pytest.mark.parametrize("name", ["two_link", "iiwa"])
def test_auto_runs_rk3_on_the_demos_with_the_same_numbers(name):
    setup, params = ((two_link_setup(), RdacParams()) if name == "two_link"
                     else (iiwa_setup(), iiwa_params()))
    for kind in ("rdac", "idc"):
        auto = _run_demo(setup, params, kind, 0.1)
        assert auto.integrator.scheme == "runge_kutta3", auto.integrator
        assert auto.integrator.reason.startswith("auto: not stiff")
        named = _run_demo(setup, params, kind, 0.1, SimulatorConfig(
            integration_scheme="runge_kutta3", accuracy=1e-4,
            max_step_size=0.01))
        assert named.integrator.reason == \
            "named in the simulator configuration"
        assert auto.num_steps == named.num_steps
        np.testing.assert_array_equal(auto.q, named.q)
        np.testing.assert_array_equal(auto.tau, named.tau)


def test_a_named_scheme_is_used_as_named(stiff_arm):
    # Explicit on the stiff arm: RK3 as asked (no Newton iterations).
    rk3 = _run_stiff(stiff_arm, duration=0.01, config=SimulatorConfig(
        integration_scheme="runge_kutta3", accuracy=1e-4,
        max_step_size=0.01))
    assert rk3.integrator.scheme == rk3.integrator.requested == \
        "runge_kutta3"
    assert "num_newton_raphson_iterations" not in rk3.integrator.statistics
    # Implicit on the two-link demo, where auto would take RK3.
    euler = _run_demo(two_link_setup(), RdacParams(), "rdac", 0.05,
                      SimulatorConfig(integration_scheme="implicit_euler",
                                      accuracy=1e-4, max_step_size=0.01))
    assert euler.integrator.scheme == "implicit_euler"
    assert euler.integrator.statistics["num_newton_raphson_iterations"] > 0


def test_the_stiffness_warning_says_what_auto_does():
    assert "integrates this loop with radau3" in design_note(
        2 * ROBUST_RATE_LIMIT)
    assert "keeps runge_kutta3" in design_note(math.inf)
    kept = design_note(0.5 * ROBUST_RATE_LIMIT)
    assert "keeps runge_kutta3" in kept and "integration_scheme: radau3" in \
        kept
    assert "runs radau3 (implicit) where the closed loop's own fastest " \
        "rate exceeds 5e+03" in design_note(1e5, pd_part=True)


@pytest.mark.parametrize("params", [RdacParams(xi_alpha=0.0),
                                    RdacParams(xi_beta=2.0)],
                         ids=["alpha0", "beta"])
def test_the_discontinuous_law_and_its_limit_stay_on_rk3(params):
    log = _run_demo(two_link_setup(), params, "rdac", 0.02)
    assert log.integrator.scheme == "runge_kutta3"
    assert "ξ = 0 or ξ → 0" in log.integrator.reason
    assert log.integrator.predicted_rate == math.inf


def _stiff_scenario(folder, arm, extra=""):
    nominal_url, true_url = arm
    path = folder / "stiff.yaml"
    path.write_text(f"""\
description: "the stiff arm"
robot:
  nominal_model: {nominal_url.removeprefix("file://")}
  true_model: {true_url.removeprefix("file://")}
trajectory: !Sinusoids
  q0: [0.2, 0.4, -0.3, 0.2]
  amplitude: [0.4, 0.4, 0.5, 0.6]
  frequency: [0.25, 0.3, 0.4, 0.5]
uncertainty:
  friction: {{viscous: [0.5], coulomb: [1.0]}}
controllers:
  - {{kind: rdac}}
  - {{kind: idc}}
duration: 0.05
settle_time: 0.02
initial_error: [0.02]
{extra}""", encoding="utf-8")
    return path


def test_metrics_summary_and_cli_report_the_scheme(stiff_arm, tmp_path,
                                                   capsys):
    path = _stiff_scenario(tmp_path, stiff_arm)
    out = tmp_path / "out"
    assert cli.main(["compare", str(path), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    metrics = json.loads((out / "metrics.json").read_text())
    rdac = metrics["controllers"]["rdac"]["integrator"]
    idc = metrics["controllers"]["idc"]["integrator"]
    assert (rdac["scheme"], rdac["requested"]) == ("radau3", "auto")
    assert rdac["predicted_rate"] > ROBUST_RATE_LIMIT
    assert rdac["statistics"]["num_newton_raphson_iterations"] > 0
    assert idc["scheme"] == "runge_kutta3"
    assert idc["predicted_rate"] is None and idc["loop_rate"] > 0
    summary = (out / "summary.md").read_text()
    for label, choice in (("rdac", rdac), ("idc", idc)):
        line = f"{label}: integrator {choice['scheme']} ({choice['reason']})"
        assert f"- {line}" in summary
        assert line in captured.out
    # The stiffness warning says what auto did about it.
    assert "integration_scheme auto integrates this loop with radau3" in \
        captured.err


def test_a_named_scheme_in_a_scenario_and_a_bad_one(stiff_arm, tmp_path,
                                                    capsys):
    path = _stiff_scenario(
        tmp_path, stiff_arm,
        "simulator: {integration_scheme: runge_kutta3, accuracy: 1e-4, "
        "max_step_size: 0.01}\n")
    assert load_scenario(path).simulator.integration_scheme == "runge_kutta3"
    path = _stiff_scenario(tmp_path, stiff_arm,
                           "simulator: {integration_scheme: rk3}\n")
    with pytest.raises(ScenarioError, match=(
            r"stiff.yaml: 'simulator.integration_scheme' must be one of "
            r"auto, .*runge_kutta3.*; got 'rk3'")):
        load_scenario(path)
    out = tmp_path / "out"
    assert cli.main(["run", str(path), "--out", str(out)]) == 2
    assert not out.exists()
    assert "rsdac-drake: error:" in capsys.readouterr().err


class _FakeIntegrator:
    """The three IntegratorBase calls NewtonStepLimit makes."""

    def __init__(self, maximum):
        self.maximum, self.failures = maximum, 0

    def get_maximum_step_size(self):
        return self.maximum

    def set_maximum_step_size(self, h):
        self.maximum = h

    def get_num_substep_failures(self):
        return self.failures


class _At:
    def __init__(self, t):
        self.t = t

    def get_time(self):
        return self.t


def test_the_newton_step_limit_holds_the_step_that_converged():
    integrator = _FakeIntegrator(0.01)
    limit = NewtonStepLimit(integrator, 0.0, growth=1.25)
    limit(_At(0.01))  # no failure at the configured maximum: unchanged
    assert integrator.maximum == 0.01
    integrator.failures = 1  # the next step failed, converged at 0.004
    limit(_At(0.014))
    assert integrator.maximum == pytest.approx(0.004)
    limit(_At(0.018))  # then it grows 25 % per step
    assert integrator.maximum == pytest.approx(0.005)
    limit(_At(0.023))
    assert integrator.maximum == pytest.approx(0.00625)
    integrator.failures = 0  # a new segment restarts the counts: no failure
    for t in (0.03, 0.04, 0.05, 0.06):
        limit(_At(t))
    # 0.00625 × 1.25 × 1.25 = 0.0098, then the configured maximum, never more
    assert integrator.maximum == 0.01
    assert limit.holds == 1


def test_the_newton_step_limit_spares_the_failed_iterations_on_the_stiff_arm(
        stiff_arm, monkeypatch):
    # Radau3 on the stiff arm, 0.6 s: Drake's error control grows the step
    # straight back to where its Newton iterations failed (30 failures in
    # 137 steps without the limit, measured), each a fresh Jacobian and a
    # halved step.
    config = SimulatorConfig(integration_scheme="radau3", accuracy=1e-4,
                             max_step_size=0.01)
    limited = _run_stiff(stiff_arm, duration=0.6, config=config)
    monkeypatch.setattr(integrator_choice, "IMPLICIT_SCHEMES", ())
    plain = _run_stiff(stiff_arm, duration=0.6, config=config)
    counts = [log.integrator.statistics for log in (limited, plain)]
    assert counts[1]["num_substep_failures"] > 0.1 * plain.num_steps
    assert counts[0]["num_substep_failures"] < 0.05 * limited.num_steps
    assert counts[0]["num_derivative_evaluations"] < \
        0.75 * counts[1]["num_derivative_evaluations"]
    # The same solution within the accuracy.
    np.testing.assert_allclose(limited.t, plain.t)
    assert np.max(np.abs(limited.q - plain.q)) < 1e-5
    e_limited = np.linalg.norm(limited.e, axis=1)
    e_plain = np.linalg.norm(plain.e, axis=1)
    assert np.max(np.abs(e_limited - e_plain)) < 1e-3 * np.max(e_plain)


@pytest.fixture(scope="module")
def feather_arm(tmp_path_factory):
    return write_feather_arm(tmp_path_factory.mktemp("feather4"))


def _baseline(kind, nominal, q0):
    params = RdacParams()
    if kind == "pd_gravity":
        return PdGravityController(nominal,
                                   *matched_pd_gains(nominal, params, q0))
    if kind == "sliding_mode":
        return SlidingModeController(nominal, params, [5.0, 20.0],
                                     boundary_layer=0.1)
    return make_controller(kind, nominal, params, q_ref=q0)


@pytest.mark.parametrize("kind, duration", [
    ("idc", 0.1), ("pd_gravity", 0.05), ("sliding_mode", 0.02),
    ("slotine_li", 0.01)])
def test_every_baseline_gets_the_implicit_scheme_on_a_featherweight_wrist(
        feather_arm, kind, duration):
    # The wrist's 7.5e-4 kg m² about its joint and a true arm 10 % heavier:
    # every baseline's gain on the wrist (matched to RDAC's k_a = 20, so
    # about k_a / m = 27,000 1/s; IDC's k_d on the nominal inertia) is a
    # mode RK3 can follow only with steps under 0.1 ms.
    nominal_url, true_url = feather_arm
    trajectory = stiff_arm_trajectory()
    nominal = load_plant(nominal_url)
    q0 = trajectory.eval(0.0)[0]
    wrist = ManipulatorDynamics(nominal).mass_matrix(q0)[3, 3]
    assert 20.0 / wrist > 5 * LOOP_RATE_LIMIT

    def run(config):
        return simulate_closed_loop(
            true_url, _baseline(kind, nominal, q0), trajectory,
            duration=duration,
            uncertainty=UnstructuredUncertainty(4, viscous=0.5),
            initial_error=np.full(4, 0.02), simulator_config=config)

    auto = run(None)
    assert auto.integrator.scheme == "radau3", auto.integrator
    assert auto.integrator.reason.startswith(
        "auto: stiff, the loop's fastest rate")
    assert auto.integrator.loop_rate > LOOP_RATE_LIMIT
    reference = run(SimulatorConfig(integration_scheme="runge_kutta3",
                                    accuracy=1e-7, max_step_size=0.01))
    np.testing.assert_allclose(auto.t, reference.t)
    e_auto = np.linalg.norm(auto.e, axis=1)
    e_ref = np.linalg.norm(reference.e, axis=1)
    assert np.max(np.abs(e_auto - e_ref)) < 1e-3 * np.max(e_ref)
    assert np.max(np.abs(auto.q - reference.q)) < 1e-5
    # RK3 is held to its stability limit: h |λ| ≤ 2.51.
    assert reference.num_steps > 10 * auto.num_steps


def test_the_discontinuous_sliding_mode_law_stays_on_rk3(feather_arm):
    # ε = 0: as RDAC's ξ = 0, a discontinuous right-hand side on which an
    # implicit scheme's Newton iterations fail (on this arm Radau3 stops,
    # its step under Drake's minimum, within 0.1 s).
    nominal_url, true_url = feather_arm
    trajectory = stiff_arm_trajectory()
    nominal = load_plant(nominal_url)
    controller = SlidingModeController(nominal, RdacParams(), [5.0, 20.0])
    assert predicted_rate(controller, trajectory, 1.0) == math.inf
    log = simulate_closed_loop(true_url, controller, trajectory,
                               duration=1e-4, initial_error=np.full(4, 0.02))
    assert log.integrator.scheme == "runge_kutta3"
    assert "sliding-mode law with ε = 0" in log.integrator.reason
    # With a boundary layer the loop's own rates decide.
    layered = SlidingModeController(nominal, RdacParams(), [5.0, 20.0],
                                    boundary_layer=0.1)
    assert math.isnan(predicted_rate(layered, trajectory, 1.0))


def test_a_campaign_draw_reports_the_scheme_it_ran(stiff_arm, tmp_path):
    # The campaign table's integrator column, per draw and controller: the
    # draw's own robot decides (a heavier arm is still stiff here).
    _stiff_scenario(tmp_path, stiff_arm)
    path = tmp_path / "box.yaml"
    path.write_text("""\
scenario: stiff.yaml
draws: 2
seed: 3
dimensions:
  - {name: robot.mismatch.mass_scale, range: [0.9, 1.1]}
certify: false
""", encoding="utf-8")
    campaign, scenario = cp.load_campaign(path)
    rows = {(task["draw"], task["controller"]): run_task(task)
            for task in cp.make_tasks(campaign, scenario,
                                      cp.draw_values(campaign))}
    assert {key: row["integrator"] for key, row in rows.items()} == {
        (0, "rdac"): "radau3", (0, "idc"): "runge_kutta3",
        (1, "rdac"): "radau3", (1, "idc"): "runge_kutta3"}
    assert all(row["status"] == "ok" for row in rows.values())
