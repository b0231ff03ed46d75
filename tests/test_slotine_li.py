"""SlotineLiController: the law at one context against the project's
manipulator torque, the closed loop on a mismatched two-link arm (tracking
error to zero, the Lyapunov function not increasing with the true M),
drift protection with and without it, and bad inputs."""

import numpy as np
import pytest
from pydrake.systems.analysis import SimulatorConfig

from rsdac_drake.sim.closed_loop import make_controller, simulate_closed_loop
from rsdac_drake.control.dynamics import ManipulatorDynamics
from rsdac_drake.control.params import RdacParams
from rsdac_drake.sim.robots import Mismatch, get_robot, load_true_plant
from rsdac_drake.baselines.slotine_li import (DesiredRegressorTable,
                                    SlotineLiController, SlotineLiGains)
from rsdac_drake.sim.trajectories import SinusoidalTrajectory
from rsdac_drake.sim.uncertainty import (StepDisturbance,
                                     UnstructuredUncertainty)

NOMINAL_URL = get_robot("two_link").nominal_url
# Purely parametric mismatch: 30 % heavier links, a 1 kg tip payload, no
# damping (the nominal URDF has none), so T_u = 0 makes the model exact.
MISMATCH = Mismatch(mass_scale=1.3, payload_mass=1.0,
                    payload_offset=[1.0, 0.0, 0.0])
# Two incommensurate frequencies: persistently exciting for the arm.
TRAJECTORY = SinusoidalTrajectory(q0=[0.3, 0.5], amplitude=[0.6, 0.8],
                                  frequency=[0.45, 0.65])


def fixed_context(controller, x, x_d, a_d, theta_hat=None):
    context = controller.CreateDefaultContext()
    controller.get_input_port_estimated_state().FixValue(context, x)
    controller.get_input_port_desired_state().FixValue(context, x_d)
    controller.get_input_port_desired_acceleration().FixValue(context, a_d)
    if theta_hat is not None:
        controller.set_parameter_estimates(context, theta_hat)
    return context


def test_law_at_theta0_is_the_nominal_computed_torque(iiwa):
    gains = SlotineLiGains(mu=[4.0, 5, 6, 7, 8, 9, 10], k_d=30.0, gamma=2.0)
    controller = SlotineLiController(iiwa, gains)
    rng = np.random.default_rng(0)
    q, v, q_d, v_d, a_d = (rng.uniform(-1, 1, 7) for _ in range(5))
    context = fixed_context(controller, np.r_[q, v], np.r_[q_d, v_d], a_d)
    mu = np.array(gains.mu)
    e, e_dot = q - q_d, v - v_d
    e_s = e_dot + mu * e
    expected = ManipulatorDynamics(iiwa).manipulator_torque(
        q, v, v_d - mu * e, a_d - mu * e_dot) - 30.0 * e_s
    T = controller.get_output_port_generalized_force().Eval(context)
    np.testing.assert_allclose(T, expected, atol=1e-9)
    np.testing.assert_allclose(
        controller.GetOutputPort("sliding_variable").Eval(context), e_s)
    # dθ̂/dt = −Γ Yᵀ e_s, Γ = diag(γ s²).
    Y = controller.regressor.calc(q, v, a_d - mu * e_dot, v_d - mu * e)
    rate = controller.EvalTimeDerivatives(context).CopyToVector()
    np.testing.assert_allclose(rate, -controller.gamma * (Y.T @ e_s),
                               atol=1e-9)


