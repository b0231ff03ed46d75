"""simulate_closed_loop's options: a mismatch recipe, sensor noise, torque
limits, divergence, progress and a Meshcat replay."""

import numpy as np
import spong
import pytest
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from rsdac_drake import (RdacParams, RobustAdaptiveController, load_plant,
                         simulate_closed_loop)
from rsdac_drake.study.demo import two_link_setup
from rsdac_drake.control.dynamics import ManipulatorDynamics
from rsdac_drake.sim.robots import Mismatch, add_plant, get_robot
from rsdac_drake.sim.uncertainty import SensorNoise

G = 9.81


def spong_arm(q, m1, lc1, I1, m2, lc2, I2):
    """Spong's two-link M(q), G(q) with the given link parameters."""
    links = dict(m1=m1, lc1=lc1, I1=I1, m2=m2, lc2=lc2, I2=I2)
    return spong.mass_matrix(q, **links), spong.gravity(q, G, **links)


def test_mismatch_recipe_matches_the_closed_form_heavier_arm():
    scale, offset, payload, radius = 1.3, 0.05, 0.5, 0.05
    mismatch = Mismatch(mass_scale=scale, com_offset=[offset, 0.0, 0.0],
                        payload_mass=payload, payload_radius=radius,
                        payload_offset=[1.0, 0.0, 0.0], joint_damping=0.7)
    plant, _ = add_plant(DiagramBuilder(), get_robot("two_link").nominal_url,
                         mismatch=mismatch)
    context = plant.CreateDefaultContext()
    from pydrake.multibody.tree import ModelInstanceIndex
    mismatch.apply(plant, context,
                   ModelInstanceIndex(plant.num_model_instances() - 1))
    # Links: 1 kg rods of 1 m (central inertia 1/12) scaled; payload a solid
    # sphere at the tip of link 2, lumped with link 2 by parallel axes.
    m1, lc1, I1 = scale, 0.5 + offset, scale / 12.0
    m_rod, lc_rod, I_rod = scale, 0.5 + offset, scale / 12.0
    m2 = m_rod + payload
    lc2 = (m_rod * lc_rod + payload * 1.0) / m2
    I2 = (I_rod + m_rod * (lc_rod - lc2) ** 2
          + 0.4 * payload * radius**2 + payload * (1.0 - lc2) ** 2)
    dynamics = ManipulatorDynamics(plant, context)
    for q in np.random.default_rng(3).uniform(-np.pi, np.pi, (4, 2)):
        M, Gq = spong_arm(q, m1, lc1, I1, m2, lc2, I2)
        np.testing.assert_allclose(dynamics.mass_matrix(q), M, rtol=1e-10)
        np.testing.assert_allclose(dynamics.gravity(q), Gq, rtol=1e-10,
                                   atol=1e-10)
    for joint in ("joint1", "joint2"):
        assert plant.GetJointByName(joint).default_damping() == 0.7


@pytest.mark.parametrize("field, value", [
    ("mass_scale", 0.0), ("mass_scale", float("nan")),
    ("com_offset", [0.0, 0.0]), ("payload_mass", -1.0),
    ("payload_radius", 0.0), ("joint_damping", -0.1)])
def test_bad_mismatch(field, value):
    with pytest.raises(ValueError, match=f"Mismatch.{field}"):
        Mismatch(**{field: value})


@pytest.fixture(scope="module")
def setup():
    return two_link_setup()


@pytest.fixture(scope="module")
def nominal(setup):
    return load_plant(setup.robot.nominal_url)


def test_sensor_noise_reaches_the_controller_only(setup, nominal):
    params = RdacParams()
    position_std, velocity_std = 1e-3, 1e-2
    log = simulate_closed_loop(
        setup.robot.true_url, RobustAdaptiveController(nominal, params),
        setup.trajectory, duration=0.5, uncertainty=setup.make_uncertainty(),
        initial_error=setup.initial_error,
        sensor_noise=SensorNoise(2, position_std, velocity_std, 1e-3, 7))
    # The controller's e_s is computed from the noisy state; the logged
    # state is the true one. Their difference is the noise: ė_n + μ e_n.
    difference = (log.diagnostics["sliding_variable"]
                  - (log.e_dot + params.mu * log.e))
    expected_std = np.hypot(velocity_std, params.mu * position_std)
    assert np.std(difference) == pytest.approx(expected_std, rel=0.25)


def test_torque_limits_clip_and_are_reported(setup, nominal):
    limits = np.array([30.0, 12.0])
    log = simulate_closed_loop(
        setup.robot.true_url, RobustAdaptiveController(nominal, RdacParams()),
        setup.trajectory, duration=2.0, uncertainty=setup.make_uncertainty(),
        initial_error=setup.initial_error, torque_limits=limits)
    saturated = log.diagnostics["saturated"] > 0.5
    over = np.abs(log.tau) >= limits
    np.testing.assert_array_equal(saturated, over)
    assert saturated.any() and not saturated.all()


