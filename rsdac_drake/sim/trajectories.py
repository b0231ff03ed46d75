"""Desired joint trajectories q_d(t) with exact derivatives, and the Drake
source system that feeds them to a controller.

A trajectory here is any object with ``eval(t) -> (q_d, q̇_d, q̈_d)`` and a
``num_joints`` attribute. :class:`SinusoidalTrajectory` is a sum of sinusoids
(C^∞, as Assumption 4 asks); :class:`DrakeTrajectory` adapts any
``pydrake.trajectories.Trajectory`` (e.g. a ``PiecewisePolynomial``) whose
second derivative exists. :class:`MinimumJerkTrajectory` moves rest to rest
through waypoints with quintic minimum-jerk segments;
:class:`TabulatedTrajectory` interpolates a table of samples (e.g. a CSV
file, :meth:`TabulatedTrajectory.from_csv`) with a C² cubic spline.

:class:`DesiredTrajectorySource` feeds a trajectory to a controller. For the
shipped kinds it is a Diagram of Drake's C++ systems with exact derivatives
(no Python runs during a simulation): sinusoids are Drake's ``Sine``, a
minimum-jerk move, a table and a ``PiecewisePolynomial`` are a
``TrajectorySource``. Any other trajectory object is evaluated in Python
(docs/simulation.md, "The rest of the diagram").
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.polynomial import Polynomial
from pydrake.systems.framework import (BasicVector, Diagram, DiagramBuilder,
                                       LeafSystem, ValueProducer)
from pydrake.systems.primitives import (AffineSystem, Demultiplexer,
                                        MatrixGain, Multiplexer, Sine,
                                        TrajectorySource)
from pydrake.trajectories import PiecewisePolynomial


class SinusoidalTrajectory:
    """q_d(t) = q0 + Σ_k A_k ⊙ sin(ω_k t + φ_k), per joint.

    Args:
        q0: (n,) offset.
        amplitude: (n,) or (K, n) amplitudes A_k.
        frequency: (n,) or (K, n) frequencies in Hz (ω_k = 2π f_k).
        phase: (n,) or (K, n) phases φ_k in rad; default 0.
    """

    def __init__(self, q0, amplitude, frequency, phase=None):
        self.q0 = np.asarray(q0, dtype=float).reshape(-1)
        n = self.q0.size
        if not np.all(np.isfinite(self.q0)):
            raise ValueError(f"SinusoidalTrajectory: q0 has non-finite "
                             f"values; got {self.q0.tolist()}")
        self.amplitude = np.atleast_2d(np.asarray(amplitude, dtype=float))
        self.omega = 2.0 * np.pi * np.atleast_2d(
            np.asarray(frequency, dtype=float))
        self.phase = (np.zeros_like(self.amplitude) if phase is None
                      else np.atleast_2d(np.asarray(phase, dtype=float)))
        for name, value in (("amplitude", self.amplitude),
                            ("frequency", self.omega), ("phase", self.phase)):
            if value.shape[-1] != n or value.shape != self.amplitude.shape:
                raise ValueError(
                    f"SinusoidalTrajectory: {name} has shape {value.shape}; "
                    f"expected ({n},) or (K, {n}) like amplitude "
                    f"{self.amplitude.shape}")
            if not np.all(np.isfinite(value)):
                raise ValueError(
                    f"SinusoidalTrajectory: {name} has non-finite values")
        self.num_joints = n

    def eval(self, t: float):
        """(q_d, q̇_d, q̈_d) at time t."""
        angle = self.omega * t + self.phase
        s = self.amplitude * np.sin(angle)
        c = self.amplitude * self.omega * np.cos(angle)
        q = self.q0 + s.sum(axis=0)
        v = c.sum(axis=0)
        a = -(s * self.omega * self.omega).sum(axis=0)
        return q, v, a

    def bounds(self):
        """(d_2, d_3) of Assumption 4 as upper bounds: Σ_k ‖A_k ω_k‖ and
        Σ_k ‖A_k ω_k²‖."""
        return (float(np.sum(np.linalg.norm(self.amplitude * self.omega,
                                            axis=1))),
                float(np.sum(np.linalg.norm(self.amplitude * self.omega ** 2,
                                            axis=1))))


class DrakeTrajectory:
    """Adapts a ``pydrake.trajectories.Trajectory`` of q_d(t) (an n x 1
    value, twice differentiable) to ``eval(t) -> (q_d, q̇_d, q̈_d)``."""

    def __init__(self, trajectory):
        if trajectory.cols() != 1:
            raise ValueError(
                "DrakeTrajectory needs a column-vector trajectory of q_d; "
                f"got a {trajectory.rows()} x {trajectory.cols()} value")
        self.trajectory = trajectory
        self.num_joints = trajectory.rows()

    def eval(self, t: float):
        traj = self.trajectory
        return (traj.value(t).reshape(-1),
                traj.EvalDerivative(t, 1).reshape(-1),
                traj.EvalDerivative(t, 2).reshape(-1))


class MinimumJerkTrajectory:
    """Rest-to-rest minimum-jerk motion through waypoints.

    Waypoint j is reached at time t_j = start_time + Σ_{i<j} T_i with zero
    velocity and acceleration. On segment j, with s = (t - t_j) / T_j and
    Δ = q_{j+1} - q_j,

        q_d = q_j + Δ (10 s³ - 15 s⁴ + 6 s⁵)
        q̇_d = Δ (30 s² - 60 s³ + 30 s⁴) / T_j
        q̈_d = Δ (60 s - 180 s² + 120 s³) / T_j²

    (the quintic that minimizes ∫ ‖d³q/dt³‖² dt between rest states). Before
    ``start_time`` the first waypoint is held, after the last segment the
    last one: q_d is C² everywhere (the jerk jumps at the waypoints).

    Args:
        waypoints: (K + 1, n) positions, K ≥ 1 segments (a 2-D array even
            for one joint: [[0.0], [1.0]]).
        durations: the K segment durations T_j > 0 (s), or one number for
            every segment.
        start_time: t_0 (s), default 0.
    """

    def __init__(self, waypoints, durations, start_time: float = 0.0):
        who = "MinimumJerkTrajectory"
        try:
            points = np.asarray(waypoints, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{who}: waypoints must be numbers, shape "
                             "(num_waypoints, n)") from None
        if points.ndim != 2 or points.shape[0] < 2 or points.shape[1] < 1:
            raise ValueError(
                f"{who}: waypoints must have shape (num_waypoints, n) with "
                f"at least 2 waypoints and 1 joint (for one joint write "
                f"[[q0], [q1], ...]); got shape {points.shape}")
        if not np.all(np.isfinite(points)):
            raise ValueError(f"{who}: waypoints must be finite")
        K = points.shape[0] - 1
        try:
            T = np.asarray(durations, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{who}: durations must be numbers; got "
                             f"{durations!r}") from None
        if T.ndim > 1 or (T.ndim == 1 and T.size != K):
            raise ValueError(
                f"{who}: durations must be one number or {K} numbers (one "
                f"per segment between {K + 1} waypoints); got {durations!r}")
        T = np.broadcast_to(T, (K,)).astype(float)
        if not np.all(np.isfinite(T)) or np.any(T <= 0.0):
            raise ValueError(f"{who}: durations must be finite and > 0 "
                             f"(seconds); got {durations!r}")
        try:
            start = float(start_time)
        except (TypeError, ValueError):
            start = float("nan")
        if not np.isfinite(start):
            raise ValueError(f"{who}: start_time must be a finite number; "
                             f"got {start_time!r}")
        self.waypoints = points
        self.durations = T
        self.breaks = start + np.concatenate([[0.0], np.cumsum(T)])
        self.num_joints = points.shape[1]
        self.polynomial = self._piecewise_polynomial()

    def _piecewise_polynomial(self) -> PiecewisePolynomial:
        """The same quintics as a Drake ``PiecewisePolynomial`` in the local
        time τ = t - t_j of each segment: q_j + Δ (10 τ³/T³ - 15 τ⁴/T⁴ +
        6 τ⁵/T⁵). Its derivatives are the polynomials' own (exact)."""
        segments = []
        for j, T in enumerate(self.durations):
            q_j = self.waypoints[j]
            delta = self.waypoints[j + 1] - q_j
            segments.append(np.array([[Polynomial(np.array([
                q_j[i], 0.0, 0.0, 10.0 * delta[i] / T ** 3,
                -15.0 * delta[i] / T ** 4, 6.0 * delta[i] / T ** 5]))]
                for i in range(self.num_joints)], dtype=object))
        return PiecewisePolynomial(segments, self.breaks.tolist())

    @property
    def start_time(self) -> float:
        return float(self.breaks[0])

    @property
    def end_time(self) -> float:
        """When the last waypoint is reached (and held from then on)."""
        return float(self.breaks[-1])

    def eval(self, t: float):
        """(q_d, q̇_d, q̈_d) at time t."""
        n = self.num_joints
        if t <= self.breaks[0]:
            return self.waypoints[0].copy(), np.zeros(n), np.zeros(n)
        if t >= self.breaks[-1]:
            return self.waypoints[-1].copy(), np.zeros(n), np.zeros(n)
        j = int(np.searchsorted(self.breaks, t, side="right")) - 1
        T = self.durations[j]
        s = (t - self.breaks[j]) / T
        delta = self.waypoints[j + 1] - self.waypoints[j]
        s2 = s * s
        q = self.waypoints[j] + delta * (s2 * s * (10.0 + s * (-15.0
                                                               + 6.0 * s)))
        v = delta * (s2 * (30.0 + s * (-60.0 + 30.0 * s)) / T)
        a = delta * (s * (60.0 + s * (-180.0 + 120.0 * s)) / (T * T))
        return q, v, a


