"""Facts of a MultibodyPlant that the controller, the checks and the
certificates all read: its actuators' effort limits, their reflected rotor
inertia and its joints' damping, per generalized velocity."""

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointIndex


def effort_limits_of(plant) -> np.ndarray:
    """The per-joint effort limits of ``plant``'s actuators, in
    generalized-velocity order (N m for revolute joints; a URDF's
    ``<limit effort=...>``). A velocity with no actuator gets +inf.

    Drake's actuation matrix B has one 1 per actuator (gear ratios only add
    reflected inertia), so a limit on an actuator's u is the same limit on
    the generalized force of its joint.
    """
    if not plant.is_finalized():
        raise ValueError("effort_limits_of: the plant is not finalized; call "
                         "plant.Finalize() first")
    limits = np.full(plant.num_velocities(), np.inf)
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        limits[actuator.joint().velocity_start()] = actuator.effort_limit()
    return limits


def joint_damping(plant: MultibodyPlant) -> np.ndarray:
    """The default joint damping of ``plant`` per generalized velocity (a
    diagonal D; the damping torque is −D q̇). Reads
    ``default_damping_vector()`` where the joint has it, else
    ``default_damping()``."""
    D = np.zeros(plant.num_velocities())
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        nv = joint.num_velocities()
        if nv == 0:
            continue
        if hasattr(joint, "default_damping_vector"):
            value = np.asarray(joint.default_damping_vector(), dtype=float)
        elif hasattr(joint, "default_damping"):
            value = np.full(nv, float(joint.default_damping()))
        else:
            continue
        start = joint.velocity_start()
        D[start:start + nv] = value.reshape(-1)[:nv]
    return D


def reflected_inertia(plant: MultibodyPlant, context) -> np.ndarray:
    """I_r per generalized velocity (gear ratio² × rotor inertia of the
    actuator driving it; 0 where none)."""
    I_r = np.zeros(plant.num_velocities())
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        joint = actuator.joint()
        if joint.num_velocities() == 1:
            I_r[joint.velocity_start()] += actuator.calc_reflected_inertia(
                context)
    return I_r


def inertia_floor_of(plant: MultibodyPlant) -> float:
    """A lower bound of λ_min(M(q)) for every q, in ``plant``'s default
    context: the smallest reflected rotor inertia (0 when some joint has
    none). Drake adds I_r to the diagonal of M(q), and the links' own part
    of M(q) is positive semidefinite (their kinetic energy), so
    M(q) ⪰ diag(I_r) ⪰ min(I_r) I."""
    if plant.num_velocities() == 0:
        return 0.0
    return float(np.min(reflected_inertia(plant,
                                          plant.CreateDefaultContext())))