def test_desired_compensation_evaluates_on_the_desired_trajectory(two_link):
    controller = SlotineLiController(two_link, SlotineLiGains(
        mu=3.0, k_d=7.0), desired_compensation=True)
    q, v, q_d, v_d, a_d = (np.array(x) for x in (
        [0.1, -0.3], [0.5, 0.2], [0.4, 0.2], [-0.3, 0.8], [1.0, -2.0]))
    context = fixed_context(controller, np.r_[q, v], np.r_[q_d, v_d], a_d)
    e_s = v - v_d + 3.0 * (q - q_d)
    expected = ManipulatorDynamics(two_link).manipulator_torque(
        q_d, v_d, v_d, a_d) - 7.0 * e_s
    np.testing.assert_allclose(
        controller.get_output_port_generalized_force().Eval(context),
        expected, atol=1e-9)
    # The tabulated regressor gives the same torque at a knot (t = 0) ...
    trajectory = SinusoidalTrajectory([0.4, 0.2], [0.3, 0.1], [0.5, 0.3])
    table = DesiredRegressorTable.from_trajectory(
        two_link, trajectory, np.linspace(0.0, 1.0, 11))
    tabulated = SlotineLiController(two_link, SlotineLiGains(
        mu=3.0, k_d=7.0), desired_compensation=True, regressor_table=table)
    q_d, v_d, a_d = trajectory.eval(0.0)
    for system in (controller, tabulated):
        context = fixed_context(system, np.r_[q, v], np.r_[q_d, v_d], a_d)
        system_torque = system.get_output_port_generalized_force().Eval(
            context)
        np.testing.assert_allclose(
            system_torque, ManipulatorDynamics(two_link).manipulator_torque(
                q_d, v_d, v_d, a_d) - 7.0 * (v - v_d + 3.0 * (q - q_d)),
            atol=1e-9)


def _run(gains, duration, *, uncertainty=None, accuracy=1e-4,
         trajectory=TRAJECTORY, initial_error=(0.05, -0.05), kind=None,
         log_period=0.01):
    from rsdac_drake.sim.robots import load_plant
    nominal = load_plant(NOMINAL_URL)
    controller = SlotineLiController(nominal, gains,
                                     desired_compensation=kind == "desired")
    log = simulate_closed_loop(
        NOMINAL_URL, controller, trajectory, duration=duration,
        mismatch=MISMATCH, uncertainty=uncertainty,
        initial_error=list(initial_error), log_period=log_period,
        simulator_config=SimulatorConfig(integration_scheme="runge_kutta3",
                                         accuracy=accuracy,
                                         max_step_size=0.01))
    return controller, log


@pytest.fixture(scope="module")
def adaptive_run():
    return _run(SlotineLiGains(mu=10.0, k_d=20.0, gamma=20.0), 8.0)


def test_tracking_error_goes_to_zero_under_parametric_mismatch(adaptive_run):
    _, log = adaptive_run
    e = np.linalg.norm(log.e, axis=1)
    window = [e[(log.t >= t0) & (log.t < t0 + 2.0)].max()
              for t0 in (0.0, 2.0, 4.0, 6.0)]
    # Each 2 s window's peak error is below the one before, and the last is
    # under 2 % of the first (0.07 rad at the start).
    assert all(b < a for a, b in zip(window, window[1:])), window
    assert window[-1] < 0.02 * window[0], window
    # Without adaptation (γ → 0) the same loop keeps a 0.03 rad error.
    _, fixed = _run(SlotineLiGains(mu=10.0, k_d=20.0, gamma=1e-9), 8.0)
    e_fixed = np.linalg.norm(fixed.e, axis=1)[log.t >= 6.0].max()
    assert window[-1] < 0.1 * e_fixed, (window[-1], e_fixed)


def test_lyapunov_function_does_not_increase():
    # V = ½ e_sᵀ M(q) e_s + ½ θ̃ᵀ Γ⁻¹ θ̃ with the TRUE M and θ, T_u = 0:
    # dV/dt = −e_sᵀ K_D e_s, so V decreases by ∫ e_sᵀ K_D e_s dt.
    gains = SlotineLiGains(mu=5.0, k_d=15.0, gamma=5.0)
    controller, log = _run(gains, 3.0, accuracy=1e-7,
                           initial_error=(0.2, -0.3), log_period=1e-3)
    plant, context = load_true_plant(NOMINAL_URL, MISMATCH)
    theta = controller.regressor.parameters_of(plant, context)
    dynamics = ManipulatorDynamics(plant, context)
    e_s = log.e_dot + 5.0 * log.e
    theta_tilde = log.diagnostics["parameter_estimates"] - theta
    V = np.array([0.5 * s @ dynamics.mass_matrix(q) @ s
                  for s, q in zip(e_s, log.q)])
    V += 0.5 * np.sum(theta_tilde**2 / controller.gamma, axis=1)
    assert V[0] > 1.0  # a real test: V starts well away from 0
    increase = np.diff(V)
    assert increase.max() <= 1e-6 * V[0], increase.max()
    dissipated = 15.0 * np.sum(e_s**2, axis=1)
    integral = np.concatenate([[0.0], np.cumsum(
        0.5 * (dissipated[1:] + dissipated[:-1]) * np.diff(log.t))])
    np.testing.assert_allclose(V[0] - V, integral, rtol=0,
                               atol=2e-3 * V[0])
    assert V[-1] < 0.5 * V[0]