def _checked_samples(who: str, times, positions):
    """(t (K,), q (K, n)) of a table, checked: numbers, matching shapes, at
    least 3 finite samples at strictly increasing times."""
    try:
        t = np.asarray(times, dtype=float)
        q = np.asarray(positions, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{who}: times and positions must be "
                         "numbers") from None
    if t.ndim != 1:
        raise ValueError(f"{who}: times must be a flat sequence; got "
                         f"shape {t.shape}")
    if q.ndim == 1:
        q = q.reshape(-1, 1)
    if q.ndim != 2 or q.shape[0] != t.size or q.shape[1] < 1:
        raise ValueError(
            f"{who}: positions must have shape (len(times), n) = "
            f"({t.size}, n); got {q.shape}")
    if t.size < 3:
        raise ValueError(f"{who}: needs at least 3 samples for a C² "
                         f"cubic spline; got {t.size}")
    for name, values in (("times", t.reshape(-1, 1)), ("positions", q)):
        bad = np.argwhere(~np.isfinite(values))
        if bad.size:
            row = int(bad[0][0])
            raise ValueError(f"{who}: {name} has a non-finite value at "
                             f"sample {row} (row {values[row]})")
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0))
        raise ValueError(
            f"{who}: times must be strictly increasing; sample {k + 1} "
            f"(t = {t[k + 1]!r}) does not come after sample {k} "
            f"(t = {t[k]!r})")
    return t, q