class _FallingController(LeafSystem):
    """Zero torque, NaN after t_nan: a controller that lets the arm fall."""

    def __init__(self, n, t_nan=np.inf):
        super().__init__()
        for name, size in (("estimated_state", 2 * n),
                           ("desired_state", 2 * n),
                           ("desired_acceleration", n)):
            self.DeclareVectorInputPort(name, BasicVector(size))
        self.DeclareVectorOutputPort(
            "generalized_force", BasicVector(n),
            lambda context, output: output.SetFromVector(
                np.full(n, np.nan if context.get_time() > t_nan else 0.0)))


def test_divergence_stops_the_run_and_keeps_the_partial_logs(setup):
    log = simulate_closed_loop(
        setup.robot.true_url, _FallingController(2), setup.trajectory,
        duration=5.0, error_cap=0.5)
    assert log.diverged
    assert "exceeded the cap 0.5" in log.divergence_reason
    assert log.t[-1] < 5.0
    assert np.linalg.norm(log.e[-1]) > 0.3  # logs reach the divergence


def test_non_finite_state_is_divergence(setup):
    log = simulate_closed_loop(
        setup.robot.true_url, _FallingController(2, t_nan=0.05),
        setup.trajectory, duration=1.0, error_cap=10.0)
    assert log.diverged and log.t[-1] < 1.0


class _NanSensor(LeafSystem):
    """A sensor that reports NaN (stands in for the sensor_noise block)."""

    def __init__(self, n):
        super().__init__()
        self.DeclareVectorInputPort("state", BasicVector(2 * n))
        self.DeclareVectorOutputPort(
            "noisy_state", BasicVector(2 * n),
            lambda context, output: output.SetFromVector(
                np.full(2 * n, np.nan)))


def test_controller_errors_propagate_without_a_cap(setup, nominal):
    with pytest.raises(RuntimeError, match="estimated_state"):
        simulate_closed_loop(
            setup.robot.true_url,
            RobustAdaptiveController(nominal, RdacParams()),
            setup.trajectory, duration=0.3, sensor_noise=_NanSensor(2))


def test_controller_errors_are_divergence_with_a_cap(setup, nominal):
    log = simulate_closed_loop(
        setup.robot.true_url, RobustAdaptiveController(nominal, RdacParams()),
        setup.trajectory, duration=0.3, sensor_noise=_NanSensor(2),
        error_cap=1.0)
    assert log.diverged and "estimated_state" in log.divergence_reason


def test_progress_is_reported_up_to_the_end(setup, nominal):
    times = []
    simulate_closed_loop(
        setup.robot.true_url, RobustAdaptiveController(nominal, RdacParams()),
        setup.trajectory, duration=0.2, progress=times.append)
    assert times == sorted(times)
    assert times[-1] == pytest.approx(0.2)


def test_meshcat_replay_is_recorded(setup, nominal):
    from pydrake.geometry import Meshcat
    meshcat = Meshcat()
    simulate_closed_loop(
        setup.robot.true_url, RobustAdaptiveController(nominal, RdacParams()),
        setup.trajectory, duration=0.2, meshcat=meshcat, record_meshcat=True)
    html = meshcat.StaticHtml()
    empty = Meshcat().StaticHtml()
    # The replay embeds the scene and its animation frames.
    assert len(html) > len(empty) + 10_000


@pytest.mark.parametrize("bad", [[0.1, 0.2, 0.3], [0.1], [np.nan, 0.0]])
def test_bad_initial_error(setup, nominal, bad):
    with pytest.raises(ValueError, match="initial_error must be 2 finite"):
        simulate_closed_loop(
            setup.robot.true_url,
            RobustAdaptiveController(nominal, RdacParams()),
            setup.trajectory, duration=0.1, initial_error=bad)


def test_divergence_is_checked_at_the_end_of_a_short_run(setup):
    """A run of fewer steps than closed_loop.MONITOR_STEPS still has its
    divergence checked (once, at the end), and progress reaches the end."""
    from rsdac_drake.sim.closed_loop import MONITOR_STEPS
    times = []
    log = simulate_closed_loop(
        setup.robot.true_url, _FallingController(2), setup.trajectory,
        duration=0.004, initial_error=[0.3, 0.0], error_cap=0.1,
        progress=times.append)
    assert log.num_steps < MONITOR_STEPS
    assert log.diverged and "exceeded the cap 0.1" in log.divergence_reason
    assert times == [pytest.approx(0.004)]


def test_monitoring_does_not_change_the_run(setup, nominal):
    """The cap and progress checks only read the context: the same steps
    and bit-identical logs as a run without them; progress is reported in
    order up to the end."""
    logs, times = [], []
    for options in ({}, dict(error_cap=3.0, progress=times.append)):
        logs.append(simulate_closed_loop(
            setup.robot.true_url,
            RobustAdaptiveController(nominal, RdacParams()),
            setup.trajectory, duration=0.5, log_period=7e-3,
            initial_error=setup.initial_error, **options))
    plain, monitored = logs
    assert not monitored.diverged
    assert plain.num_steps == monitored.num_steps
    np.testing.assert_array_equal(plain.t, monitored.t)
    np.testing.assert_array_equal(plain.q, monitored.q)
    np.testing.assert_array_equal(plain.tau, monitored.tau)
    assert len(times) >= 2
    assert times[-1] == pytest.approx(0.5) and times == sorted(times)
