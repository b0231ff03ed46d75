"""Unstructured uncertainty T_u (eq. 1) as a diagram block.

The paper writes the robot as M q̈ + C q̇ + G + T_u = T, so T_u is a torque
the robot *loses*. :class:`UnstructuredUncertainty` computes

    T_u(t, q̇) = F_v q̇ + F_c tanh(q̇ / v_c) - d(t)

(viscous friction F_v, smooth Coulomb friction F_c with a velocity scale v_c,
and an external disturbance torque d(t)) and outputs the generalized force
the plant receives, -T_u, on ``generalized_force``; add it to the
controller's torque at the plant's ``applied_generalized_force`` input.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class SinusoidalDisturbance:
    """d(t) = offset + amplitude ⊙ sin(2π frequency t + phase), per joint."""

    def __init__(self, amplitude, frequency, phase=0.0, offset=0.0):
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.frequency = np.asarray(frequency, dtype=float)
        self.phase = np.asarray(phase, dtype=float)
        self.offset = np.asarray(offset, dtype=float)

    def __call__(self, t: float) -> np.ndarray:
        return self.offset + self.amplitude * np.sin(
            2.0 * np.pi * self.frequency * t + self.phase)


def _per_joint(name: str, value, n: int) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim > 1 or (array.ndim == 1 and array.size != n):
        raise ValueError(f"UnstructuredUncertainty: {name} must be a scalar "
                         f"or have {n} values; got {value!r}")
    if not np.all(np.isfinite(array)) or np.any(array < 0.0):
        raise ValueError(f"UnstructuredUncertainty: {name} must be finite "
                         f"and >= 0; got {value!r}")
    return np.broadcast_to(array, (n,)).astype(float)


class UnstructuredUncertainty(LeafSystem):
    """Friction and disturbance torques of the true robot.

    @system
    name: UnstructuredUncertainty
    input_ports:
    - state              (q, q̇; 2n)
    output_ports:
    - generalized_force  (-T_u; n)
    - uncertainty        (T_u; n)
    @endsystem

    Args:
        num_joints: n.
        viscous: F_v ≥ 0 (N m s/rad), scalar or per joint.
        coulomb: F_c ≥ 0 (N m), scalar or per joint.
        coulomb_velocity: v_c > 0 (rad/s), the width of the tanh.
        disturbance: optional d(t) -> (n,) external torque on the joints.
    """

    def __init__(self, num_joints: int, *, viscous=0.0, coulomb=0.0,
                 coulomb_velocity: float = 0.05,
                 disturbance: Callable[[float], np.ndarray] | None = None):
        super().__init__()
        n = int(num_joints)
        self._n = n
        self.viscous = _per_joint("viscous", viscous, n)
        self.coulomb = _per_joint("coulomb", coulomb, n)
        if not (np.isfinite(coulomb_velocity) and coulomb_velocity > 0.0):
            raise ValueError("UnstructuredUncertainty: coulomb_velocity must "
                             f"be finite and > 0; got {coulomb_velocity!r}")
        self.coulomb_velocity = float(coulomb_velocity)
        self.disturbance = disturbance
        self._state = self.DeclareVectorInputPort("state", BasicVector(2 * n))
        self.DeclareVectorOutputPort(
            "generalized_force", BasicVector(n),
            lambda context, output: output.SetFromVector(
                -self.torque(context)))
        self.DeclareVectorOutputPort(
            "uncertainty", BasicVector(n),
            lambda context, output: output.SetFromVector(
                self.torque(context)))

    def T_u(self, t: float, v: np.ndarray) -> np.ndarray:
        """T_u(t, q̇) = F_v q̇ + F_c tanh(q̇ / v_c) - d(t)."""
        tau = self.viscous * v + self.coulomb * np.tanh(
            v / self.coulomb_velocity)
        if self.disturbance is not None:
            tau = tau - np.broadcast_to(self.disturbance(t), (self._n,))
        return tau

    def torque(self, context) -> np.ndarray:
        x = self._state.Eval(context)
        return self.T_u(context.get_time(), x[self._n:])
