"""UnstructuredUncertainty: T_u = F_v q̇ + F_c tanh(q̇ / v_c) - d(t) and its
output -T_u, evaluated in a Drake context and compared to a hand
computation with the math module; the disturbances d(t), SensorNoise,
TorqueLimiter and effort_limits_of against hand values, sample statistics
and the iiwa's data sheet."""

import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator

from rsdac_drake.sim.robots import get_robot, load_plant
from rsdac_drake.sim.uncertainty import (RandomDisturbance, SensorNoise,
                                     SinusoidalDisturbance, StepDisturbance,
                                     SumOfDisturbances, TorqueLimiter,
                                     UnstructuredUncertainty,
                                     effort_limits_of, sample_index)


def _outputs(system, t, q, v):
    context = system.CreateDefaultContext()
    context.SetTime(t)
    system.GetInputPort("state").FixValue(context, np.concatenate([q, v]))
    return (system.GetOutputPort("uncertainty").Eval(context).copy(),
            system.GetOutputPort("generalized_force").Eval(context).copy())


def _hand_T_u(v, viscous, coulomb, vc, d):
    return [viscous[i] * v[i] + coulomb[i] * math.tanh(v[i] / vc) - d[i]
            for i in range(len(v))]


def test_ports():
    system = UnstructuredUncertainty(3)
    assert system.num_input_ports() == 1
    assert system.GetInputPort("state").size() == 6
    assert system.GetOutputPort("uncertainty").size() == 3
    assert system.GetOutputPort("generalized_force").size() == 3


