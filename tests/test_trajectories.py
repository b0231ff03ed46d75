"""Desired trajectories: derivatives against finite differences and
closed-form polynomials, the minimum-jerk quintic against hand values, the
tabulated spline against a cubic it must reproduce, CSV files, and the Drake
source system."""

import math

import numpy as np
import pytest
from pydrake.trajectories import PiecewisePolynomial

from rsdac_drake.sim.trajectories import (DesiredTrajectorySource,
                                      DrakeTrajectory, MinimumJerkTrajectory,
                                      SinusoidalTrajectory,
                                      TabulatedTrajectory)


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


# ---- MinimumJerkTrajectory --------------------------------------------------
WAYPOINTS = np.array([[0.0, 1.0, -0.5],
                      [0.8, 0.2, -0.5],
                      [-0.4, 0.6, 0.3]])
DURATIONS = [1.5, 0.75]


def test_minimum_jerk_waypoints_at_rest():
    traj = MinimumJerkTrajectory(WAYPOINTS, DURATIONS, start_time=0.5)
    assert traj.num_joints == 3
    np.testing.assert_allclose(traj.breaks, [0.5, 2.0, 2.75])
    assert (traj.start_time, traj.end_time) == (0.5, 2.75)
    for j, t in enumerate(traj.breaks):
        q, v, a = traj.eval(t)
        np.testing.assert_allclose(q, WAYPOINTS[j], rtol=0, atol=1e-15)
        np.testing.assert_allclose(v, 0.0, atol=1e-14)
        np.testing.assert_allclose(a, 0.0, atol=1e-13)
    # Just inside each end of every segment: continuous (C²) joins.
    for j, t in enumerate(traj.breaks):
        for side in (-1e-7, 1e-7):
            q, v, a = traj.eval(t + side)
            np.testing.assert_allclose(q, WAYPOINTS[j], atol=1e-12)
            np.testing.assert_allclose(v, 0.0, atol=1e-10)
            np.testing.assert_allclose(a, 0.0, atol=1e-4)
    # Held before the start and after the end.
    for t, j in ((-3.0, 0), (0.0, 0), (3.0, -1), (100.0, -1)):
        q, v, a = traj.eval(t)
        np.testing.assert_array_equal(q, WAYPOINTS[j])
        np.testing.assert_array_equal(v, np.zeros(3))
        np.testing.assert_array_equal(a, np.zeros(3))


def test_minimum_jerk_closed_form_values():
    """At s = 1/2: the midpoint, the peak speed 15/8 Δ/T, zero acceleration;
    at s = 1/4: 10/64 - 15/256 + 6/1024 = 0.103515625 of the way, speed
    (30/16 - 60/64 + 30/256) Δ/T = 1.0546875 Δ/T and acceleration
    (60/4 - 180/16 + 120/64) Δ/T² = 5.625 Δ/T²."""
    traj = MinimumJerkTrajectory([[1.0], [3.0]], 2.0)
    q, v, a = traj.eval(1.0)
    assert (q[0], v[0], a[0]) == pytest.approx((2.0, 15 / 8, 0.0), abs=1e-14)
    q, v, a = traj.eval(0.5)
    assert q[0] == pytest.approx(1.0 + 2.0 * 0.103515625, abs=1e-14)
    assert v[0] == pytest.approx(2.0 * 1.0546875 / 2.0, abs=1e-14)
    assert a[0] == pytest.approx(2.0 * 5.625 / 4.0, abs=1e-14)
    # The speed peaks at the midpoint.
    speeds = [traj.eval(t)[1][0] for t in np.linspace(0.0, 2.0, 401)]
    assert max(speeds) == pytest.approx(15 / 8, abs=1e-14)


def test_minimum_jerk_derivatives_finite_differences():
    traj = MinimumJerkTrajectory(WAYPOINTS, DURATIONS)
    _check_derivatives(traj, [0.1, 0.6, 1.2, 1.6, 2.0, 2.2])