def _end_slope(who: str, name: str, value, n: int) -> np.ndarray:
    """A clamped spline's end velocity ``value`` (one number or n) as the
    (n, 1) column Drake takes."""
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        v = np.array(float("nan"))
    if v.ndim > 1 or (v.ndim == 1 and v.size != n) or not np.all(
            np.isfinite(v)):
        raise ValueError(f"{who}: {name} must be a finite number "
                         f"or {n} finite values; got {value!r}")
    return np.asfortranarray(
        np.broadcast_to(v, (n,)).reshape(n, 1).astype(float))


def _csv_error(path, line_no: int, message: str) -> ValueError:
    return ValueError(f"TabulatedTrajectory.from_csv: {str(path)!r} line "
                      f"{line_no}: {message}")


def _csv_lines(f):
    """(line number, row, its stripped fields) of every row of the CSV file
    ``f`` that is neither blank nor a ``#`` comment."""
    for line_no, row in enumerate(csv.reader(f), start=1):
        fields = [field.strip() for field in row]
        if all(field == "" for field in fields) or (
                fields[0].startswith("#")):
            continue
        yield line_no, row, fields


def _header_width(path, line_no: int, row, fields) -> int:
    """The number of columns the header ``t,q1,...,qn`` announces; a
    header of other names is an error naming its line."""
    width = max(len(fields), 2)
    expected = ["t"] + [f"q{i}" for i in range(1, width)]
    if [field.lower() for field in fields] != expected:
        raise _csv_error(
            path, line_no,
            f"the header must be {','.join(expected)} (time, "
            f"then one column per joint); got "
            f"{','.join(row)!r}")
    return width


