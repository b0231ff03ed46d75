"""The sampled-data controller: RobustAdaptiveController(sample_period=h)."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from rsdac_drake import (DesiredTrajectorySource, RdacParams,
                         RobustAdaptiveController, add_plant, load_plant,
                         simulate_closed_loop)
from rsdac_drake.study.demo import two_link_setup


@pytest.fixture(scope="module")
def setup():
    return two_link_setup()


@pytest.fixture(scope="module")
def nominal(setup):
    return load_plant(setup.robot.nominal_url)


def _run(setup, nominal, params, duration, log_period=1e-3, time_step=0.0,
         **kwargs):
    controller = RobustAdaptiveController(nominal, params, **kwargs)
    return simulate_closed_loop(
        setup.robot.true_url, controller, setup.trajectory,
        duration=duration, uncertainty=setup.make_uncertainty(),
        initial_error=setup.initial_error, log_period=log_period,
        time_step=time_step)


def _total_variation(tau):
    return float(np.sum(np.abs(np.diff(tau, axis=0))))


def test_converges_to_the_continuous_controller_at_first_order(setup,
                                                                nominal):
    # Zero-order hold of the torque and of R‖e_s‖ is a first-order
    # discretization: the error against the continuous law halves with h.
    # The paper's sampled law (sampling_remedy=False) shows it at every h;
    # the default remedy's dead zone removes an O(h) part of ‖e_s,k‖ from
    # the adaptation, so with it the error falls at least as fast, and the
    # two sampled laws approach each other at first order too.
    params = RdacParams()
    reference = _run(setup, nominal, params, 0.5)
    periods = [4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4]
    runs = {remedy: [_run(setup, nominal, params, 0.5, sample_period=h,
                          sampling_remedy=remedy).q for h in periods]
            for remedy in (False, True)}
    errors = {remedy: np.array([np.max(np.abs(q - reference.q))
                                for q in runs[remedy]])
              for remedy in runs}
    gaps = np.array([np.max(np.abs(a - b))
                     for a, b in zip(runs[True], runs[False])])
    paper_rates = np.log2(errors[False][:-1] / errors[False][1:])
    assert np.all(paper_rates > 0.8) and np.all(paper_rates < 1.25), \
        paper_rates
    assert errors[False][-2] < 2e-4
    remedy_rates = np.log2(errors[True][:-1] / errors[True][1:])
    assert np.all(remedy_rates > 0.8), remedy_rates
    # O(h): error / h stays bounded as h shrinks.
    assert np.all(errors[True] / np.array(periods)
                  <= errors[True][0] / periods[0] * 1.01)
    gap_rates = np.log2(gaps[:-1] / gaps[1:])
    assert np.all(gap_rates > 0.8), gap_rates
    assert gaps[-1] < 0.5 * errors[False][-1]


def test_discontinuous_law_runs_at_fixed_cost_and_tracks(setup, nominal):
    h = 1e-3
    duration = 2.0
    log = _run(setup, nominal, RdacParams(xi_alpha=0.0), duration,
               sample_period=h)
    # The cost per simulated second is fixed by h: at most a few integrator
    # steps per sample (no step-size collapse at the switching surface).
    assert log.num_steps <= 3 * duration / h
    late = log.t >= setup.settle_time / 2
    assert np.max(np.linalg.norm(log.e[late], axis=1)) < 0.03


def test_decaying_xi_long_run_is_bounded(setup, nominal):
    h = 1e-3
    duration = 8.0
    log = _run(setup, nominal, RdacParams(xi_beta=0.5), duration,
               log_period=4e-3, sample_period=h)
    assert log.num_steps <= 3 * duration / h
    late = log.t >= setup.settle_time
    assert np.max(np.linalg.norm(log.e[late], axis=1)) < 0.03
    assert np.all(np.isfinite(log.diagnostics["adaptive_state"]))


def test_chattering_grows_as_the_period_shrinks(setup, nominal):
    # The paper's sampled sliding mode (α = 0, sampling_remedy=False): near
    # e_s = 0 the torque switches about once a sample, so its total
    # variation grows as h shrinks (here about 1.4x per halving: the adapted
    # bound φ̂, the size of each switch, is smaller when the loop is faster).
    params = RdacParams(xi_alpha=0.0)
    tv = [_total_variation(_run(setup, nominal, params, 1.0,
                                log_period=5e-4, sample_period=h,
                                sampling_remedy=False).tau)
          for h in (4e-3, 2e-3, 1e-3)]
    assert tv[0] < tv[1] < tv[2]
    assert tv[2] > 1.6 * tv[0]
    # The sampling-aware boundary layer removes the switching: at 1 ms the
    # torque varies more than ten times less. The default remedy, the dead
    # zone, keeps the paper's torque law and so its switching.
    smooth = _total_variation(_run(setup, nominal, params, 1.0,
                                   log_period=5e-4, sample_period=1e-3,
                                   sampling_remedy="boundary_layer").tau)
    assert smooth < tv[2] / 10
    default = _total_variation(_run(setup, nominal, params, 1.0,
                                    log_period=5e-4, sample_period=1e-3).tau)
    assert default > tv[2] / 2


def _stepped_diagram(setup, nominal, **kwargs):
    builder = DiagramBuilder()
    plant, _ = add_plant(builder, setup.robot.true_url)
    controller = builder.AddSystem(
        RobustAdaptiveController(nominal, RdacParams(), **kwargs))
    source = builder.AddSystem(DesiredTrajectorySource(setup.trajectory))
    builder.Connect(plant.get_state_output_port(),
                    controller.get_input_port_estimated_state())
    builder.Connect(source.GetOutputPort("desired_state"),
                    controller.get_input_port_desired_state())
    builder.Connect(source.GetOutputPort("desired_acceleration"),
                    controller.get_input_port_desired_acceleration())
    builder.Connect(controller.get_output_port_actuation(),
                    plant.get_actuation_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context),
                       setup.trajectory.eval(0.0)[0] + setup.initial_error)
    simulator.Initialize()
    return simulator, controller


def _held_samples(simulator, controller, h, num_samples):
    """Per sample interval k: outputs at (k + 0.25) h, (k + 0.5) h,
    (k + 0.75) h."""
    context = simulator.get_context()
    out = []
    for k in range(num_samples):
        row = []
        for fraction in (0.25, 0.5, 0.75):
            simulator.AdvanceTo((k + fraction) * h)
            ctx = controller.GetMyContextFromRoot(context)
            row.append((
                controller.get_output_port_generalized_force().Eval(ctx),
                controller.GetOutputPort("nominal_torque").Eval(ctx)
                + controller.GetOutputPort("robust_torque").Eval(ctx)))
        out.append(row)
    return out


def test_held_torque_changes_only_at_sample_instants(setup, nominal):
    h = 2e-3
    simulator, controller = _stepped_diagram(setup, nominal,
                                             sample_period=h)
    samples = _held_samples(simulator, controller, h, 20)
    for row in samples:
        for tau, _ in row[1:]:
            np.testing.assert_array_equal(tau, row[0][0])
    changes = [not np.array_equal(a[0][0], b[0][0])
               for a, b in zip(samples[:-1], samples[1:])]
    assert all(changes)


def test_computation_delay_applies_the_previous_sample(setup, nominal):
    h = 2e-3
    simulator, controller = _stepped_diagram(
        setup, nominal, sample_period=h, computation_delay=True)
    samples = _held_samples(simulator, controller, h, 10)
    for previous, current in zip(samples[:-1], samples[1:]):
        applied = current[0][0]
        computed_before = previous[0][1]
        np.testing.assert_allclose(applied, computed_before, rtol=1e-12,
                                   atol=1e-12)
        assert not np.allclose(applied, current[0][1])


def test_state_layout(nominal):
    params = RdacParams(p=3, a_hat0=[1.0, 2.0, 3.0],
                        b_hat0=[4.0, 5.0, 6.0, 7.0])
    n = 2
    controller = RobustAdaptiveController(nominal, params, sample_period=1e-3)
    context = controller.CreateDefaultContext()
    assert context.num_continuous_states() == 0
    assert context.num_discrete_state_groups() == 2
    np.testing.assert_array_equal(context.get_discrete_state(0).value(),
                                  [1, 2, 3, 4, 5, 6, 7])
    assert context.get_discrete_state(1).size() == 4 * n + 2
    delayed = RobustAdaptiveController(nominal, params, sample_period=1e-3,
                                       computation_delay=True)
    assert delayed.CreateDefaultContext().num_discrete_state_groups() == 3
    assert delayed.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() \
        == pytest.approx(1e-3)


def test_adaptation_update_is_the_exact_solution_over_one_period(nominal):
    # Independent: integrate dĝ/dt = λ (R ‖e_s‖ - ω ĝ) with the sample's
    # R ‖e_s‖ held, by RK4 with fine steps.
    h = 5e-3
    params = RdacParams(lambda_r=[30.0, 60.0, 90.0], lambda_u=40.0,
                        omega_r=0.7, omega_u=0.3, a_hat0=[0.5, 0.2, 0.1],
                        b_hat0=[0.3, 0.0, 0.4])
    controller = RobustAdaptiveController(nominal, params, sample_period=h)
    context = controller.CreateDefaultContext()
    q, v = np.array([0.1, 0.3]), np.array([0.2, -0.4])
    q_d, v_d = np.array([0.05, 0.2]), np.array([0.1, 0.1])
    controller.get_input_port_estimated_state().FixValue(context,
                                                         np.r_[q, v])
    controller.get_input_port_desired_state().FixValue(context,
                                                       np.r_[q_d, v_d])
    controller.get_input_port_desired_acceleration().FixValue(
        context, np.zeros(2))
    # (As a simulation does: the held sample is e_s itself, so e_s has not
    # jumped and the default remedy's dead zone removes nothing.)
    controller.ExecuteInitializationEvents(context)
    update = controller.EvalUniquePeriodicDiscreteUpdate(context)
    mu = params.mu
    e, e_dot = q - q_d, v - v_d
    x_norm = np.sqrt(e @ e + e_dot @ e_dot)
    e_s_norm = np.linalg.norm(e_dot + mu * e)
    R = x_norm ** np.arange(3)
    lam = np.r_[params.gamma_r(), params.gamma_u()]
    omega = np.r_[[params.omega_r] * 3, [params.omega_u] * 3]
    drive = np.r_[R, R] * e_s_norm
    g = np.r_[params.a_hat0, params.b_hat0].astype(float)
    f = lambda g: lam * (drive - omega * g)  # noqa: E731
    steps = 2000
    dt = h / steps
    for _ in range(steps):
        k1 = f(g)
        k2 = f(g + 0.5 * dt * k1)
        k3 = f(g + 0.5 * dt * k2)
        k4 = f(g + dt * k3)
        g = g + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(update.get_vector(0).CopyToVector(), g,
                               rtol=1e-10)


def test_discrete_plant_with_equal_or_dividing_time_step(setup, nominal):
    h = 2e-3
    params = RdacParams()
    continuous = _run(setup, nominal, params, 1.0, log_period=h,
                      sample_period=h)
    for time_step in (h, h / 2):
        discrete = _run(setup, nominal, params, 1.0, log_period=h,
                        sample_period=h, time_step=time_step)
        late = discrete.t >= 0.5
        assert np.max(np.linalg.norm(discrete.e[late], axis=1)) < 0.02
        # Same controller, different plant integrators: close trajectories.
        assert np.max(np.abs(discrete.q - continuous.q)) < 5e-3


@pytest.mark.parametrize("bad", [0.0, -1e-3, float("nan"), float("inf"),
                                 True, "1e-3"])
def test_bad_sample_period(nominal, bad):
    with pytest.raises(ValueError, match="sample_period"):
        RobustAdaptiveController(nominal, RdacParams(), sample_period=bad)


def test_delay_needs_a_sample_period(nominal):
    with pytest.raises(ValueError, match="computation_delay"):
        RobustAdaptiveController(nominal, RdacParams(),
                                 computation_delay=True)


def _bounded(log, setup, e_max):
    late = log.t >= setup.settle_time
    assert not log.diverged
    assert np.max(np.linalg.norm(log.e[late], axis=1)) < e_max
    a_hat = log.diagnostics["adaptive_state"][:, 0]
    assert a_hat[-1] < 1.5 * np.max(a_hat[: len(a_hat) // 2])


def test_delayed_loop_runs_away_only_with_the_papers_law(setup, nominal):
    # docs/sampled.md: with a one-sample delay the paper's sampled law
    # chatters and the chattering feeds the adaptation: ω = 0.005 runs away,
    # ω = 0.02 stays bounded. The default remedy (the dead zone, κ = 1 and
    # L* = 0 with a delay) keeps the default ω = 0.005 bounded.
    def run(omega, remedy):
        controller = RobustAdaptiveController(
            nominal, RdacParams(xi_alpha=0.0, omega_r=omega, omega_u=omega),
            sample_period=1e-3, computation_delay=True,
            sampling_remedy=remedy)
        return simulate_closed_loop(
            setup.robot.true_url, controller, setup.trajectory, duration=6.0,
            uncertainty=setup.make_uncertainty(),
            initial_error=setup.initial_error, log_period=4e-3,
            error_cap=3.0)
    assert run(0.005, False).diverged
    _bounded(run(0.02, False), setup, 0.06)
    _bounded(run(0.005, True), setup, 0.03)