def test_minimum_jerk_scalar_duration_and_source():
    traj = MinimumJerkTrajectory([[0.0, 0.0], [1.0, -1.0], [0.0, 0.0]], 0.5)
    np.testing.assert_allclose(traj.durations, [0.5, 0.5])
    source = DesiredTrajectorySource(traj)
    context = source.CreateDefaultContext()
    context.SetTime(0.25)
    q, v, a = traj.eval(0.25)
    np.testing.assert_allclose(q, [0.5, -0.5], atol=1e-15)
    np.testing.assert_allclose(
        source.GetOutputPort("desired_state").Eval(context),
        np.concatenate([q, v]))
    np.testing.assert_allclose(
        source.GetOutputPort("desired_acceleration").Eval(context), a)


@pytest.mark.parametrize("waypoints, durations, match", [
    ([0.0, 1.0], 1.0, "shape"),
    ([[0.0, 1.0]], 1.0, "at least 2 waypoints"),
    ([[0.0], [np.nan]], 1.0, "finite"),
    ([[0.0], [1.0], [2.0]], [1.0], "2 numbers"),
    ([[0.0], [1.0]], 0.0, "> 0"),
    ([[0.0], [1.0]], -1.0, "> 0"),
    ([[0.0], [1.0]], np.inf, "> 0"),
    ([[0.0], [1.0]], "long", "numbers"),
], ids=["flat", "one", "nan", "durations", "zero", "negative", "inf",
        "text"])
def test_minimum_jerk_bad_inputs(waypoints, durations, match):
    with pytest.raises(ValueError, match=f"MinimumJerkTrajectory.*{match}"):
        MinimumJerkTrajectory(waypoints, durations)


def test_minimum_jerk_bad_start_time():
    with pytest.raises(ValueError, match="start_time"):
        MinimumJerkTrajectory([[0.0], [1.0]], 1.0, start_time=float("nan"))


# ---- TabulatedTrajectory ----------------------------------------------------
TIMES = np.array([0.0, 0.4, 0.7, 1.5, 2.0, 2.2])


def test_tabulated_reproduces_a_cubic_exactly():
    """A not-a-knot cubic spline through samples of a cubic is that cubic;
    so is a clamped one given its true end slopes."""
    samples = np.array([_poly(t)[0] for t in TIMES])
    tables = [TabulatedTrajectory(TIMES, samples),
              TabulatedTrajectory(TIMES, samples,
                                  start_velocity=_poly(TIMES[0])[1],
                                  end_velocity=_poly(TIMES[-1])[1])]
    for traj in tables:
        assert traj.num_joints == 2
        assert (traj.start_time, traj.end_time) == (0.0, 2.2)
        for t in np.linspace(0.0, 2.2, 23):
            for got, expected in zip(traj.eval(t), _poly(t)):
                np.testing.assert_allclose(got, expected, rtol=1e-9,
                                           atol=1e-9)


def test_tabulated_is_c2_with_exact_derivatives():
    knots = np.array([[0.0, 1.0], [0.4, 0.2], [-0.3, 0.5], [0.8, -0.6],
                      [0.1, 0.0], [0.0, 0.3]])
    traj = TabulatedTrajectory(TIMES, knots)
    for i, t in enumerate(TIMES):
        np.testing.assert_allclose(traj.eval(t)[0], knots[i], atol=1e-12)
    for t in TIMES[1:-1]:           # q̇, q̈ continuous across the knots
        left, right = traj.eval(t - 1e-9), traj.eval(t + 1e-9)
        np.testing.assert_allclose(left[1], right[1], atol=1e-6)
        np.testing.assert_allclose(left[2], right[2], atol=1e-6)
    _check_derivatives(traj, [0.2, 0.55, 1.0, 1.8, 2.1])


def test_tabulated_clamped_at_rest_and_hold_outside():
    knots = np.array([0.0, 0.5, 1.0, 0.5])           # one joint, flat array
    traj = TabulatedTrajectory([0.0, 1.0, 2.0, 3.0], knots,
                               start_velocity=0.0, end_velocity=0.0)
    assert traj.num_joints == 1
    np.testing.assert_allclose(traj.eval(0.0)[1], [0.0], atol=1e-12)
    np.testing.assert_allclose(traj.eval(3.0)[1], [0.0], atol=1e-12)
    for t, q in ((-1.0, 0.0), (4.0, 0.5)):
        got = traj.eval(t)
        np.testing.assert_array_equal(got[0], [q])
        np.testing.assert_array_equal(got[1], [0.0])
        np.testing.assert_array_equal(got[2], [0.0])