def _check_data_row(path, line_no: int, row, fields, values,
                    width: int) -> None:
    """A data row has ``width`` columns of finite numbers (``values`` is
    None where one is not a number)."""
    if len(fields) != width:
        raise _csv_error(
            path, line_no, f"has {len(fields)} columns, expected "
            f"{width} (t and {width - 1} joint(s))")
    if values is None:
        raise _csv_error(path, line_no,
                         f"not a number in {','.join(row)!r}")
    if not np.all(np.isfinite(values)):
        raise _csv_error(path, line_no,
                         f"NaN or inf in {','.join(row)!r}")


class TabulatedTrajectory:
    """q_d(t) interpolated from a table of samples by a C² cubic spline.

    The spline is Drake's
    ``PiecewisePolynomial.CubicWithContinuousSecondDerivatives``: through
    every sample, with continuous q̇_d and q̈_d, and derivatives that are the
    polynomial's own (exact, no differencing). End conditions: by default
    "not-a-knot" (the third derivative is continuous at the second and the
    last-but-one sample); give both ``start_velocity`` and ``end_velocity``
    for a clamped spline with those end slopes (0 for a table that starts
    and ends at rest). Outside [t_0, t_K] the trajectory holds the first or
    last sample with zero velocity and acceleration; that is a velocity jump
    unless the spline ends at rest.

    Args:
        times: (K,) strictly increasing sample times (s), K ≥ 3.
        positions: (K, n) samples of q_d (a flat (K,) array is one joint).
        start_velocity, end_velocity: None (not-a-knot) or q̇_d at t_0 and
            t_K (a number or n values), both or neither.
        source: where the table came from, for error messages.
    """

    def __init__(self, times, positions, *, start_velocity=None,
                 end_velocity=None, source: str = ""):
        who = "TabulatedTrajectory" + (f" ({source})" if source else "")
        t, q = _checked_samples(who, times, positions)
        n = q.shape[1]
        if (start_velocity is None) != (end_velocity is None):
            raise ValueError(f"{who}: give both start_velocity and "
                             "end_velocity (clamped spline) or neither "
                             "(not-a-knot)")
        self.times = t.copy()
        self.positions = q.copy()
        self.num_joints = n
        samples = np.asfortranarray(q.T)
        if start_velocity is None:
            self.spline = (PiecewisePolynomial
                           .CubicWithContinuousSecondDerivatives(
                               t.tolist(), samples, False))
        else:
            self.spline = (PiecewisePolynomial
                           .CubicWithContinuousSecondDerivatives(
                               t.tolist(), samples,
                               _end_slope(who, "start_velocity",
                                          start_velocity, n),
                               _end_slope(who, "end_velocity",
                                          end_velocity, n)))

    @property
    def start_time(self) -> float:
        return float(self.times[0])

    @property
    def end_time(self) -> float:
        return float(self.times[-1])

    def eval(self, t: float):
        """(q_d, q̇_d, q̈_d) at time t."""
        n = self.num_joints
        if t < self.times[0]:
            return self.positions[0].copy(), np.zeros(n), np.zeros(n)
        if t > self.times[-1]:
            return self.positions[-1].copy(), np.zeros(n), np.zeros(n)
        spline = self.spline
        return (spline.value(t).reshape(-1),
                spline.EvalDerivative(t, 1).reshape(-1),
                spline.EvalDerivative(t, 2).reshape(-1))

    # ---- CSV --------------------------------------------------------------
    @classmethod
    def from_csv(cls, path, **kwargs) -> "TabulatedTrajectory":
        """Reads a comma-separated table: one row per sample, columns
        t, q1, ..., qn (t in s; q in rad, or m for a prismatic joint).

        The first row may be the header ``t,q1,...,qn`` (exactly those
        names in that order; spaces and case are ignored); a first row of
        numbers is data. Blank lines and lines starting with ``#`` are
        skipped. ``kwargs`` go to the constructor (``start_velocity``,
        ``end_velocity``).

        Raises:
            FileNotFoundError: no file at ``path`` (named).
            ValueError: a bad header, a row with the wrong number of columns
                or a non-number (with its line number), NaN or inf, fewer
                than 3 rows, or times that do not strictly increase.
        """
        path = Path(os.fspath(path))
        if not path.is_file():
            raise FileNotFoundError(
                f"TabulatedTrajectory.from_csv: no file at {str(path)!r}")
        rows: list[list[float]] = []
        width = None
        with path.open(newline="") as f:
            for line_no, row, fields in _csv_lines(f):
                try:
                    values = [float(field) for field in fields]
                except ValueError:
                    values = None
                if values is None and width is None:
                    # The first non-blank row is a header.
                    width = _header_width(path, line_no, row, fields)
                    continue
                if width is None:
                    width = len(fields)
                    if width < 2:
                        raise _csv_error(
                            path, line_no, "needs at least 2 columns (t, q1);"
                            f" got {width}")
                _check_data_row(path, line_no, row, fields, values, width)
                rows.append(values)
        if not rows:
            raise ValueError(f"TabulatedTrajectory.from_csv: {str(path)!r} "
                             "has no data rows")
        table = np.array(rows)
        return cls(table[:, 0], table[:, 1:], source=str(path), **kwargs)

    def to_csv(self, path) -> None:
        """Writes the samples as a CSV with the header ``t,q1,...,qn``, at
        full double precision (:meth:`from_csv` reads them back exactly)."""
        header = ",".join(["t"] + [f"q{i + 1}"
                                   for i in range(self.num_joints)])
        np.savetxt(os.fspath(path),
                   np.column_stack([self.times, self.positions]),
                   delimiter=",", header=header, comments="", fmt="%.17g")


