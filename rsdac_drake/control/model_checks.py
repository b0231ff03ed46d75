"""The checks a MultibodyPlant must pass to be driven by the controllers
(a fixed base, one actuator per joint, valid inertias, a positive definite
M(q)), and the check that a true model is the nominal robot with other
masses; each failure is a :class:`ModelError` naming the file, the element
and the fix."""

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex


class ModelError(ValueError):
    """A model the controllers cannot use as written (no actuators, a
    floating base, a singular mass matrix, an invalid inertia, joints that
    differ between the nominal and the true model, a mesh or package that
    cannot be found); the message names the file, the element and the fix."""


def _joints(plant: MultibodyPlant) -> list:
    """The joints with velocities, in generalized-velocity order."""
    joints = [plant.get_joint(index) for index in plant.GetJointIndices()
              if plant.get_joint(index).num_velocities() > 0]
    return sorted(joints, key=lambda joint: joint.velocity_start())


def transmission_snippet(joint: str) -> str:
    """A minimal URDF ``<transmission>`` that gives ``joint`` an actuator."""
    return (f'<transmission name="{joint}_trans" type="transmission_interface'
            f'/SimpleTransmission"><joint name="{joint}"/><actuator '
            f'name="{joint}_motor"/></transmission>')


def check_model(plant: MultibodyPlant, where: str = "") -> None:
    """Raises :class:`ModelError` unless the finalized ``plant`` is a robot
    the controllers can drive: a fixed base (no floating body), nq == nv,
    one actuator per joint, physically valid link inertias and a mass matrix
    M(q) positive definite at the default configuration and at a few others
    within the joint limits (a massless link is fine when it carries mass
    about its joint's axis). ``where`` (the model file) starts the
    message."""
    who = where or "the plant"
    floating = sorted(int(index) for index in plant.GetFloatingBaseBodies())
    if floating:
        name = plant.get_body(BodyIndex(floating[0])).name()
        raise ModelError(
            f"{who}: link '{name}' is not joined to the world, so Drake "
            "gives it a floating base (6 more degrees of freedom: nq = "
            f"{plant.num_positions()} != nv = {plant.num_velocities()}); the "
            "controllers need a fixed base: weld it to the world, in a URDF "
            f'with <joint name="{name}_weld" type="fixed"><parent '
            f'link="world"/><child link="{name}"/></joint>')
    joints = _joints(plant)
    for joint in joints:
        if joint.num_positions() != joint.num_velocities():
            raise ModelError(
                f"{who}: joint '{joint.name()}' ({joint.type_name()}) has "
                f"{joint.num_positions()} positions and "
                f"{joint.num_velocities()} velocities; the controllers need "
                "as many positions as velocities: use revolute, continuous "
                "or prismatic joints")
    actuated = {int(plant.get_joint_actuator(index).joint().index())
                for index in plant.GetJointActuatorIndices()}
    missing = [joint.name() for joint in joints
               if int(joint.index()) not in actuated]
    if missing:
        listed = ", ".join(f"'{name}'" for name in missing)
        raise ModelError(
            f"{who}: not fully actuated: joint"
            f"{'s' if len(missing) > 1 else ''} {listed} "
            f"{'have' if len(missing) > 1 else 'has'} no actuator "
            f"({plant.num_actuated_dofs()} of {plant.num_velocities()} "
            "velocities actuated); the controllers command every joint: in "
            "a URDF give each moving joint a <transmission> (and a "
            f"<limit effort> > 0), e.g. {transmission_snippet(missing[0])}")
    for index in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(index))
        if index == 0 or plant.IsAnchored(body):
            continue
        inertia = body.default_spatial_inertia()
        if not inertia.IsPhysicallyValid():
            raise ModelError(
                f"{who}: link '{body.name()}' has a physically invalid "
                f"inertia (mass {body.default_mass()} kg); give it mass >= 0 "
                "and principal moments >= 0, none larger than the sum of the "
                "other two")
    _check_mass_matrix(plant, joints, who)


def _check_mass_matrix(plant: MultibodyPlant, joints, who: str) -> None:
    """M(q) positive definite at the default q and at four configurations
    drawn inside the joint limits (±π where a joint has none)."""
    context = plant.CreateDefaultContext()
    q0 = plant.GetPositions(context)
    lower = np.clip(plant.GetPositionLowerLimits(), -np.pi, np.pi)
    upper = np.clip(plant.GetPositionUpperLimits(), -np.pi, np.pi)
    generator = np.random.default_rng(0)
    configurations = [q0] + [lower + (upper - lower) * generator.random(q0.size)
                             for _ in range(4)]
    for q in configurations:
        plant.SetPositions(context, q)
        M = plant.CalcMassMatrix(context)
        eigenvalues, vectors = np.linalg.eigh(M) if np.all(
            np.isfinite(M)) else (np.array([np.nan]), None)
        if eigenvalues[0] > 1e-10 * max(eigenvalues[-1], 0.0):
            continue
        # The joint furthest out that moves in M's null direction.
        null = (np.zeros(M.shape[0]) if vectors is None
                else np.abs(vectors[:, 0]))
        moving = [joint for joint in joints
                  if null[joint.velocity_start()] > 0.1 * null.max()]
        joint = moving[-1] if moving else joints[-1]
        link = joint.child_body()
        raise ModelError(
            f"{who}: the mass matrix M(q) is singular at q = "
            f"{np.round(q, 3).tolist()}: joint '{joint.name()}' moves no "
            f"inertia (link '{link.name()}' has mass "
            f"{link.default_mass():g} kg, and with what it carries no "
            "inertia about the joint's axis); give link "
            f"'{link.name()}' an <inertial> with a mass > 0 and a "
            "rotational inertia about that axis > 0")


def check_same_joints(nominal: MultibodyPlant, true: MultibodyPlant,
                      nominal_where: str = "the nominal model",
                      true_where: str = "the true model") -> None:
    """Raises :class:`ModelError` naming the first difference unless the two
    finalized plants have the same joints (name and type) in the same
    generalized-velocity order: the true model is the nominal robot with
    other masses, not another robot."""
    def describe(joints, k):
        return (f"'{joints[k].name()}' ({joints[k].type_name()})"
                if k < len(joints) else "no joint")
    def key(joint):
        return joint.name(), joint.type_name(), joint.num_velocities()
    a, b = _joints(nominal), _joints(true)
    k = next((k for k, (x, y) in enumerate(zip(a, b)) if key(x) != key(y)),
             min(len(a), len(b)))
    if k == len(a) == len(b):
        return
    difference = (f"joint {k + 1} is {describe(a, k)} in {nominal_where}, "
                  f"{describe(b, k)} in {true_where}")
    rule = ("the true model must be the nominal robot with other masses: "
            "the same joints (names, types, order)")
    if len(a) != len(b):
        raise ModelError(f"{true_where} has {len(b)} joints, {nominal_where} "
                         f"{len(a)}: {rule} (first difference: "
                         f"{difference})")
    raise ModelError(f"the nominal and the true model differ: {difference};"
                     f" {rule}")
