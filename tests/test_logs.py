"""Logs that do not cut steps (rsdac_drake.sim.logs): the interpolated logs
against the periodic loggers and an accurate reference, the steps, the
fall-back to periodic loggers, stopped runs and long runs' chunks."""

import numpy as np
import pytest
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.framework import BasicVector, LeafSystem

import rsdac_drake.sim.logs as logs_module
from rsdac_drake import (NominalFeedforwardTable, RdacParams,
                         RandomDisturbance, RobustAdaptiveController,
                         SensorNoise, SinusoidalDisturbance, SumOfDisturbances,
                         UnstructuredUncertainty, load_plant,
                         simulate_closed_loop)
from rsdac_drake.sim.closed_loop import make_controller
from rsdac_drake.study.demo import two_link_setup
from rsdac_drake.sim.events import Payload
from rsdac_drake.sim.logs import interpolate_steps, sample_times

from user_arm import three_link_urdf

DURATION = 1.0
PERIOD = 0.01


@pytest.fixture(scope="module")
def setup():
    return two_link_setup()


@pytest.fixture(scope="module")
def nominal(setup):
    return load_plant(setup.robot.nominal_url)


@pytest.fixture(scope="module")
def table(setup, nominal):
    return NominalFeedforwardTable.from_trajectory(
        nominal, setup.trajectory, np.linspace(0.0, DURATION, 1001))


def _uncertainty(n, random_period=None):
    """Viscous and Coulomb friction and a sinusoid; with ``random_period``
    also a seeded random torque, piecewise constant (jumps every
    ``random_period`` s)."""
    parts = [SinusoidalDisturbance([2.0, 1.0][:n] + [0.5] * (n - 2),
                                   [0.5, 0.7][:n] + [0.3] * (n - 2))]
    if random_period:
        parts.append(RandomDisturbance(0.3, seed=3, period=random_period,
                                       num_joints=n))
    return UnstructuredUncertainty(
        n, viscous=0.5, coulomb=1.0, disturbance=SumOfDisturbances(*parts))


def _controller(kind, nominal, params, setup, table=None):
    if kind == "rdac_table":
        return RobustAdaptiveController(nominal, params, feedforward=table)
    return make_controller(kind, nominal, params,
                           q_ref=setup.trajectory.eval(0.0)[0])


def _run(setup, controller, accuracy=1e-4, **options):
    config = SimulatorConfig(integration_scheme="runge_kutta3",
                             accuracy=accuracy, max_step_size=0.01)
    n = setup.trajectory.num_joints
    uncertainty = _uncertainty(n, options.pop("random_period", None))
    return simulate_closed_loop(
        setup.robot.true_url, controller, setup.trajectory,
        duration=options.pop("duration", DURATION),
        uncertainty=uncertainty, initial_error=setup.initial_error,
        simulator_config=config,
        **{"log_period": PERIOD, **options})


def _fields(log):
    fields = {"q": log.q, "v": log.v, "tau": log.tau, "tau_u": log.tau_u}
    fields.update(log.diagnostics)
    return fields


# ---- the interpolation itself ---------------------------------------------------
def test_interpolation_is_exact_for_cubics_and_at_step_ends():
    rng = np.random.default_rng(0)
    t_steps = np.cumsum(rng.uniform(1e-3, 1e-2, 60))
    coefficients = rng.standard_normal((4, 3))
    x = np.polynomial.polynomial.polyval(t_steps, coefficients).T  # (K, 3)
    times = np.sort(rng.uniform(t_steps[0], t_steps[-1], 200))
    exact = np.polynomial.polynomial.polyval(times, coefficients).T
    np.testing.assert_allclose(interpolate_steps(t_steps, x, times), exact,
                               rtol=0, atol=1e-12)
    # At a step end: that step's value exactly, also non-polynomial data.
    y = np.sin(40.0 * t_steps)[:, None]
    np.testing.assert_array_equal(interpolate_steps(t_steps, y, t_steps), y)


def test_interpolation_error_is_within_the_fourth_order_bound():
    # x = sin(ω t): |x⁗| ≤ ω⁴, so the cubic through t0 < t1 ≤ t ≤ t2 < t3
    # errs by at most |Π (t - t_i)| ω⁴ / 24 (the Lagrange remainder).
    omega = 30.0
    t_steps = np.cumsum(np.r_[0.0, np.linspace(2e-3, 9e-3, 80)])
    x = np.sin(omega * t_steps)[:, None]
    times = np.linspace(t_steps[1], t_steps[-2], 997)
    error = np.abs(interpolate_steps(t_steps, x, times)[:, 0]
                   - np.sin(omega * times))
    k = np.clip(np.searchsorted(t_steps, times, side="right") - 1, 1,
                t_steps.size - 3)
    nodes = t_steps[k[:, None] + np.arange(-1, 3)]
    bound = np.abs(np.prod(times[:, None] - nodes, axis=1)) * omega ** 4 / 24
    assert np.all(error <= bound + 1e-15)
    assert error.max() > 0.05 * bound.max()  # the bound is not vacuous


