"""Desired trajectories: derivatives against finite differences and
closed-form polynomials, and the Drake source system."""

import math

import numpy as np
import pytest
from pydrake.trajectories import PiecewisePolynomial

from rsdac_drake.trajectories import (DesiredTrajectorySource,
                                      DrakeTrajectory, SinusoidalTrajectory)


def _central(f, t, h):
    return (f(t + h) - f(t - h)) / (2.0 * h)


def _check_derivatives(traj, times, h=1e-5, rtol=1e-7):
    """q̇ vs a central difference of q, q̈ vs one of q̇ and vs the second
    difference of q."""
    q = lambda t: traj.eval(t)[0]  # noqa: E731
    v = lambda t: traj.eval(t)[1]  # noqa: E731
    for t in times:
        _, v_t, a_t = traj.eval(t)
        scale_v = 1.0 + np.linalg.norm(v_t)
        scale_a = 1.0 + np.linalg.norm(a_t)
        assert np.linalg.norm(_central(q, t, h) - v_t) <= rtol * scale_v
        assert np.linalg.norm(_central(v, t, h) - a_t) <= rtol * scale_a
        second = (q(t + 1e-4) - 2 * q(t) + q(t - 1e-4)) / 1e-8
        assert np.linalg.norm(second - a_t) <= 1e-5 * scale_a


# ---- SinusoidalTrajectory ---------------------------------------------------
def test_sinusoidal_single_component_matches_formula():
    q0, A, f, phi = [0.1, -0.2], [0.5, 0.3], [0.25, 1.0], [0.0, 0.7]
    traj = SinusoidalTrajectory(q0, A, f, phi)
    assert traj.num_joints == 2
    for t in (0.0, 0.3, 1.7):
        q, _, _ = traj.eval(t)
        expected = [q0[i] + A[i] * math.sin(2 * math.pi * f[i] * t + phi[i])
                    for i in range(2)]
        np.testing.assert_allclose(q, expected, rtol=1e-14, atol=1e-15)


def test_sinusoidal_derivatives_single_component():
    traj = SinusoidalTrajectory([0.1, -0.2, 0.0], [0.5, 0.3, 1.0],
                                [0.25, 1.0, 0.1], [0.0, 0.7, -1.0])
    _check_derivatives(traj, [0.0, 0.31, 1.7, 4.2])


def test_sinusoidal_derivatives_sum_of_components():
    amplitude = [[0.5, 0.3, 0.2], [0.1, -0.2, 0.4]]
    frequency = [[0.2, 0.5, 0.1], [1.3, 0.8, 0.35]]
    phase = [[0.0, 1.0, 2.0], [0.5, -0.5, 0.25]]
    traj = SinusoidalTrajectory([0.0, 0.5, -0.5], amplitude, frequency, phase)
    assert traj.num_joints == 3
    _check_derivatives(traj, [0.0, 0.123, 2.5, 7.9])
    q, _, _ = traj.eval(0.8)
    expected = [[0.0, 0.5, -0.5][j] + sum(
        amplitude[k][j] * math.sin(2 * math.pi * frequency[k][j] * 0.8
                                   + phase[k][j]) for k in range(2))
        for j in range(3)]
    np.testing.assert_allclose(q, expected, rtol=1e-14, atol=1e-15)


def test_sinusoidal_bounds():
    amplitude = [[0.5, 0.3], [0.1, 0.2]]
    frequency = [[0.2, 0.5], [1.0, 0.5]]
    traj = SinusoidalTrajectory([0.0, 0.0], amplitude, frequency)
    w = [[2 * math.pi * f for f in row] for row in frequency]
    d2 = sum(math.hypot(amplitude[k][0] * w[k][0], amplitude[k][1] * w[k][1])
             for k in range(2))
    d3 = sum(math.hypot(amplitude[k][0] * w[k][0] ** 2,
                        amplitude[k][1] * w[k][1] ** 2) for k in range(2))
    assert traj.bounds() == pytest.approx((d2, d3), rel=1e-14)
    # They really bound ‖q̇_d‖ and ‖q̈_d‖ on a dense grid.
    for t in np.linspace(0.0, 10.0, 201):
        _, v, a = traj.eval(t)
        assert np.linalg.norm(v) <= d2 * (1 + 1e-12)
        assert np.linalg.norm(a) <= d3 * (1 + 1e-12)


@pytest.mark.parametrize("kwargs", [
    dict(q0=[0, 0], amplitude=[1, 1, 1], frequency=[1, 1]),
    dict(q0=[0, 0], amplitude=[1, 1], frequency=[1, 1, 1]),
    dict(q0=[0, 0], amplitude=[1, 1], frequency=[1, 1], phase=[0, 0, 0]),
    dict(q0=[0, 0], amplitude=[[1, 1], [1, 1]], frequency=[1, 1]),
    dict(q0=[0, 0], amplitude=[1, float("nan")], frequency=[1, 1]),
    dict(q0=[0, 0], amplitude=[1, 1], frequency=[1, float("inf")]),
], ids=["amplitude", "frequency", "phase", "components", "nan", "inf"])
def test_sinusoidal_bad_inputs_raise(kwargs):
    with pytest.raises(ValueError, match="SinusoidalTrajectory"):
        SinusoidalTrajectory(**kwargs)