def _drift_run(gains):
    # Regulation (no excitation) against a disturbance outside the
    # regressor: the textbook set-up for parameter drift.
    still = SinusoidalTrajectory(q0=[0.3, 0.5], amplitude=[0.0, 0.0],
                                 frequency=[0.0, 0.0])
    disturbance = UnstructuredUncertainty(
        2, disturbance=StepDisturbance(0.0, [6.0, -4.0]))
    return _run(gains, 1.5, uncertainty=disturbance, trajectory=still,
                initial_error=(0.0, 0.0))


def test_drift_protection_keeps_theta_hat_near_theta0():
    base = dict(mu=10.0, k_d=20.0, gamma=200.0)
    free, free_log = _drift_run(SlotineLiGains(**base))
    boxed, boxed_log = _drift_run(SlotineLiGains(**base, box=0.3))
    leaky, leaky_log = _drift_run(SlotineLiGains(**base, sigma=20.0))
    lower, upper = boxed.box
    def distance(controller, log):
        scale = (upper - lower) / 0.6  # the parameter sizes s
        return np.abs((log.diagnostics["parameter_estimates"][-1]
                       - controller.theta0) / scale).max()
    # Unprotected, θ̂ leaves the box θ₀ ± 0.3 s; projected, it stays in;
    # the σ leak keeps it closer to θ₀ than without.
    assert distance(free, free_log) > 0.6
    theta_boxed = boxed_log.diagnostics["parameter_estimates"]
    assert np.all(theta_boxed >= lower - 1e-9)
    assert np.all(theta_boxed <= upper + 1e-9)
    assert distance(boxed, boxed_log) <= 0.3 + 1e-9
    assert distance(leaky, leaky_log) < 0.5 * distance(free, free_log)
    for log in (free_log, boxed_log, leaky_log):
        assert not log.diverged and np.all(np.isfinite(log.tau))


def test_matched_gains_through_make_controller(two_link):
    params = RdacParams(mu=7.0, k_a=33.0)
    for kind in ("slotine_li", "slotine_li_desired"):
        controller = make_controller(kind, two_link, params,
                                     slotine_li=SlotineLiGains(gamma=3.0))
        assert isinstance(controller, SlotineLiController)
        context = fixed_context(controller, [0.1, 0.0, 0.0, 0.0],
                                [0.0] * 4, [0.0, 0.0])
        T = controller.get_output_port_generalized_force().Eval(context)
        G = ManipulatorDynamics(two_link).gravity(
            [0.1, 0.0] if kind == "slotine_li" else [0.0, 0.0])
        # e_s = μ e = 0.7 on joint 1: T = G − K_D e_s with K_D = k_a.
        np.testing.assert_allclose(T, G - 33.0 * np.array([0.7, 0.0]),
                                   atol=1e-9)


# ---- bad inputs -------------------------------------------------------------
@pytest.mark.parametrize("gains, match", [
    (SlotineLiGains(mu=[1.0, 2.0, 3.0]), "mu .* 2 numbers"),
    (SlotineLiGains(k_d=-1.0), "k_d .* > 0"),
    (SlotineLiGains(gamma=0.0), "gamma .* > 0"),
    (SlotineLiGains(gamma=[1.0, 2.0]), "gamma .* 20 numbers"),
    (SlotineLiGains(gamma=float("nan")), "gamma .* finite"),
    (SlotineLiGains(sigma=-0.1), "sigma"),
    (SlotineLiGains(box=0.0), "box"),
])
def test_bad_gains_are_refused(two_link, gains, match):
    with pytest.raises(ValueError, match=match):
        SlotineLiController(two_link, gains)


