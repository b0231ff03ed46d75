"""The shipped robot models (``models/``) and plants built from them.

Each robot has a nominal model (what the controller believes, M₀, C₀, G₀) and
a deliberately mismatched "true" model (what is simulated); docs/models.md
lists every mismatch. The models form a ROS package named ``rsdac_drake``, so
they load as ``package://rsdac_drake/...`` once :func:`add_models_package`
has registered it with a parser.
"""


import dataclasses
from pathlib import Path
from typing import List, Optional

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import SpatialInertia

PACKAGE_NAME = "rsdac_drake"


def models_path() -> Path:
    """The folder holding ``package.xml`` and the URDFs (installed as package
    data ``rsdac_drake/models``; in a source checkout, ``models/``)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "models", here.parent / "models"):
        if (candidate / "package.xml").is_file():
            return candidate
    raise FileNotFoundError(
        "rsdac_drake: the robot models (models/package.xml) were not found "
        f"next to {here}; reinstall the package (pip install rsdac-drake)")


@dataclasses.dataclass(frozen=True)
class Robot:
    """A shipped robot: its nominal and true model URLs."""

    name: str
    nominal_url: str
    true_url: str
    description: str


ROBOTS = {
    "two_link": Robot(
        "two_link",
        f"package://{PACKAGE_NAME}/two_link/two_link_nominal.urdf",
        f"package://{PACKAGE_NAME}/two_link/two_link_true.urdf",
        "planar two-link arm in a vertical plane (Spong's textbook rods)"),
    "iiwa14": Robot(
        "iiwa14",
        f"package://{PACKAGE_NAME}/iiwa14/iiwa14_nominal.urdf",
        f"package://{PACKAGE_NAME}/iiwa14/iiwa14_true.urdf",
        "KUKA LBR iiwa 14 (seven joints, reflected rotor inertia)"),
}


def get_robot(name: str) -> Robot:
    """The shipped robot called ``name``; ValueError lists the valid names."""
    try:
        return ROBOTS[name]
    except KeyError:
        raise ValueError(f"unknown robot {name!r}; valid names: "
                         f"{', '.join(sorted(ROBOTS))}") from None


def add_models_package(parser: Parser) -> None:
    """Registers the ``rsdac_drake`` package with ``parser``'s package map."""
    package_map = parser.package_map()
    if not package_map.Contains(PACKAGE_NAME):
        package_map.AddPackageXml(str(models_path() / "package.xml"))