class _PythonTrajectorySource(LeafSystem):
    """Evaluates ``trajectory.eval(t)`` in Python, once per context time:
    the form for a trajectory object with no exact C++ form."""

    def __init__(self, trajectory):
        super().__init__()
        self._trajectory = trajectory
        n = trajectory.num_joints
        self._n = n
        # One trajectory evaluation per time serves both outputs.
        self._sample = self.DeclareCacheEntry(
            description="(q_d, q̇_d, q̈_d) at the context time",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(3 * n)),
                calc=self._calc_sample),
            prerequisites_of_calc={self.time_ticket()})
        self.DeclareVectorOutputPort(
            "desired_state", BasicVector(2 * n),
            lambda context, output: output.SetFromVector(
                self._sample.Eval(context)[:2 * n]),
            prerequisites_of_calc={self._sample.ticket()})
        self.DeclareVectorOutputPort(
            "desired_acceleration", BasicVector(n),
            lambda context, output: output.SetFromVector(
                self._sample.Eval(context)[2 * n:]),
            prerequisites_of_calc={self._sample.ticket()})

    def _calc_sample(self, context, value):
        q, v, a = self._trajectory.eval(context.get_time())
        value.set_value(np.concatenate([q, v, a]))


def _add_sine_source(builder, trajectory: SinusoidalTrajectory):
    """q_d = q0 + S y, q̇_d = S ẏ, q̈_d = S ÿ, with (y, ẏ, ÿ) the three
    outputs of Drake's ``Sine`` for the K n stacked sinusoids A_k sin(ω_k t
    + φ_k) and S = [I_n ... I_n] summing over k."""
    n = trajectory.num_joints
    K = trajectory.amplitude.shape[0]
    sine = builder.AddSystem(Sine(trajectory.amplitude.ravel(),
                                  trajectory.omega.ravel(),
                                  trajectory.phase.ravel()))
    mux = builder.AddSystem(Multiplexer([K * n, K * n]))
    builder.Connect(sine.get_output_port(0), mux.get_input_port(0))
    builder.Connect(sine.get_output_port(1), mux.get_input_port(1))
    S = np.tile(np.eye(n), (1, K))
    D = np.zeros((2 * n, 2 * K * n))
    D[:n, :K * n] = S
    D[n:, K * n:] = S
    # A stateless affine map: desired_state = D [y; ẏ] + [q0; 0].
    state = builder.AddSystem(AffineSystem(
        np.zeros((0, 0)), np.zeros((0, 2 * K * n)), np.zeros(0),
        np.zeros((2 * n, 0)), D, np.concatenate([trajectory.q0,
                                                 np.zeros(n)])))
    builder.Connect(mux.get_output_port(), state.get_input_port())
    acceleration = sine.get_output_port(2)
    if K > 1:
        gain = builder.AddSystem(MatrixGain(S))
        builder.Connect(acceleration, gain.get_input_port())
        acceleration = gain.get_output_port()
    return state.get_output_port(), acceleration


