"""Desired joint trajectories q_d(t) with exact derivatives, and the Drake
source system that feeds them to a controller.

A trajectory here is any object with ``eval(t) -> (q_d, q̇_d, q̈_d)`` and a
``num_joints`` attribute. :class:`SinusoidalTrajectory` is a sum of sinusoids
(C^∞, as Assumption 4 asks); :class:`DrakeTrajectory` adapts any
``pydrake.trajectories.Trajectory`` (e.g. a ``PiecewisePolynomial``) whose
second derivative exists.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer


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


class DesiredTrajectorySource(LeafSystem):
    """Outputs a trajectory's desired state and acceleration.

    @system
    name: DesiredTrajectorySource
    output_ports:
    - desired_state        (q_d, q̇_d; 2n)
    - desired_acceleration (q̈_d; n)
    @endsystem
    """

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

    @property
    def trajectory(self):
        return self._trajectory

    def _calc_sample(self, context, value):
        q, v, a = self._trajectory.eval(context.get_time())
        value.set_value(np.concatenate([q, v, a]))