@pytest.mark.parametrize("kwargs, match", [
    (dict(times=[0.0, 1.0], positions=[0.0, 1.0]), "at least 3"),
    (dict(times=[0.0, 1.0, 1.0], positions=[0.0, 1.0, 2.0]),
     "strictly increasing; sample 2"),
    (dict(times=[0.0, 2.0, 1.0], positions=[0.0, 1.0, 2.0]),
     "strictly increasing"),
    (dict(times=[0.0, 1.0, 2.0], positions=[0.0, np.nan, 2.0]),
     "positions has a non-finite value at sample 1"),
    (dict(times=[0.0, np.inf, 2.0], positions=[0.0, 1.0, 2.0]),
     "times has a non-finite"),
    (dict(times=[0.0, 1.0, 2.0], positions=[[0.0, 1.0]] * 2), "shape"),
    (dict(times=[[0.0, 1.0, 2.0]], positions=[0.0, 1.0, 2.0]), "flat"),
    (dict(times=[0.0, 1.0, 2.0], positions=[0.0, 1.0, 2.0],
          start_velocity=0.0), "both"),
    (dict(times=[0.0, 1.0, 2.0], positions=[0.0, 1.0, 2.0],
          start_velocity=[0.0, 0.0], end_velocity=0.0), "start_velocity"),
], ids=["few", "repeat", "decrease", "nan", "inf", "shape", "times2d",
        "one_end", "end_size"])
def test_tabulated_bad_inputs(kwargs, match):
    with pytest.raises(ValueError, match=f"TabulatedTrajectory.*{match}"):
        TabulatedTrajectory(**kwargs)


# ---- TabulatedTrajectory CSV ------------------------------------------------
def _write(path, text):
    path.write_text(text)
    return path


def test_csv_with_header_matches_hand_table(tmp_path):
    path = _write(tmp_path / "traj.csv",
                  "# a comment line\n"
                  "t, q1, q2\n"
                  "0.0, 0.0, 1.0\n"
                  "\n"
                  "0.5, 0.25, 0.5\n"
                  "1.0, 1.0, 0.0\n"
                  "2.0, 0.0, 0.0\n")
    traj = TabulatedTrajectory.from_csv(path)
    assert traj.num_joints == 2
    np.testing.assert_array_equal(traj.times, [0.0, 0.5, 1.0, 2.0])
    np.testing.assert_array_equal(traj.positions, [[0.0, 1.0], [0.25, 0.5],
                                                   [1.0, 0.0], [0.0, 0.0]])
    np.testing.assert_allclose(traj.eval(0.5)[0], [0.25, 0.5], atol=1e-14)


def test_csv_without_header_and_with_kwargs(tmp_path):
    path = _write(tmp_path / "plain.csv", "0,0\n1,1\n2,0\n")
    traj = TabulatedTrajectory.from_csv(str(path), start_velocity=0.0,
                                        end_velocity=0.0)
    assert traj.num_joints == 1
    np.testing.assert_allclose(traj.eval(0.0)[1], [0.0], atol=1e-12)
    np.testing.assert_allclose(traj.eval(1.0)[0], [1.0], atol=1e-14)


def test_csv_round_trip(tmp_path):
    """Samples of a sinusoid, written and read back: identical tables and
    identical trajectories."""
    times = np.linspace(0.0, 2.0, 41)
    sine = SinusoidalTrajectory([0.1, -0.2, 0.3], [0.5, 0.3, 0.2],
                                [0.25, 1.0, 0.5], [0.0, 0.7, 1.0])
    samples = np.array([sine.eval(t)[0] for t in times])
    table = TabulatedTrajectory(times, samples)
    path = tmp_path / "sine.csv"
    table.to_csv(path)
    assert path.read_text().splitlines()[0] == "t,q1,q2,q3"
    back = TabulatedTrajectory.from_csv(path)
    np.testing.assert_array_equal(back.times, table.times)
    np.testing.assert_array_equal(back.positions, table.positions)
    for t in (0.0, 0.33, 1.0, 1.99):
        for a, b in zip(back.eval(t), table.eval(t)):
            np.testing.assert_array_equal(a, b)
    # And the spline is close to the sinusoid it samples (h = 0.05 s).
    for t in np.linspace(0.0, 2.0, 17):
        np.testing.assert_allclose(back.eval(t)[0], sine.eval(t)[0],
                                   atol=1e-4)


