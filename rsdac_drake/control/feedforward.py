"""The nominal terms tabulated off-line along a known desired trajectory.

Feature (ii) of the paper: because T^n evaluates M₀, C₀ and G₀ on the desired
trajectory (q_d, q̇_d), never on the measured state, they can be computed
before the run:

    M₀(q_d(t_k)),  C₀(q_d(t_k), q̇_d(t_k)),  G₀(q_d(t_k))   at knots t_k.

:class:`NominalFeedforwardTable` holds them; a
:class:`~rsdac_drake.control.controller.RobustAdaptiveController` built with
``feedforward=table`` reads them (linearly interpolated in time between
knots, exact at the knots) instead of calling the nominal plant online.
The table must cover every time the controller is evaluated at, and it must
be built from the same desired trajectory that drives the controller's
``desired_state`` input.

Inside the controller the table is a C++ ``TrajectoryAffineSystem``
(:meth:`NominalFeedforwardTable.affine_system`): its output

    y(t) = D(t) u + y0(t),  D(t) = [M₀(t), C₀(t)],  y0(t) = G₀(t),
    u = [ë_r, ė_r],

with D and y0 first-order B-splines whose control points are the knot
values, which is the same linear interpolation as :meth:`eval`. It stores
(2n² + n) doubles per knot: 840 bytes for the 7-joint iiwa, so a 10 s table
with knots every millisecond (10 001 knots) takes 8.4 MB of values (9.3 to
9.8 MB measured) in each controller's system, on top of the 9.6 MB of this
object's arrays (times, q_d, v_d, M₀, C₀, G₀).
"""

from __future__ import annotations

import numpy as np
from pydrake.math import BsplineBasis
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.primitives import TrajectoryAffineSystem
from pydrake.trajectories import BsplineTrajectory, PiecewisePolynomial

from .dynamics import ManipulatorDynamics