def _add_polynomial_source(builder, polynomial: PiecewisePolynomial,
                           hold: bool):
    """Drake's ``TrajectorySource`` of a PiecewisePolynomial with its first
    two derivatives (the polynomials' own). With ``hold``, the derivatives
    are zero outside the time span (the value is held at either end, as
    the polynomial's value clamps t there); without, they are the
    polynomial's clamped derivatives, as ``EvalDerivative`` gives."""
    n = polynomial.rows()
    source = builder.AddSystem(TrajectorySource(
        polynomial, output_derivative_order=2,
        zero_derivatives_beyond_limits=hold))
    split = builder.AddSystem(Demultiplexer([2 * n, n]))
    builder.Connect(source.get_output_port(), split.get_input_port())
    return split.get_output_port(0), split.get_output_port(1)


def _add_drake_source(builder, trajectory):
    """The C++ form of ``trajectory``, or None when it has none."""
    if isinstance(trajectory, SinusoidalTrajectory):
        return _add_sine_source(builder, trajectory)
    if isinstance(trajectory, MinimumJerkTrajectory):
        return _add_polynomial_source(builder, trajectory.polynomial, True)
    if isinstance(trajectory, TabulatedTrajectory):
        return _add_polynomial_source(builder, trajectory.spline, True)
    if isinstance(trajectory, DrakeTrajectory) and isinstance(
            trajectory.trajectory, PiecewisePolynomial):
        return _add_polynomial_source(builder, trajectory.trajectory, False)
    return None


class DesiredTrajectorySource(Diagram):
    """Outputs a trajectory's desired state and acceleration.

    @system
    name: DesiredTrajectorySource
    output_ports:
    - desired_state        (q_d, q̇_d; 2n)
    - desired_acceleration (q̈_d; n)
    @endsystem

    A Diagram of Drake's C++ systems for the trajectories that have an
    exact C++ form, with the same values as their ``eval`` (to rounding):

    - :class:`SinusoidalTrajectory`: Drake's ``Sine`` (value, first and
      second derivative in closed form) and constant gains for q0 and the
      sum over the sinusoids;
    - :class:`MinimumJerkTrajectory` (its quintics, ``polynomial``) and
      :class:`TabulatedTrajectory` (its spline): a ``TrajectorySource``
      with the polynomial's own derivatives, holding the first or last
      position with zero velocity and acceleration outside the time span,
      as their ``eval`` does;
    - :class:`DrakeTrajectory` of a ``PiecewisePolynomial``: the same
      ``TrajectorySource``, with the polynomial's clamped derivatives
      outside the span, as ``EvalDerivative`` gives.

    Any other trajectory object (anything with ``eval(t)`` and
    ``num_joints``) is evaluated in Python once per context time
    (``python_fallback`` is then True). The C++ forms copy the trajectory's
    numbers when the source is built: changing the trajectory object later
    does not change the source.
    """

    def __init__(self, trajectory):
        super().__init__()
        self._trajectory = trajectory
        builder = DiagramBuilder()
        ports = _add_drake_source(builder, trajectory)
        self._python_fallback = ports is None
        if ports is None:
            leaf = builder.AddSystem(_PythonTrajectorySource(trajectory))
            ports = (leaf.GetOutputPort("desired_state"),
                     leaf.GetOutputPort("desired_acceleration"))
        builder.ExportOutput(ports[0], "desired_state")
        builder.ExportOutput(ports[1], "desired_acceleration")
        builder.BuildInto(self)

    @property
    def trajectory(self):
        return self._trajectory

    @property
    def python_fallback(self) -> bool:
        """True when the trajectory is evaluated in Python (no C++ form)."""
        return self._python_fallback