def test_csv_missing_file_names_the_path(tmp_path):
    missing = tmp_path / "nope" / "traj.csv"
    with pytest.raises(FileNotFoundError, match="nope"):
        TabulatedTrajectory.from_csv(missing)


@pytest.mark.parametrize("text, match", [
    ("time,q1\n0,0\n1,1\n2,2\n", "line 1: the header must be t,q1"),
    ("t,q2,q1\n0,0,0\n1,1,1\n2,2,2\n", "the header must be t,q1,q2"),
    ("t\n0\n1\n2\n", "the header must be t,q1"),
    ("0\n1\n2\n", "line 1: needs at least 2 columns"),
    ("0,0,0\n1,1\n2,2,2\n", "line 2: has 2 columns, expected 3"),
    ("t,q1\n0,0\n1,one\n2,2\n", "line 3: not a number"),
    ("0,0\n1,nan\n2,2\n", "line 2: NaN or inf"),
    ("0,0\n1,1\n1,2\n", "strictly increasing"),
    ("0,0\n1,1\n", "at least 3"),
    ("t,q1\n", "no data rows"),
    ("", "no data rows"),
], ids=["header_name", "header_order", "header_short", "one_column",
        "ragged", "text", "nan", "times", "few", "header_only", "empty"])
def test_csv_errors(tmp_path, text, match):
    path = _write(tmp_path / "bad.csv", text)
    with pytest.raises(ValueError, match=match) as info:
        TabulatedTrajectory.from_csv(path)
    assert "bad.csv" in str(info.value)


# ---- The C++ forms of DesiredTrajectorySource against eval ----------------
def _source_values(source, t, context=None):
    context = context or source.CreateDefaultContext()
    context.SetTime(t)
    x_d = source.GetOutputPort("desired_state").Eval(context)
    a_d = source.GetOutputPort("desired_acceleration").Eval(context)
    return x_d.copy(), a_d.copy()


def _assert_source_matches_eval(traj, times, atol=1e-12):
    """The source's outputs equal the trajectory's own eval (the closed
    form or, for a table, the spline with its hold rule) at every time,
    in one context stepped through the times."""
    source = DesiredTrajectorySource(traj)
    assert not source.python_fallback
    assert source.trajectory is traj
    context = source.CreateDefaultContext()
    for t in times:
        q, v, a = traj.eval(t)
        x_d, a_d = _source_values(source, t, context)
        scale = 1.0 + np.abs(np.concatenate([q, v, a])).max()
        np.testing.assert_allclose(x_d, np.concatenate([q, v]), rtol=0,
                                   atol=atol * scale, err_msg=f"t = {t}")
        np.testing.assert_allclose(a_d, a, rtol=0, atol=atol * scale,
                                   err_msg=f"t = {t}")


def test_cpp_sinusoid_matches_eval():
    traj = SinusoidalTrajectory([0.1, -0.2, 0.3], [0.5, 0.3, 0.2],
                                [0.25, 1.0, 0.5], [0.0, 0.7, 1.0])
    _assert_source_matches_eval(traj, [0.0, 0.013, 0.4, 1.3, 7.77, 0.4,
                                       -2.0, 123.4])


def test_cpp_sum_of_sinusoids_matches_eval():
    traj = SinusoidalTrajectory([0.0, 1.0], [[0.5, 0.1], [0.2, -0.3],
                                             [0.05, 0.4]],
                                [[0.2, 0.3], [1.1, 0.7], [3.0, 2.5]],
                                [[0.0, 0.5], [1.0, -2.0], [0.3, 0.0]])
    _assert_source_matches_eval(traj, np.linspace(-1.0, 5.0, 37))