class NominalFeedforwardTable:
    """M₀, C₀, G₀ at the knots ``times`` of a desired trajectory.

    Build it with :meth:`from_samples` or :meth:`from_trajectory`.

    Attributes (K knots, n joints):
        times: (K,) strictly increasing.
        q_d, v_d: (K, n) the desired positions and velocities at the knots.
        M0: (K, n, n) nominal inertia M₀(q_d).
        C0: (K, n, n) nominal Christoffel Coriolis matrix C₀(q_d, q̇_d).
        G0: (K, n) nominal gravity G₀(q_d).
    """

    def __init__(self, times, q_d, v_d, M0, C0, G0):
        self.times = np.asarray(times, dtype=float)
        self.q_d = np.asarray(q_d, dtype=float)
        self.v_d = np.asarray(v_d, dtype=float)
        self.M0 = np.asarray(M0, dtype=float)
        self.C0 = np.asarray(C0, dtype=float)
        self.G0 = np.asarray(G0, dtype=float)
        K = self.times.size
        if K < 2 or self.times.ndim != 1:
            raise ValueError("NominalFeedforwardTable needs at least 2 knots "
                             f"in a flat array of times; got {self.times.shape}")
        if not np.all(np.diff(self.times) > 0.0):
            raise ValueError("NominalFeedforwardTable: times must be strictly "
                             "increasing")
        n = self.G0.shape[-1] if self.G0.ndim == 2 else -1
        expected = {"q_d": (K, n), "v_d": (K, n), "M0": (K, n, n),
                    "C0": (K, n, n), "G0": (K, n)}
        for name, shape in expected.items():
            if getattr(self, name).shape != shape:
                raise ValueError(
                    f"NominalFeedforwardTable: {name} has shape "
                    f"{getattr(self, name).shape}, expected {shape}")
        for name in expected:
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(
                    f"NominalFeedforwardTable: {name} has non-finite values")
        self.num_joints = n

    @classmethod
    def from_samples(cls, nominal_plant: MultibodyPlant, times, q_d, v_d):
        """Evaluates the nominal model at the given desired samples.

        Args:
            nominal_plant: the controller's nominal plant.
            times: (K,) knot times.
            q_d, v_d: (K, n) desired positions and velocities at the knots.
        """
        dynamics = ManipulatorDynamics(nominal_plant)
        q_d = np.atleast_2d(np.asarray(q_d, dtype=float))
        v_d = np.atleast_2d(np.asarray(v_d, dtype=float))
        n = dynamics.num_joints
        if q_d.shape != v_d.shape or q_d.shape[1] != n:
            raise ValueError(
                f"NominalFeedforwardTable.from_samples: q_d and v_d must both "
                f"have shape (K, {n}); got {q_d.shape} and {v_d.shape}")
        M0 = np.array([dynamics.mass_matrix(q) for q in q_d])
        C0 = np.array([dynamics.coriolis_matrix(q, v)
                       for q, v in zip(q_d, v_d)])
        G0 = np.array([dynamics.gravity(q) for q in q_d])
        return cls(times, q_d, v_d, M0, C0, G0)

    @classmethod
    def from_trajectory(cls, nominal_plant: MultibodyPlant, trajectory,
                        times):
        """Tabulates along ``trajectory`` (anything with ``eval(t) -> (q_d,
        q̇_d, q̈_d)``, e.g. :class:`~rsdac_drake.sim.trajectories.
        SinusoidalTrajectory`) at ``times``."""
        times = np.asarray(times, dtype=float)
        samples = [trajectory.eval(t) for t in times]
        q_d = np.array([s[0] for s in samples])
        v_d = np.array([s[1] for s in samples])
        return cls.from_samples(nominal_plant, times, q_d, v_d)

    @property
    def time_span(self) -> tuple[float, float]:
        """(times[0], times[-1]): the times the table may be evaluated at."""
        return float(self.times[0]), float(self.times[-1])

    def check_time(self, t: float) -> None:
        """Raises RuntimeError if t is outside [times[0], times[-1]] (the
        table never extrapolates)."""
        first, last = self.time_span
        if not (first <= t <= last):
            raise RuntimeError(
                f"NominalFeedforwardTable: time t = {t} is outside the "
                f"table's span [{first}, {last}]; build the table over the "
                "whole run")

    def affine_system(self) -> TrajectoryAffineSystem:
        """A stateless C++ ``TrajectoryAffineSystem`` with input
        u = [ë_r, ė_r] (2n) and output M₀(t) ë_r + C₀(t) ė_r + G₀(t) (n),
        interpolated in time as :meth:`eval` does (see the module
        docstring for its memory).

        Outside the table's span the B-splines hold their end values
        (Drake clamps t); the controller checks the time itself, with
        :meth:`check_time`, before it reads this system's output.
        """
        n, times = self.num_joints, self.times
        basis = BsplineBasis(2, np.concatenate([times[:1], times,
                                                times[-1:]]))
        D = BsplineTrajectory(basis, [np.hstack([M, C]) for M, C in
                                      zip(self.M0, self.C0)])
        y0 = BsplineTrajectory(basis, [G.reshape(n, 1) for G in self.G0])

        def empty(rows, cols):
            return PiecewisePolynomial(np.zeros((rows, cols)))

        return TrajectoryAffineSystem(empty(0, 0), empty(0, 2 * n),
                                      empty(0, 1), empty(n, 0), D, y0)

    def eval(self, t: float):
        """(M₀, C₀, G₀) at time t: exact at a knot, linear between knots.

        Raises RuntimeError if t is outside [times[0], times[-1]].
        """
        self.check_time(t)
        times = self.times
        k = int(np.searchsorted(times, t, side="right")) - 1
        k = min(k, times.size - 2)
        w = (t - times[k]) / (times[k + 1] - times[k])
        if w == 0.0:
            return self.M0[k], self.C0[k], self.G0[k]
        if w == 1.0:
            return self.M0[k + 1], self.C0[k + 1], self.G0[k + 1]
        return ((1.0 - w) * self.M0[k] + w * self.M0[k + 1],
                (1.0 - w) * self.C0[k] + w * self.C0[k + 1],
                (1.0 - w) * self.G0[k] + w * self.G0[k + 1])