@dataclasses.dataclass
class Mismatch:
    """A recipe that turns a nominal model into a "true" one.

    Applied to every moving link (every body but the world and those welded
    to it): mass and rotational inertia about the centre of mass times
    ``mass_scale``, centre of mass moved by ``com_offset`` (m, in the link's
    frame); an unmodelled ``payload_mass`` (a solid sphere of
    ``payload_radius``) welded to the last link (or ``payload_link``) at
    ``payload_offset``; and, when ``joint_damping`` is set, that viscous
    damping (N m s/rad) on every joint.
    """

    mass_scale: float = 1.0
    com_offset: List[float] = dataclasses.field(
        default_factory=lambda: [0.0, 0.0, 0.0])
    payload_mass: float = 0.0
    payload_radius: float = 0.05
    payload_offset: List[float] = dataclasses.field(
        default_factory=lambda: [0.0, 0.0, 0.0])
    payload_link: str = ""
    joint_damping: Optional[float] = None

    def __post_init__(self):
        def fail(name, rule):
            raise ValueError(f"Mismatch.{name} {rule}; got "
                             f"{getattr(self, name)!r}")
        if not (np.isfinite(self.mass_scale) and self.mass_scale > 0):
            fail("mass_scale", "must be finite and > 0")
        for name in ("com_offset", "payload_offset"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                fail(name, "must be 3 finite numbers (x, y, z in m)")
        if not (np.isfinite(self.payload_mass) and self.payload_mass >= 0):
            fail("payload_mass", "must be finite and >= 0")
        if not (np.isfinite(self.payload_radius) and self.payload_radius > 0):
            fail("payload_radius", "must be finite and > 0")
        if self.joint_damping is not None and not (
                np.isfinite(self.joint_damping) and self.joint_damping >= 0):
            fail("joint_damping", "must be finite and >= 0, or None")

    def add_to(self, plant: MultibodyPlant, model_instance) -> None:
        """The parts applied before Finalize: the payload and the damping."""
        if self.payload_mass > 0.0:
            if self.payload_link:
                parent = plant.GetBodyByName(self.payload_link,
                                             model_instance)
            else:  # the model's last link
                parent = plant.get_body(
                    plant.GetBodyIndices(model_instance)[-1])
            payload = plant.AddRigidBody(
                "mismatch_payload", model_instance,
                SpatialInertia.SolidSphereWithMass(self.payload_mass,
                                                   self.payload_radius))
            plant.WeldFrames(parent.body_frame(), payload.body_frame(),
                             RigidTransform(np.asarray(self.payload_offset,
                                                       dtype=float)))
        if self.joint_damping is not None:
            for index in plant.GetJointIndices(model_instance):
                joint = plant.get_joint(index)
                if joint.num_velocities() == 1 and hasattr(
                        joint, "set_default_damping"):
                    joint.set_default_damping(float(self.joint_damping))

    def apply(self, plant: MultibodyPlant, context, model_instance) -> None:
        """The parts applied to a context after Finalize: masses, inertias
        and centres of mass."""
        offset = np.asarray(self.com_offset, dtype=float)
        for body in _moving_bodies(plant, model_instance):
            mass = body.default_mass()
            if mass == 0.0:
                continue
            p_com = body.default_com()
            central = body.default_spatial_inertia().Shift(
                p_com).CalcRotationalInertia()
            body.SetSpatialInertiaInBodyFrame(
                context, SpatialInertia.MakeFromCentralInertia(
                    mass * self.mass_scale, p_com + offset,
                    central * self.mass_scale))


def _moving_bodies(plant: MultibodyPlant, model_instance):
    """The bodies of a finalized plant's ``model_instance`` that are not
    welded to the world, except the mismatch payload, in index order."""
    return [plant.get_body(index)
            for index in plant.GetBodyIndices(model_instance)
            if not plant.IsAnchored(plant.get_body(index))
            and plant.get_body(index).name() != "mismatch_payload"]


def _add_model(plant: MultibodyPlant, url: str,
               mismatch: Mismatch | None):
    """Parses ``url`` into ``plant``, adds the mismatch's pre-Finalize
    parts, finalizes; returns the model instance."""
    parser = Parser(plant)
    add_models_package(parser)
    (model_instance,) = parser.AddModels(url=url)
    if mismatch is not None:
        mismatch.add_to(plant, model_instance)
    plant.Finalize()
    return model_instance


def load_plant(url: str, time_step: float = 0.0) -> MultibodyPlant:
    """A finalized standalone MultibodyPlant (no SceneGraph) of one model,
    e.g. a controller's nominal plant."""
    plant = MultibodyPlant(time_step)
    _add_model(plant, url, None)
    return plant


def load_true_plant(url: str, mismatch: Mismatch | None = None):
    """A finalized standalone plant of ``url`` with ``mismatch`` added, and a
    context holding the mismatch's masses: (plant, context)."""
    plant = MultibodyPlant(0.0)
    model_instance = _add_model(plant, url, mismatch)
    context = plant.CreateDefaultContext()
    if mismatch is not None:
        mismatch.apply(plant, context, model_instance)
    return plant, context


def add_plant(builder, url: str, time_step: float = 0.0,
              mismatch: Mismatch | None = None):
    """Adds a MultibodyPlant with SceneGraph of the model at ``url`` to
    ``builder`` and finalizes it; returns (plant, scene_graph). With a
    ``mismatch``, its payload and damping are added before Finalize; call
    ``mismatch.apply(plant, plant_context, model_instance)`` on each context
    for the masses (``simulate_closed_loop`` does)."""
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step)
    _add_model(plant, url, mismatch)
    return plant, scene_graph
