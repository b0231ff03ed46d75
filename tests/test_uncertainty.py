"""UnstructuredUncertainty: T_u = F_v q̇ + F_c tanh(q̇ / v_c) - d(t) and its
output -T_u, evaluated in a Drake context and compared to a hand
computation with the math module."""

import math

import numpy as np
import pytest

from rsdac_drake.uncertainty import (SinusoidalDisturbance,
                                     UnstructuredUncertainty)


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
