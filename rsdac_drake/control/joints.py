"""The joints of a plant as a user reads them: name, type and units.

Per-joint values (q, e, T, limits, per-joint lists of a scenario) follow
Drake's order of the generalized velocities (the plant's kinematic order).
A revolute joint's position is in rad, its velocity in rad/s and its effort
in N m; a prismatic joint's in m, m/s and N. :func:`joints_of` gives one
:class:`Joint` per generalized velocity; every figure and table takes its
units from there.
"""

from __future__ import annotations

import dataclasses

UNITS = {
    "revolute": ("rad", "rad/s", "N m"),
    "prismatic": ("m", "m/s", "N"),
}
"""(position, velocity, effort) units of a one-dof joint type."""


@dataclasses.dataclass(frozen=True)
class Joint:
    """One degree of freedom: the plant's joint name and type ("revolute"
    or "prismatic"), and its units."""

    name: str
    type: str = "revolute"

    @property
    def position_unit(self) -> str:
        return UNITS[self.type][0]

    @property
    def velocity_unit(self) -> str:
        return UNITS[self.type][1]

    @property
    def effort_unit(self) -> str:
        return UNITS[self.type][2]

    def as_dict(self) -> dict:
        """For metrics.json."""
        return {"name": self.name, "type": self.type,
                "position_unit": self.position_unit,
                "velocity_unit": self.velocity_unit,
                "effort_unit": self.effort_unit}


def joints_of(plant) -> list[Joint]:
    """One :class:`Joint` per generalized velocity of ``plant``, in Drake's
    order (``velocity_start``). Raises ValueError for a joint with more
    than one degree of freedom or of another type (the controllers need
    one revolute or prismatic dof per joint)."""
    from pydrake.multibody.tree import JointIndex
    found = {}
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        if joint.num_velocities() == 0:
            continue
        kind = joint.type_name()
        if joint.num_velocities() != 1 or kind not in UNITS:
            raise ValueError(
                f"joint '{joint.name()}' is a {kind} joint with "
                f"{joint.num_velocities()} degrees of freedom; only "
                "revolute and prismatic joints (one each) are supported")
        found[joint.velocity_start()] = Joint(joint.name(), kind)
    return [found[k] for k in sorted(found)]


def default_joints(n: int) -> list[Joint]:
    """n revolute joints named joint_1 ... joint_n (when no plant is at
    hand)."""
    return [Joint(f"joint_{i + 1}") for i in range(n)]


def common_unit(units) -> str:
    """The unit of a norm over joints with ``units``: theirs if they all
    share it, else a neutral "mixed: rad, m"."""
    units = list(dict.fromkeys(units))
    return units[0] if len(units) == 1 else "mixed: " + ", ".join(units)