def test_sample_times_are_those_of_a_periodic_logger():
    times = sample_times(0.01, 0.0, 1.0)
    np.testing.assert_array_equal(times, np.arange(101) * 0.01)
    np.testing.assert_array_equal(sample_times(0.01, 0.015, 0.05),
                                  np.arange(2, 6) * 0.01)


# ---- against the periodic loggers and an accurate reference ----------------------
def _assert_as_accurate(dense, periodic, reference, factor):
    """Each logged quantity of ``dense`` is within ``factor`` times the
    periodic logs' own distance to ``reference`` (the same loop at accuracy
    1e-8), and so within ``factor + 1`` times it of the periodic logs."""
    fields, periodic_fields = _fields(dense), _fields(periodic)
    assert set(fields) == set(periodic_fields)
    for key, exact in _fields(reference).items():
        own_error = np.abs(periodic_fields[key] - exact).max()
        error = np.abs(fields[key] - exact).max()
        floor = 1e-12 * np.abs(exact).max()
        assert error <= factor * own_error + floor, key
        assert np.abs(fields[key] - periodic_fields[key]).max() <= \
            (factor + 1.0) * own_error + floor, key


@pytest.mark.parametrize("kind", ["idc", "rdac", "rdac_table"])
def test_dense_logs_equal_periodic_logs_within_the_integration_error(
        setup, nominal, table, kind):
    """The same sample times and values. The tolerance is the periodic
    logs' own integration error, measured against the same loop at
    accuracy 1e-8: the interpolated logs must be within 2.5 times that
    distance of the reference (0.8 to 1.7 times it when this test was
    written: the unlogged run's steps are longer, its error a little
    larger)."""
    params = RdacParams()

    def run(mode, accuracy=1e-4):
        return _run(setup, _controller(kind, nominal, params, setup, table),
                    accuracy=accuracy, log_mode=mode)

    reference = run("periodic", accuracy=1e-8)
    periodic, dense = run("periodic"), run("auto")
    assert dense.log_mode == "dense" and periodic.log_mode == "periodic"
    np.testing.assert_array_equal(dense.t, periodic.t)
    assert dense.t[-1] == pytest.approx(DURATION)
    # Functions of time alone are the same numbers.
    for key in ("q_d", "v_d", "a_d"):
        np.testing.assert_array_equal(getattr(dense, key),
                                      getattr(periodic, key))
    _assert_as_accurate(dense, periodic, reference, 2.5)
    # And RDAC's own identity holds on the interpolated logs exactly.
    if kind != "idc":
        np.testing.assert_allclose(
            dense.diagnostics["sliding_variable"],
            dense.e_dot + params.mu * dense.e, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", ["idc", "rdac"])
def test_dense_logs_with_a_jumping_random_disturbance(setup, nominal, kind):
    """A piecewise-constant random torque (a pure function of t) jumps
    every 47 ms. The unlogged run's steps straddle the jumps, while the
    periodic loggers end steps near some of them, so the periodic run is
    the more accurate one here: the bound is 5 times its error (up to 3.2
    when this test was written)."""
    params = RdacParams()

    def run(mode, accuracy=1e-4):
        return _run(setup, _controller(kind, nominal, params, setup),
                    accuracy=accuracy, log_mode=mode, random_period=0.047)

    reference = run("periodic", accuracy=1e-8)
    periodic, dense = run("periodic"), run("auto")
    assert dense.log_mode == "dense"
    np.testing.assert_array_equal(dense.t, periodic.t)
    _assert_as_accurate(dense, periodic, reference, 5.0)


@pytest.mark.parametrize("kind", ["idc", "rdac"])
def test_dense_logs_take_the_steps_of_a_run_without_logs(setup, nominal,
                                                         kind):
    params = RdacParams()
    dense = _run(setup, _controller(kind, nominal, params, setup),
                 log_period=2e-3, error_cap=3.0)
    periodic = _run(setup, _controller(kind, nominal, params, setup),
                    log_period=2e-3, log_mode="periodic", error_cap=3.0)
    unlogged = _run(setup, _controller(kind, nominal, params, setup),
                    log_period=10.0 * DURATION, log_mode="periodic")
    assert dense.log_mode == "dense" and not dense.diverged
    assert dense.num_steps == unlogged.num_steps
    assert (dense.num_derivative_evaluations
            == unlogged.num_derivative_evaluations)
    assert periodic.num_steps >= DURATION / 2e-3  # a step per sample
    assert 0.0 < dense.log_cpu_time <= dense.cpu_time
    assert periodic.log_cpu_time == 0.0
    assert dense.num_steps < 0.7 * periodic.num_steps
    np.testing.assert_array_equal(dense.t, periodic.t)


def test_sensor_noise_is_a_function_of_time_and_logs_densely(setup,
                                                             nominal):
    """SensorNoise has no state (its noise is a pure function of t), so
    its runs log densely. Its noise jumps every 1 ms, so the bound is that
    of the jumping disturbance."""
    params = RdacParams()

    def run(mode, accuracy=1e-4):
        return _run(setup, RobustAdaptiveController(nominal, params),
                    accuracy=accuracy, log_mode=mode, duration=0.3,
                    sensor_noise=SensorNoise(2, 1e-3, 1e-2, 1e-3, 7))

    reference, periodic, dense = (run("periodic", 1e-8), run("periodic"),
                                  run("auto"))
    assert dense.log_mode == "dense"
    np.testing.assert_array_equal(dense.t, periodic.t)
    _assert_as_accurate(dense, periodic, reference, 5.0)


def test_unseen_three_link_arm_state_is_read_where_the_plant_keeps_it(
        tmp_path):
    """The plant's [q, v] are found in the diagram's state (here after the
    controller's adaptive state and the friction block's constant state)
    on a robot of the user's own."""
    from rsdac_drake.sim.trajectories import SinusoidalTrajectory
    url = three_link_urdf(tmp_path).as_uri()
    nominal = load_plant(url)
    trajectory = SinusoidalTrajectory(q0=[0.2, -0.3, 0.4],
                                      amplitude=[0.3, 0.2, 0.1],
                                      frequency=[0.3, 0.4, 0.5])
    logs = {}
    for mode in ("auto", "periodic"):
        logs[mode] = simulate_closed_loop(
            url, RobustAdaptiveController(nominal, RdacParams()), trajectory,
            duration=0.3, uncertainty=_uncertainty(3),
            initial_error=[0.02, -0.02, 0.01], log_period=PERIOD,
            log_mode=mode)
    dense, periodic = logs["auto"], logs["periodic"]
    assert dense.log_mode == "dense"
    assert dense.q.shape == periodic.q.shape == (31, 3)
    np.testing.assert_allclose(dense.q, periodic.q, rtol=0, atol=1e-5)
    np.testing.assert_allclose(dense.v, periodic.v, rtol=0, atol=1e-3)
    np.testing.assert_array_equal(dense.q[0], periodic.q[0])  # q(0) exact


# ---- the fall-back and the option -----------------------------------------------
def test_discrete_plant_and_sampled_controller_log_periodically(setup,
                                                                nominal):
    params = RdacParams()
    discrete = _run(setup, _controller("idc", nominal, params, setup),
                    time_step=1e-3, duration=0.1)
    sampled = _run(setup, RobustAdaptiveController(nominal, params,
                                                   sample_period=1e-3),
                   duration=0.1)
    assert discrete.log_mode == sampled.log_mode == "periodic"
    np.testing.assert_array_equal(discrete.t, np.arange(11) * PERIOD)
    with pytest.raises(ValueError, match="MultibodyPlant.*discrete"):
        _run(setup, _controller("idc", nominal, params, setup),
             time_step=1e-3, duration=0.1, log_mode="dense")
    with pytest.raises(ValueError,
                       match="RobustAdaptiveController.*discrete"):
        _run(setup, RobustAdaptiveController(nominal, params,
                                             sample_period=1e-3),
             duration=0.1, log_mode="dense")


def test_runs_with_events_log_periodically_and_still_work(setup, nominal):
    params = RdacParams()
    events = [Payload(at=0.25, mass=1.0)]
    log = _run(setup, RobustAdaptiveController(nominal, params),
               duration=0.5, events=events)
    assert log.log_mode == "periodic"
    np.testing.assert_array_equal(log.t, np.arange(51) * PERIOD)
    assert log.events == events
    with pytest.raises(ValueError, match="events"):
        _run(setup, RobustAdaptiveController(nominal, params),
             duration=0.5, events=events, log_mode="dense")


def test_forcing_the_periodic_loggers(setup, nominal):
    params = RdacParams()
    forced = _run(setup, _controller("idc", nominal, params, setup),
                  log_mode="periodic", log_period=2e-3)
    assert forced.log_mode == "periodic"
    assert forced.num_steps >= DURATION / 2e-3


@pytest.mark.parametrize("bad", ["Dense", "", None, "step"])
def test_bad_log_mode(setup, nominal, bad):
    with pytest.raises(ValueError, match="log_mode must be one of auto"):
        _run(setup, _controller("idc", nominal, RdacParams(), setup),
             log_mode=bad)


# ---- stopped runs and long runs --------------------------------------------------
class _FallingController(LeafSystem):
    """Zero torque: the arm falls."""

    def __init__(self, n):
        super().__init__()
        for name, size in (("estimated_state", 2 * n),
                           ("desired_state", 2 * n),
                           ("desired_acceleration", n)):
            self.DeclareVectorInputPort(name, BasicVector(size))
        self.DeclareVectorOutputPort(
            "generalized_force", BasicVector(n),
            lambda context, output: output.SetFromVector(np.zeros(n)))


def test_a_run_stopped_by_the_cap_keeps_its_logs_up_to_the_stop(setup):
    logs = {mode: _run(setup, _FallingController(2), duration=3.0,
                       error_cap=0.5, log_mode=mode)
            for mode in ("auto", "periodic")}
    dense, periodic = logs["auto"], logs["periodic"]
    assert dense.log_mode == "dense"
    for log in (dense, periodic):
        assert log.diverged and "exceeded the cap 0.5" in \
            log.divergence_reason
        assert log.t[-1] < 3.0
        # The last sample is the state that crossed the cap, at the time
        # the message gives.
        assert np.linalg.norm(log.e[-1]) > 0.5
        stop = float(log.divergence_reason.split("t = ")[1].split(" s")[0])
        assert f"{log.t[-1]:.4g}" == f"{stop:.4g}"
    # Up to where both have samples on the log grid, the same run.
    k = min(dense.t.size, periodic.t.size) - 1
    np.testing.assert_array_equal(dense.t[:k], periodic.t[:k])
    np.testing.assert_allclose(dense.q[:k], periodic.q[:k], rtol=0,
                               atol=1e-4)


def test_chunks_of_steps_change_nothing(setup, nominal, monkeypatch):
    """A long run interpolates and drops its steps every
    DENSE_CHUNK_STEPS steps: the logs are the same numbers as in one
    chunk, and the steps kept stay bounded."""
    params = RdacParams()
    whole = _run(setup, RobustAdaptiveController(nominal, params),
                 duration=0.5)
    kept = []
    original = logs_module.DenseLogs.check

    def check(self, root_context):
        original(self, root_context)
        kept.append(len(self._steps_t))

    monkeypatch.setattr(logs_module, "DENSE_CHUNK_STEPS", 20)
    monkeypatch.setattr(logs_module.DenseLogs, "check", check)
    chunked = _run(setup, RobustAdaptiveController(nominal, params),
                   duration=0.5)
    assert chunked.num_steps == whole.num_steps > 100
    assert max(kept) <= 20 + 16
    np.testing.assert_array_equal(chunked.t, whole.t)
    for key, values in _fields(whole).items():
        np.testing.assert_array_equal(_fields(chunked)[key], values)


# ---- scenarios and campaigns ----------------------------------------------------
SCENARIO = """\
duration: 0.2
settle_time: 0.1
log_period: 0.01
controllers: [{kind: idc}, {kind: rdac, sample_period: 0.001, name: sampled}]
uncertainty: {friction: {viscous: 0.5, coulomb: 1.0}}
"""


@pytest.mark.parametrize("log_mode, expected", [
    ("", {"idc": "dense", "sampled": "periodic"}),
    ("log_mode: periodic\n", {"idc": "periodic", "sampled": "periodic"})])
def test_scenarios_and_campaign_runs_choose_their_logs(tmp_path, log_mode,
                                                       expected):
    from rsdac_drake.study.campaign_worker import ReusableLoop
    from rsdac_drake.study.scenarios import load_scenario, run_scenario
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO + log_mode)
    scenario = load_scenario(path)
    logs = run_scenario(scenario)
    assert {label: log.log_mode for label, log in logs.items()} == expected
    for label, log in logs.items():
        assert log.t.size == 21 and not log.diverged, label
        assert ReusableLoop(scenario, label, None, False).logs.mode == \
            expected[label]


def test_a_scenario_refuses_an_unknown_log_mode(tmp_path):
    from rsdac_drake.study.scenarios import ScenarioError, load_scenario
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO + "log_mode: sparse\n")
    with pytest.raises(ScenarioError, match="'log_mode' must be one of auto"):
        load_scenario(path)