# ---- DrakeTrajectory --------------------------------------------------------
# q(t) = c0 + c1 t + c2 t² + c3 t³ per joint: a cubic Hermite spline through
# its samples and slopes reproduces it exactly.
COEFFS = np.array([[0.1, -0.5, 0.3, 0.2],
                   [-0.2, 1.0, -0.4, 0.05]])


def _poly(t):
    c = COEFFS
    return (c[:, 0] + c[:, 1] * t + c[:, 2] * t**2 + c[:, 3] * t**3,
            c[:, 1] + 2 * c[:, 2] * t + 3 * c[:, 3] * t**2,
            2 * c[:, 2] + 6 * c[:, 3] * t)


def test_drake_trajectory_matches_cubic_polynomial():
    breaks = [0.0, 0.7, 1.5, 2.0]
    samples = np.column_stack([_poly(t)[0] for t in breaks])
    slopes = np.column_stack([_poly(t)[1] for t in breaks])
    traj = DrakeTrajectory(
        PiecewisePolynomial.CubicHermite(breaks, samples, slopes))
    assert traj.num_joints == 2
    for t in (0.0, 0.2, 0.7, 1.1, 1.9, 2.0):
        for got, expected in zip(traj.eval(t), _poly(t)):
            assert got.shape == (2,)
            np.testing.assert_allclose(got, expected, rtol=1e-10,
                                       atol=1e-10)


def test_drake_trajectory_spline_finite_differences():
    breaks = np.array([0.0, 0.5, 1.2, 2.0, 3.0])
    knots = np.array([[0.0, 0.4, -0.3, 0.8, 0.1],
                      [1.0, 0.2, 0.5, -0.6, 0.0],
                      [0.0, -1.0, 0.3, 0.3, 0.9]])
    spline = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        breaks, knots, np.zeros(3), np.zeros(3))
    traj = DrakeTrajectory(spline)
    assert traj.num_joints == 3
    # Inside segments (the third derivative jumps at breaks).
    _check_derivatives(traj, [0.25, 0.9, 1.6, 2.5])
    # Interpolation and the clamped end slopes.
    for i, t in enumerate(breaks):
        np.testing.assert_allclose(traj.eval(t)[0], knots[:, i], atol=1e-12)
    np.testing.assert_allclose(traj.eval(0.0)[1], 0.0, atol=1e-12)
    np.testing.assert_allclose(traj.eval(3.0)[1], 0.0, atol=1e-12)


def test_drake_trajectory_rejects_matrix_value():
    with pytest.raises(ValueError, match="column"):
        DrakeTrajectory(PiecewisePolynomial(np.ones((2, 2))))


# ---- DesiredTrajectorySource ------------------------------------------------
def test_source_outputs_eval_at_context_time():
    traj = SinusoidalTrajectory([0.1, -0.2, 0.3], [0.5, 0.3, 0.2],
                                [0.25, 1.0, 0.5], [0.0, 0.7, 1.0])
    source = DesiredTrajectorySource(traj)
    assert source.trajectory is traj
    assert source.num_input_ports() == 0
    state = source.GetOutputPort("desired_state")
    accel = source.GetOutputPort("desired_acceleration")
    assert (state.size(), accel.size()) == (6, 3)
    context = source.CreateDefaultContext()
    for t in (0.0, 0.4, 1.3, 0.4):  # same context: output tracks time
        context.SetTime(t)
        q = [traj.q0[j] + traj.amplitude[0, j] * math.sin(
            traj.omega[0, j] * t + traj.phase[0, j]) for j in range(3)]
        v = [traj.amplitude[0, j] * traj.omega[0, j] * math.cos(
            traj.omega[0, j] * t + traj.phase[0, j]) for j in range(3)]
        a = [-traj.amplitude[0, j] * traj.omega[0, j] ** 2 * math.sin(
            traj.omega[0, j] * t + traj.phase[0, j]) for j in range(3)]
        np.testing.assert_allclose(state.Eval(context), q + v, rtol=1e-13,
                                   atol=1e-14)
        np.testing.assert_allclose(accel.Eval(context), a, rtol=1e-13,
                                   atol=1e-14)


def test_source_with_drake_trajectory():
    breaks = [0.0, 1.0, 2.0]
    samples = np.column_stack([_poly(t)[0] for t in breaks])
    slopes = np.column_stack([_poly(t)[1] for t in breaks])
    source = DesiredTrajectorySource(DrakeTrajectory(
        PiecewisePolynomial.CubicHermite(breaks, samples, slopes)))
    context = source.CreateDefaultContext()
    context.SetTime(1.25)
    q, v, a = _poly(1.25)
    np.testing.assert_allclose(
        source.GetOutputPort("desired_state").Eval(context),
        np.concatenate([q, v]), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(
        source.GetOutputPort("desired_acceleration").Eval(context), a,
        rtol=1e-10, atol=1e-10)
