"""Closed loop on the mismatched two-link arm (the demo set-up): error bounds,
not "it ran"."""

import numpy as np
import pytest
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.framework import BasicVector, LeafSystem

from rsdac_drake import (NominalFeedforwardTable, RdacParams,
                         RobustAdaptiveController, load_plant,
                         SinusoidalDisturbance, StepDisturbance,
                         SumOfDisturbances, UnstructuredUncertainty,
                         simulate_closed_loop)
from rsdac_drake.sim.closed_loop import make_controller
from rsdac_drake.study.demo import run_demo, two_link_setup
from rsdac_drake.analysis.metrics import max_error, rms_error

DURATION = 20.0


@pytest.fixture(scope="module")
def setup():
    return two_link_setup()


@pytest.fixture(scope="module")
def params():
    return RdacParams()


@pytest.fixture(scope="module")
def logs(setup, params):
    return run_demo(duration=DURATION, params=params, setup=setup)


def test_rdac_settles_into_a_small_ball(logs, setup):
    log = logs["rdac"]
    assert log.t[-1] == pytest.approx(DURATION)
    assert rms_error(log.t, log.e, setup.settle_time) < 0.015
    assert max_error(log.t, log.e, setup.settle_time) < 0.05


def test_rdac_beats_idc_and_its_own_nominal_part(logs, setup):
    t_s = setup.settle_time
    rdac = rms_error(logs["rdac"].t, logs["rdac"].e, t_s)
    idc = rms_error(logs["idc"].t, logs["idc"].e, t_s)
    nominal = rms_error(logs["rdac_nominal"].t, logs["rdac_nominal"].e, t_s)
    assert idc > 5.0 * rdac
    assert nominal > 3.0 * rdac
    assert max_error(logs["idc"].t, logs["idc"].e, t_s) > 3.0 * max_error(
        logs["rdac"].t, logs["rdac"].e, t_s)


def test_logged_sliding_variable_is_e_dot_plus_mu_e(logs, params):
    log = logs["rdac"]
    e_s = log.e_dot + params.mu * log.e
    np.testing.assert_allclose(log.diagnostics["sliding_variable"], e_s,
                               rtol=1e-9, atol=1e-9)


def test_lemma_1_bound_holds_on_the_run(logs, params, setup):
    # Lemma 1 (docs/theory.md): with ‖e_s‖ ≤ γ_s on [t0, T],
    #   ‖e(t)‖ ≤ exp(-μ(t - t0)) ‖e(t0)‖ + (γ_s / μ)(1 - exp(-μ(t - t0)))
    #   ‖ė(t)‖ ≤ γ_s + μ ‖e(t)‖
    log = logs["rdac"]
    mu = params.mu
    for t0 in (0.0, setup.settle_time, 7.3):
        after = log.t >= t0
        t = log.t[after] - log.t[after][0]
        e = np.linalg.norm(log.e[after], axis=1)
        e_dot = np.linalg.norm(log.e_dot[after], axis=1)
        e_s = np.linalg.norm(log.e_dot[after] + mu * log.e[after], axis=1)
        # The sampled maximum can miss the true supremum between samples.
        gamma_s = 1.01 * e_s.max()
        envelope = (np.exp(-mu * t) * e[0]
                    + gamma_s / mu * (1.0 - np.exp(-mu * t)))
        assert np.all(e <= envelope + 1e-9)
        assert np.all(e_dot <= gamma_s + mu * e + 1e-9)
        # The envelope is not vacuous: the run comes near it somewhere.
        assert np.max(e / envelope) > 0.3


def test_adaptive_gains_stay_bounded(logs, params):
    # With σ-leakage, dĝ_i/dt = λ (R_i ‖e_s‖ - ω ĝ_i) keeps
    #   ĝ_i(t) ≤ max(ĝ_i(0), sup R_i ‖e_s‖ / ω)      and ĝ_i ≥ 0.
    log = logs["rdac"]
    state = log.diagnostics["adaptive_state"]
    a_hat, b_hat = state[:, :3], state[:, 3:]
    x_e = np.linalg.norm(np.hstack([log.e, log.e_dot]), axis=1)
    e_s = np.linalg.norm(log.diagnostics["sliding_variable"], axis=1)
    R_r = x_e[:, None] ** np.arange(3)
    R_u = x_e[:, None] ** np.arange(params.p + 1)
    bound_a = np.maximum(params.a_hat_initial,
                         1.01 * np.max(R_r * e_s[:, None], axis=0)
                         / params.omega_r)
    bound_b = np.maximum(params.b_hat_initial,
                         1.01 * np.max(R_u * e_s[:, None], axis=0)
                         / params.omega_u)
    assert np.all(a_hat >= 0.0) and np.all(b_hat >= 0.0)
    assert np.all(a_hat <= bound_a) and np.all(b_hat <= bound_b)
    # No drift: the last quarter stays within the range of the run so far.
    k = int(0.75 * len(log.t))
    assert np.max(a_hat[k:, 0]) <= 1.2 * np.max(a_hat[:k, 0])
    # The bound estimate is what the robust term used.
    phi = log.diagnostics["bound_estimates"]
    np.testing.assert_allclose(phi[:, 0], np.sum(R_r * a_hat, axis=1),
                               rtol=1e-9)