def test_cpp_minimum_jerk_matches_eval_inside_at_and_outside_breaks():
    traj = MinimumJerkTrajectory(WAYPOINTS, DURATIONS, start_time=0.5)
    times = np.concatenate([
        [-3.0, 0.0, 0.5, 2.0, 2.75, 3.0, 100.0],
        np.linspace(0.5, 2.75, 41), traj.breaks + 1e-9, traj.breaks - 1e-9])
    _assert_source_matches_eval(traj, times)
    # The held ends exactly: zero velocity and acceleration.
    source = DesiredTrajectorySource(traj)
    for t, j in ((-3.0, 0), (50.0, -1)):
        x_d, a_d = _source_values(source, t)
        np.testing.assert_allclose(x_d[:3], WAYPOINTS[j], atol=1e-15)
        np.testing.assert_array_equal(x_d[3:], np.zeros(3))
        np.testing.assert_array_equal(a_d, np.zeros(3))


def test_minimum_jerk_polynomial_is_the_closed_form():
    """The PiecewisePolynomial the C++ source uses against the closed form
    of eval, derivatives included."""
    traj = MinimumJerkTrajectory([[1.0, 0.0], [3.0, -1.0], [2.0, 0.5]],
                                 [2.0, 0.5])
    for t in np.linspace(0.0, 2.5, 26):
        q, v, a = traj.eval(t)
        np.testing.assert_allclose(traj.polynomial.value(t).ravel(), q,
                                   atol=1e-14)
        np.testing.assert_allclose(
            traj.polynomial.EvalDerivative(t, 1).ravel(), v, atol=1e-13)
        np.testing.assert_allclose(
            traj.polynomial.EvalDerivative(t, 2).ravel(), a, atol=1e-12)


@pytest.mark.parametrize("clamped", [False, True])
def test_cpp_table_matches_eval_and_holds_outside(clamped):
    times = np.array([0.2, 0.5, 0.9, 1.4, 2.0])
    positions = np.column_stack([np.sin(times), np.cos(2 * times)])
    kwargs = (dict(start_velocity=[0.5, 0.0], end_velocity=0.0)
              if clamped else {})
    traj = TabulatedTrajectory(times, positions, **kwargs)
    _assert_source_matches_eval(traj, np.concatenate([
        [-1.0, 0.0, 0.2, 2.0, 2.5, 40.0], np.linspace(0.2, 2.0, 31)]))
    source = DesiredTrajectorySource(traj)
    x_d, a_d = _source_values(source, 3.0)
    np.testing.assert_allclose(x_d[:2], positions[-1], atol=1e-14)
    np.testing.assert_array_equal(np.concatenate([x_d[2:], a_d]),
                                  np.zeros(4))


def test_cpp_drake_trajectory_matches_eval_outside_too():
    """A PiecewisePolynomial keeps Drake's own rule outside its span (the
    value and the derivatives clamp to the end), as DrakeTrajectory.eval."""
    breaks = [0.0, 1.0, 2.0]
    samples = np.column_stack([_poly(t)[0] for t in breaks])
    slopes = np.column_stack([_poly(t)[1] for t in breaks])
    traj = DrakeTrajectory(PiecewisePolynomial.CubicHermite(breaks, samples,
                                                            slopes))
    _assert_source_matches_eval(traj, [-1.0, 0.0, 0.3, 1.0, 1.7, 2.0, 3.5])
    assert np.any(traj.eval(3.5)[1] != 0.0)  # not held at rest


class _CustomTrajectory:
    """A user's trajectory object with no C++ form."""
    num_joints = 2

    def eval(self, t):
        return (np.array([t, t * t]), np.array([1.0, 2 * t]),
                np.array([0.0, 2.0]))


def test_other_trajectories_fall_back_to_python():
    traj = _CustomTrajectory()
    source = DesiredTrajectorySource(traj)
    assert source.python_fallback and source.trajectory is traj
    x_d, a_d = _source_values(source, 1.5)
    np.testing.assert_array_equal(x_d, [1.5, 2.25, 1.0, 3.0])
    np.testing.assert_array_equal(a_d, [0.0, 2.0])