def test_bad_construction(two_link):
    with pytest.raises(ValueError, match="SlotineLiGains"):
        SlotineLiController(two_link, RdacParams())
    table = DesiredRegressorTable(
        [0.0, 1.0], np.zeros((2, 2, 20)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="needs desired_compensation"):
        SlotineLiController(two_link, regressor_table=table)
    with pytest.raises(ValueError, match="needs"):
        SlotineLiController(two_link, desired_compensation=True,
                            regressor_table=DesiredRegressorTable(
                                [0.0, 1.0], np.zeros((2, 2, 5)),
                                np.zeros((2, 2))))


@pytest.mark.parametrize("port", ["estimated_state", "desired_state",
                                  "desired_acceleration"])
@pytest.mark.parametrize("desired", [False, True])
def test_nan_on_a_port_names_it_and_never_becomes_a_torque(two_link, port,
                                                           desired):
    controller = SlotineLiController(two_link,
                                     desired_compensation=desired)
    values = {"estimated_state": np.zeros(4), "desired_state": np.zeros(4),
              "desired_acceleration": np.zeros(2)}
    values[port][0] = np.nan
    context = fixed_context(controller, values["estimated_state"],
                            values["desired_state"],
                            values["desired_acceleration"])
    for output in ("generalized_force", "actuation", "parameter_estimates"):
        with pytest.raises(RuntimeError, match=f"'{port}'"):
            controller.GetOutputPort(output).Eval(context)
    with pytest.raises(RuntimeError, match=f"'{port}'"):
        controller.EvalTimeDerivatives(context)


def test_set_parameter_estimates_checks_size(two_link):
    controller = SlotineLiController(two_link)
    context = controller.CreateDefaultContext()
    with pytest.raises(ValueError, match="20 finite values"):
        controller.set_parameter_estimates(context, np.zeros(3))
    np.testing.assert_array_equal(
        controller.get_parameter_estimates(context), controller.theta0)


# ---- scenarios and the command line -----------------------------------------
SCENARIO = """
description: "Slotine-Li kinds, briefly"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  mismatch: {mass_scale: 1.3}
trajectory: !Sinusoids {q0: [0.3, 0.5], amplitude: [0.6, 0.8],
                        frequency: [0.25, 0.35]}
controllers:
  - {kind: slotine_li, slotine_li: {gamma: 5.0, box: 0.5}}
  - {kind: slotine_li_desired, feedforward_table: true,
     slotine_li: {gamma: 0.3, sigma: 0.1}}
duration: 0.3
settle_time: 0.1
"""


def test_cli_logs_theta_hat_against_the_true_parameters(tmp_path):
    import json

    from rsdac_drake.study import cli
    path = tmp_path / "sl.yaml"
    path.write_text(SCENARIO, encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main(["compare", str(path), "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    for label in ("slotine_li", "slotine_li_desired"):
        error = metrics["controllers"][label]["parameter_error"]
        # Every mass and inertia 1.3 times the nominal: θ = 1.3 θ₀, so
        # ‖θ₀ − θ‖ / ‖θ‖ = 0.3 / 1.3 at the start, and adaptation reduces it.
        assert error["initial"] == pytest.approx(0.3 / 1.3, rel=1e-9)
        assert error["final"] < error["initial"]
        logs = np.load(out / "logs" / f"{label}.npz")
        assert logs["parameter_estimates"].shape[1] == 20
    assert (out / "parameter_errors.png").is_file()


def test_scenario_refuses_bad_adaptation_gains(tmp_path):
    from rsdac_drake.study.scenarios import ScenarioError, load_scenario
    path = tmp_path / "bad.yaml"
    path.write_text(SCENARIO.replace("gamma: 5.0", "gamma: 0.0"),
                    encoding="utf-8")
    with pytest.raises(ScenarioError,
                       match=r"controllers\[0\]\.slotine_li\.gamma.*> 0"):
        load_scenario(path)