def test_feedforward_table_run_matches_online_run(setup, params):
    nominal = load_plant(setup.robot.nominal_url)
    duration = 1.5
    table = NominalFeedforwardTable.from_trajectory(
        nominal, setup.trajectory, np.linspace(0.0, duration, 3001))
    runs = []
    for feedforward in (None, table):
        controller = RobustAdaptiveController(nominal, params,
                                              feedforward=feedforward)
        runs.append(simulate_closed_loop(
            setup.robot.true_url, controller, setup.trajectory,
            duration=duration, uncertainty=setup.make_uncertainty(),
            initial_error=setup.initial_error,
            # Tight, so the comparison sees the table, not the integrator.
            simulator_config=SimulatorConfig(
                integration_scheme="runge_kutta3", accuracy=1e-7,
                max_step_size=0.01)))
    online, tabulated = runs
    # Between knots the table interpolates linearly (0.5 ms spacing): the
    # trajectories agree to well inside the tracking error itself.
    assert np.max(np.abs(online.e - tabulated.e)) < 1e-4
    assert np.max(np.abs(online.tau - tabulated.tau)) < 1e-2


def test_default_integrator_accuracy_does_not_change_the_metrics(setup,
                                                                 params):
    # docs/simulation.md: the default RK3 accuracy (1e-4) gives the same
    # tracking metrics as 1e-6 to well inside 1 %, at a fraction of the cost.
    from rsdac_drake.sim.closed_loop import default_simulator_config
    nominal = load_plant(setup.robot.nominal_url)
    metrics = []
    for accuracy in (default_simulator_config().accuracy, 1e-6):
        config = default_simulator_config()
        config.accuracy = accuracy
        log = simulate_closed_loop(
            setup.robot.true_url,
            RobustAdaptiveController(nominal, params), setup.trajectory,
            duration=3.0, uncertainty=setup.make_uncertainty(),
            initial_error=setup.initial_error, simulator_config=config)
        metrics.append((rms_error(log.t, log.e, 1.0),
                        max_error(log.t, log.e, 1.0), log.num_steps))
    (rms, peak, steps), (rms_ref, peak_ref, steps_ref) = metrics
    assert rms == pytest.approx(rms_ref, rel=1e-2)
    assert peak == pytest.approx(peak_ref, rel=1e-2)
    assert steps < steps_ref


def test_rdac_beats_idc_on_the_seven_joint_arm():
    from rsdac_drake.study.demo import iiwa_params, iiwa_setup
    setup, params = iiwa_setup(), iiwa_params()
    logs = run_demo(duration=3.0, params=params, setup=setup,
                    controllers=("rdac", "idc"))
    rdac = rms_error(logs["rdac"].t, logs["rdac"].e, setup.settle_time)
    idc = rms_error(logs["idc"].t, logs["idc"].e, setup.settle_time)
    assert rdac < 0.01
    assert idc > 4.0 * rdac


# ---- The C++ trajectory source and T_u against the Python forms ------------
class _PythonTrajectory:
    """Hides a trajectory's type: DesiredTrajectorySource evaluates it in
    Python, as every trajectory was before the C++ sources."""

    def __init__(self, trajectory):
        self._trajectory = trajectory
        self.num_joints = trajectory.num_joints

    def eval(self, t):
        return self._trajectory.eval(t)


class _PythonUncertainty(LeafSystem):
    """T_u = F_v q̇ + F_c tanh(q̇ / v_c) - d(t) computed in Python (the
    LeafSystem the C++ block replaced), from the closed form."""

    def __init__(self, n, viscous, coulomb, coulomb_velocity, disturbance):
        super().__init__()
        self._state = self.DeclareVectorInputPort("state", BasicVector(2 * n))

        def T_u(context):
            v = self._state.Eval(context)[n:]
            return (viscous * v + coulomb * np.tanh(v / coulomb_velocity)
                    - disturbance(context.get_time()))
        self.DeclareVectorOutputPort(
            "generalized_force", BasicVector(n),
            lambda context, output: output.SetFromVector(-T_u(context)))
        self.DeclareVectorOutputPort(
            "uncertainty", BasicVector(n),
            lambda context, output: output.SetFromVector(T_u(context)))


@pytest.mark.parametrize("kind", ["rdac", "idc"])
def test_cpp_harness_equals_the_python_harness(setup, params, kind):
    """The same closed loop with the C++ trajectory source and T_u block,
    and with Python ones computing the closed forms: equal trajectories,
    torques and T_u within integration tolerance; in fact the integrator
    takes the same steps, and they agree to rounding (1e-14 rad measured)."""
    nominal = load_plant(setup.robot.nominal_url)
    d = SumOfDisturbances(SinusoidalDisturbance([2.0, 1.0], [0.5, 0.7]),
                          StepDisturbance(0.4, [1.5, -0.5]))
    kwargs = dict(viscous=np.array([0.5, 0.3]), coulomb=np.array([1.0, 0.6]),
                  coulomb_velocity=0.05)
    logs = []
    for trajectory, uncertainty in (
            (setup.trajectory, UnstructuredUncertainty(2, disturbance=d,
                                                       **kwargs)),
            (_PythonTrajectory(setup.trajectory),
             _PythonUncertainty(2, disturbance=d, **kwargs))):
        logs.append(simulate_closed_loop(
            setup.robot.true_url,
            make_controller(kind, nominal, params,
                            q_ref=setup.trajectory.eval(0.0)[0]),
            trajectory, duration=1.0, uncertainty=uncertainty,
            initial_error=setup.initial_error, log_period=5e-3))
    cpp, python = logs
    assert cpp.num_steps == python.num_steps
    for name in ("q", "v", "q_d", "v_d", "a_d"):
        np.testing.assert_allclose(getattr(cpp, name), getattr(python, name),
                                   rtol=0, atol=1e-10, err_msg=name)
    for name in ("tau", "tau_u"):
        np.testing.assert_allclose(getattr(cpp, name), getattr(python, name),
                                   rtol=0, atol=1e-8, err_msg=name)