def test_scalar_gains_no_disturbance():
    system = UnstructuredUncertainty(2, viscous=0.7, coulomb=1.5,
                                     coulomb_velocity=0.1)
    q, v = np.array([0.3, -2.0]), np.array([0.05, -0.4])
    T_u, force = _outputs(system, 1.0, q, v)
    expected = _hand_T_u(v, [0.7, 0.7], [1.5, 1.5], 0.1, [0.0, 0.0])
    # 0.7*0.05 + 1.5*tanh(0.5); 0.7*(-0.4) + 1.5*tanh(-4)
    np.testing.assert_allclose(T_u, expected, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(force, -np.asarray(expected), rtol=1e-14,
                               atol=1e-15)


def test_per_joint_gains_and_disturbance():
    viscous, coulomb, vc = [0.5, 0.0, 2.0], [1.0, 3.0, 0.25], 0.2
    amp, freq, phase, offset = [1.0, 0.5, 2.0], [0.5, 2.0, 1.0], \
        [0.0, 0.3, -1.0], [0.1, 0.0, -0.2]
    system = UnstructuredUncertainty(
        3, viscous=viscous, coulomb=coulomb, coulomb_velocity=vc,
        disturbance=SinusoidalDisturbance(amp, freq, phase, offset))
    q = np.zeros(3)
    v = np.array([0.3, -0.1, 0.02])
    for t in (0.0, 0.37, 2.1):
        d = [offset[i] + amp[i] * math.sin(2 * math.pi * freq[i] * t
                                           + phase[i]) for i in range(3)]
        expected = _hand_T_u(v, viscous, coulomb, vc, d)
        T_u, force = _outputs(system, t, q, v)
        np.testing.assert_allclose(T_u, expected, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(force, -np.asarray(expected), rtol=1e-13,
                                   atol=1e-14)


def test_output_follows_time_and_state_in_one_context():
    """The outputs are recomputed when time or the input changes (no stale
    cache)."""
    system = UnstructuredUncertainty(
        1, viscous=2.0, disturbance=lambda t: np.array([t]))
    context = system.CreateDefaultContext()
    port = system.GetInputPort("state")
    out = system.GetOutputPort("uncertainty")
    port.FixValue(context, [0.0, 1.0])
    context.SetTime(0.0)
    assert out.Eval(context)[0] == pytest.approx(2.0)
    context.SetTime(0.5)
    assert out.Eval(context)[0] == pytest.approx(1.5)
    port.FixValue(context, [0.0, -1.0])
    assert out.Eval(context)[0] == pytest.approx(-2.5)


def test_scalar_disturbance_broadcasts():
    system = UnstructuredUncertainty(2, disturbance=lambda t: 0.25)
    T_u, force = _outputs(system, 0.0, np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(T_u, [-0.25, -0.25])
    np.testing.assert_allclose(force, [0.25, 0.25])


def test_zero_gains_give_zero():
    system = UnstructuredUncertainty(4)
    T_u, force = _outputs(system, 3.0, np.ones(4), np.array([1, -2, 3, -4.]))
    np.testing.assert_array_equal(T_u, np.zeros(4))
    np.testing.assert_array_equal(force, np.zeros(4))


def test_T_u_method_matches_hand():
    system = UnstructuredUncertainty(2, viscous=[1.0, 2.0], coulomb=[0.5, 0.1],
                                     coulomb_velocity=0.5)
    v = np.array([0.25, -1.0])
    np.testing.assert_allclose(
        system.T_u(0.0, v),
        _hand_T_u(v, [1.0, 2.0], [0.5, 0.1], 0.5, [0.0, 0.0]), rtol=1e-14)


@pytest.mark.parametrize("name", ["viscous", "coulomb"])
@pytest.mark.parametrize("value", [-0.1, [1.0, -1.0, 1.0], [1.0, 1.0],
                                   [1.0, 1.0, 1.0, 1.0], float("nan"),
                                   [1.0, float("inf"), 1.0], [[1.0, 1.0, 1.0]]],
                         ids=repr)
def test_bad_gains_raise(name, value):
    with pytest.raises(ValueError, match=name):
        UnstructuredUncertainty(3, **{name: value})


@pytest.mark.parametrize("value", [0.0, -0.05, float("nan"), float("inf")],
                         ids=repr)
def test_bad_coulomb_velocity_raises(value):
    with pytest.raises(ValueError, match="coulomb_velocity"):
        UnstructuredUncertainty(2, coulomb=1.0, coulomb_velocity=value)


# ---------------------------------------------------------------------------
# StepDisturbance, RandomDisturbance, SumOfDisturbances
# ---------------------------------------------------------------------------

def test_step_disturbance_values():
    d = StepDisturbance(1.5, [2.0, -1.0])
    np.testing.assert_array_equal(d(0.0), [0.0, 0.0])
    np.testing.assert_array_equal(d(1.4999), [0.0, 0.0])
    np.testing.assert_array_equal(d(1.5), [2.0, -1.0])   # t ≥ time
    np.testing.assert_array_equal(d(10.0), [2.0, -1.0])
    out = d(2.0)
    out[0] = 99.0                                         # a copy
    np.testing.assert_array_equal(d(2.0), [2.0, -1.0])


def test_step_disturbance_scalar_in_uncertainty_block():
    system = UnstructuredUncertainty(3, disturbance=StepDisturbance(0.2, 4.0))
    T_u, force = _outputs(system, 0.1, np.zeros(3), np.zeros(3))
    np.testing.assert_array_equal(T_u, np.zeros(3))
    T_u, force = _outputs(system, 0.2, np.zeros(3), np.zeros(3))
    np.testing.assert_array_equal(T_u, [-4.0, -4.0, -4.0])   # T_u = -d
    np.testing.assert_array_equal(force, [4.0, 4.0, 4.0])


@pytest.mark.parametrize("kwargs, name", [
    (dict(time=float("nan"), torque=1.0), "time"),
    (dict(time="soon", torque=1.0), "time"),
    (dict(time=True, torque=1.0), "time"),
    (dict(time=0.0, torque=[1.0, float("inf")]), "torque"),
    (dict(time=0.0, torque=[[1.0]]), "torque"),
    (dict(time=0.0, torque=[]), "torque"),
    (dict(time=0.0, torque="big"), "torque")], ids=repr)
def test_step_disturbance_bad_arguments(kwargs, name):
    with pytest.raises(ValueError, match=f"StepDisturbance: {name}"):
        StepDisturbance(**kwargs)


def test_sample_index_lands_on_the_right_interval():
    assert sample_index(0.0, 0.1) == 0
    assert sample_index(0.3, 0.1) == 3        # 0.3 / 0.1 = 2.9999999999999996
    assert sample_index(0.2999, 0.1) == 2
    assert sample_index(0.7 * 3, 0.7) == 3
    assert sample_index(1e-3 * 1000, 1e-3) == 1000


def test_random_disturbance_is_piecewise_constant_and_pure():
    d = RandomDisturbance(std=[1.0, 0.5], seed=7, period=0.01, num_joints=2)
    first = d(0.0)
    assert first.shape == (2,)
    for t in (0.001, 0.005, 0.0099):
        np.testing.assert_array_equal(d(t), first)   # held over the interval
    second = d(0.01)
    assert not np.allclose(second, first)
    # Any order, any instance with the same arguments: the same values.
    times = np.linspace(0.0, 0.5, 37)
    forward = [d(t) for t in times]
    backward = [d(t) for t in times[::-1]][::-1]
    other = RandomDisturbance([1.0, 0.5], 7, 0.01, 2)
    np.testing.assert_array_equal(forward, backward)
    np.testing.assert_array_equal(forward, [other(t) for t in times])
    np.testing.assert_array_equal(d.value_at_index(3), d(0.035))
    # A different seed gives a different signal.
    assert not np.allclose(RandomDisturbance([1.0, 0.5], 8, 0.01, 2)(0.0),
                           first)
    # Before t = 0: nothing.
    np.testing.assert_array_equal(d(-0.5), [0.0, 0.0])


def test_random_disturbance_statistics():
    """Zero mean and the given standard deviation per joint; neighbouring
    intervals uncorrelated (N = 20000 intervals: the tolerances are about
    4 standard errors)."""
    N = 20000
    std = np.array([2.0, 0.1, 0.0])
    d = RandomDisturbance(std, seed=3, period=0.5, num_joints=3)
    values = np.array([d(0.5 * k + 0.25) for k in range(N)])
    np.testing.assert_array_equal(values[:, 2], 0.0)
    se = 4.0 / math.sqrt(N)
    assert abs(values[:, 0].mean()) < 2.0 * se
    assert abs(values[:, 1].mean()) < 0.1 * se
    assert values[:, 0].std() == pytest.approx(2.0, rel=se)
    assert values[:, 1].std() == pytest.approx(0.1, rel=se)
    lag = np.corrcoef(values[1:, 0], values[:-1, 0])[0, 1]
    cross = np.corrcoef(values[:, 0], values[:, 1])[0, 1]
    assert abs(lag) < se and abs(cross) < se


def test_random_disturbance_scalar_std_broadcasts():
    d = RandomDisturbance(0.3, seed=0, period=1.0, num_joints=4)
    np.testing.assert_array_equal(d.std, np.full(4, 0.3))
    assert d(0.5).shape == (4,)


@pytest.mark.parametrize("kwargs, name", [
    (dict(std=-1.0), "std"), (dict(std=[1.0, 1.0, 1.0]), "std"),
    (dict(std=float("nan")), "std"), (dict(seed=-1), "seed"),
    (dict(seed=1.5), "seed"), (dict(period=0.0), "period"),
    (dict(period=float("inf")), "period"), (dict(num_joints=0), "num_joints"),
    (dict(num_joints=2.0), "num_joints")], ids=repr)
def test_random_disturbance_bad_arguments(kwargs, name):
    args = dict(std=1.0, seed=0, period=0.01, num_joints=2)
    args.update(kwargs)
    with pytest.raises(ValueError, match=f"RandomDisturbance: {name}"):
        RandomDisturbance(**args)


def test_sum_of_disturbances():
    d = SumOfDisturbances(StepDisturbance(1.0, [1.0, 2.0]),
                          SinusoidalDisturbance([0.5, 0.25], [1.0, 2.0]),
                          lambda t: 0.125)
    for t in (0.0, 0.3, 1.0, 1.7):
        step = [1.0, 2.0] if t >= 1.0 else [0.0, 0.0]
        expected = [step[0] + 0.5 * math.sin(2 * math.pi * t) + 0.125,
                    step[1] + 0.25 * math.sin(4 * math.pi * t) + 0.125]
        np.testing.assert_allclose(d(t), expected, rtol=1e-14, atol=1e-15)
    system = UnstructuredUncertainty(2, disturbance=d)
    T_u, _ = _outputs(system, 1.7, np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(T_u, -d(1.7), rtol=1e-14)


def test_sum_of_disturbances_bad_arguments():
    with pytest.raises(ValueError, match="at least one"):
        SumOfDisturbances()
    with pytest.raises(ValueError, match="argument 1 must be a callable"):
        SumOfDisturbances(lambda t: 0.0, 3.0)


# ---------------------------------------------------------------------------
# SensorNoise
# ---------------------------------------------------------------------------
def _noisy(system, t, x):
    context = system.CreateDefaultContext()
    context.SetTime(t)
    system.GetInputPort("state").FixValue(context, np.asarray(x, float))
    return (np.array(system.GetOutputPort("noisy_state").Eval(context)),
            np.array(system.GetOutputPort("noise").Eval(context)))


def test_sensor_noise_ports_and_sum():
    system = SensorNoise(3, position_std=0.01, velocity_std=0.1,
                         period=1e-3, seed=4)
    assert system.num_joints == 3
    assert system.GetInputPort("state").size() == 6
    assert system.GetOutputPort("noisy_state").size() == 6
    assert system.GetOutputPort("noise").size() == 6
    x = np.arange(6.0)
    noisy, noise = _noisy(system, 0.0123, x)
    np.testing.assert_array_equal(noisy, x + noise)
    np.testing.assert_array_equal(noise, system.noise(0.0123))
    assert np.all(noise != 0.0)


def test_sensor_noise_piecewise_constant_and_pure():
    system = SensorNoise(2, 0.01, 0.1, period=0.002, seed=1)
    base = system.noise(0.004)
    for t in (0.0041, 0.0059, 0.0059999):
        np.testing.assert_array_equal(system.noise(t), base)
    assert not np.allclose(system.noise(0.006), base)
    # Same time, different contexts or instances: the same noise.
    twin = SensorNoise(2, 0.01, 0.1, period=0.002, seed=1)
    for t in (0.0, 0.0031, 0.5, 0.0031):
        np.testing.assert_array_equal(_noisy(system, t, np.zeros(4))[1],
                                      twin.noise(t))
    np.testing.assert_array_equal(system.noise(-1.0), np.zeros(4))


def test_sensor_noise_statistics_per_channel():
    N = 20000
    system = SensorNoise(2, position_std=[0.01, 0.0],
                         velocity_std=[0.5, 2.0], period=1.0, seed=11)
    noise = np.array([system.noise(k + 0.5) for k in range(N)])
    np.testing.assert_array_equal(noise[:, 1], 0.0)
    se = 4.0 / math.sqrt(N)
    for column, std in ((0, 0.01), (2, 0.5), (3, 2.0)):
        assert abs(noise[:, column].mean()) < std * se
        assert noise[:, column].std() == pytest.approx(std, rel=se)
    # Independent of a RandomDisturbance given the same seed.
    d = RandomDisturbance([1.0, 1.0], seed=11, period=1.0, num_joints=2)
    values = np.array([d(k + 0.5) for k in range(N)])
    assert abs(np.corrcoef(values[:, 0], noise[:, 0])[0, 1]) < se


def test_sensor_noise_integrates_deterministically():
    """An integrator fed through the block: the run is reproducible and
    integrates the held values, h Σ_k n_k."""
    h, T = 0.01, 0.2

    def run():
        builder = DiagramBuilder()
        source = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
        noise = builder.AddSystem(SensorNoise(1, 0.3, 0.7, period=h, seed=2))
        integrator = builder.AddSystem(Integrator(2))
        builder.Connect(source.get_output_port(), noise.GetInputPort("state"))
        builder.Connect(noise.GetOutputPort("noisy_state"),
                        integrator.get_input_port())
        diagram = builder.Build()
        simulator = Simulator(diagram)
        simulator.get_mutable_integrator().set_target_accuracy(1e-10)
        simulator.AdvanceTo(T)
        context = integrator.GetMyContextFromRoot(simulator.get_context())
        return context.get_continuous_state_vector().CopyToVector(), noise

    first, noise = run()
    second, _ = run()
    np.testing.assert_array_equal(first, second)
    expected = h * sum(noise.noise(k * h + 0.5 * h) for k in range(20))
    np.testing.assert_allclose(first, expected, rtol=1e-6, atol=1e-9)


def test_sensor_noise_zero_std_is_exact():
    system = SensorNoise(2)
    x = np.array([0.1, -0.2, 0.3, -0.4])
    np.testing.assert_array_equal(_noisy(system, 0.37, x)[0], x)


@pytest.mark.parametrize("kwargs, name", [
    (dict(num_joints=0), "num_joints"), (dict(position_std=-0.1),
                                         "position_std"),
    (dict(position_std=[0.1, 0.1, 0.1]), "position_std"),
    (dict(velocity_std=float("nan")), "velocity_std"),
    (dict(period=0.0), "period"), (dict(period=-1e-3), "period"),
    (dict(seed=-3), "seed")], ids=repr)
def test_sensor_noise_bad_arguments(kwargs, name):
    args = dict(num_joints=2)
    args.update(kwargs)
    with pytest.raises(ValueError, match=f"SensorNoise: {name}"):
        SensorNoise(**args)


# ---------------------------------------------------------------------------
# TorqueLimiter and effort_limits_of
# ---------------------------------------------------------------------------
def _limited(system, tau):
    context = system.CreateDefaultContext()
    system.GetInputPort("generalized_force").FixValue(context,
                                                      np.asarray(tau, float))
    return (np.array(system.GetOutputPort("generalized_force").Eval(context)),
            np.array(system.GetOutputPort("saturated").Eval(context)))


def test_torque_limiter_clips_per_joint():
    system = TorqueLimiter([10.0, 2.0, float("inf")])
    assert system.num_joints == 3
    np.testing.assert_array_equal(system.effort_limits, [10.0, 2.0, np.inf])
    assert system.GetInputPort("generalized_force").size() == 3
    assert system.GetOutputPort("generalized_force").size() == 3
    assert system.GetOutputPort("saturated").size() == 3
    out, sat = _limited(system, [12.5, -1.5, -1e9])
    np.testing.assert_array_equal(out, [10.0, -1.5, -1e9])
    np.testing.assert_array_equal(sat, [1.0, 0.0, 0.0])
    out, sat = _limited(system, [-10.0, -2.5, 3.0])
    np.testing.assert_array_equal(out, [-10.0, -2.0, 3.0])
    np.testing.assert_array_equal(sat, [0.0, 1.0, 0.0])   # at the limit: no
    out, sat = _limited(system, [float("inf"), 0.0, 0.0])
    np.testing.assert_array_equal(out, [10.0, 0.0, 0.0])
    np.testing.assert_array_equal(sat, [1.0, 0.0, 0.0])


def test_torque_limiter_nan_raises():
    system = TorqueLimiter([1.0, 1.0])
    context = system.CreateDefaultContext()
    system.GetInputPort("generalized_force").FixValue(context,
                                                      [0.0, float("nan")])
    with pytest.raises(RuntimeError, match="'generalized_force'"):
        system.GetOutputPort("generalized_force").Eval(context)


@pytest.mark.parametrize("limits", [[], [1.0, 0.0], [1.0, -2.0],
                                    [float("nan")], 5.0, [[1.0, 2.0]],
                                    "high"], ids=repr)
def test_torque_limiter_bad_limits(limits):
    with pytest.raises(ValueError, match="TorqueLimiter: effort_limits"):
        TorqueLimiter(limits)


def test_effort_limits_of_shipped_robots():
    two_link = load_plant(get_robot("two_link").nominal_url)
    np.testing.assert_array_equal(effort_limits_of(two_link), [200.0, 200.0])
    # KUKA LBR iiwa 14 R820 joint torque limits (N m), from its data sheet.
    iiwa = load_plant(get_robot("iiwa14").nominal_url)
    np.testing.assert_array_equal(effort_limits_of(iiwa),
                                  [320, 320, 176, 176, 110, 40, 40])


def test_effort_limits_of_follows_the_joints_not_the_actuators():
    plant = MultibodyPlant(0.0)
    joints = []
    parent = plant.world_frame()
    for i in range(3):
        body = plant.AddRigidBody(f"link{i}", SpatialInertia.SolidBoxWithMass(
            1.0, 1.0, 0.1, 0.1))
        joints.append(plant.AddJoint(RevoluteJoint(
            f"joint{i}", parent, body.body_frame(), [0.0, 0.0, 1.0])))
        parent = body.body_frame()
    # Actuators declared in the order 2, 0; joint 1 has none.
    plant.AddJointActuator("motor2", joints[2], 30.0)
    plant.AddJointActuator("motor0", joints[0], 10.0)
    with pytest.raises(ValueError, match="not finalized"):
        effort_limits_of(plant)
    plant.Finalize()
    np.testing.assert_array_equal(effort_limits_of(plant),
                                  [10.0, np.inf, 30.0])


# ---------------------------------------------------------------------------
# The C++ form of UnstructuredUncertainty against the closed form
# ---------------------------------------------------------------------------
def test_block_matches_closed_form_for_every_disturbance_kind():
    """Sinusoids with offsets, a step (at and around its time), a seeded
    random torque and a user's function, summed: the block's outputs equal
    the hand formula and T_u() at many times and velocities."""
    n = 3
    viscous, coulomb, vc = [0.5, 0.0, 2.0], [1.0, 3.0, 0.0], 0.2
    sine = SinusoidalDisturbance([1.0, 0.5, 2.0], [0.5, 2.0, 1.0],
                                 [0.0, 0.3, -1.0], [0.1, 0.0, -0.2])
    step = StepDisturbance(0.75, [2.0, -1.0, 0.5])
    random = RandomDisturbance(0.8, seed=4, period=0.1, num_joints=n)
    d = SumOfDisturbances(sine, SumOfDisturbances(step, random),
                          lambda t: 0.125 * t, SinusoidalDisturbance(0.3, 3.0))
    system = UnstructuredUncertainty(n, viscous=viscous, coulomb=coulomb,
                                     coulomb_velocity=vc, disturbance=d)
    assert system.python_parts == 1
    rng = np.random.default_rng(7)
    context = system.CreateDefaultContext()
    for t in (0.0, 0.3, 0.75 - 1e-12, 0.75, 0.9, 1.234, 7.5, -0.5):
        v = rng.normal(0.0, 0.3, n)
        context.SetTime(t)
        system.GetInputPort("state").FixValue(context, np.concatenate(
            [rng.normal(size=n), v]))
        by_hand = [
            sine.offset[i] + sine.amplitude[i] * math.sin(
                2 * math.pi * sine.frequency[i] * t + sine.phase[i])
            + (step.torque[i] if t >= 0.75 else 0.0) + random(t)[i]
            + 0.125 * t + 0.3 * math.sin(2 * math.pi * 3.0 * t)
            for i in range(n)]
        expected = _hand_T_u(v, viscous, coulomb, vc, by_hand)
        T_u = system.GetOutputPort("uncertainty").Eval(context)
        force = system.GetOutputPort("generalized_force").Eval(context)
        np.testing.assert_allclose(T_u, expected, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(T_u, system.T_u(t, v), rtol=1e-13,
                                   atol=1e-14)
        np.testing.assert_array_equal(force, -T_u)
        np.testing.assert_allclose(system.torque(context), T_u, rtol=0)


def test_block_is_all_cpp_for_sinusoids_and_steps():
    system = UnstructuredUncertainty(
        2, viscous=1.0, coulomb=2.0, disturbance=SumOfDisturbances(
            SinusoidalDisturbance(1.0, 0.5), StepDisturbance(-2.0, [1, 2])))
    assert system.python_parts == 0
    T_u, _ = _outputs(system, -2.5, np.zeros(2), np.array([0.1, -0.3]))
    np.testing.assert_allclose(T_u, system.T_u(-2.5, np.array([0.1, -0.3])),
                               rtol=1e-14)


def test_block_rejects_a_disturbance_of_the_wrong_size():
    with pytest.raises(ValueError, match="SinusoidalDisturbance's amplitude"):
        UnstructuredUncertainty(3, disturbance=SinusoidalDisturbance(
            [1.0, 2.0], 0.5))
    with pytest.raises(ValueError, match="StepDisturbance's torque"):
        UnstructuredUncertainty(3, disturbance=StepDisturbance(0.0, [1, 2]))
