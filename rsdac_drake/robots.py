"""The shipped robot models (``models/``) and plants built from them.

Each robot has a nominal model (what the controller believes, M₀, C₀, G₀) and
a deliberately mismatched "true" model (what is simulated); docs/models.md
lists every mismatch. The models form a ROS package named ``rsdac_drake``, so
they load as ``package://rsdac_drake/...`` once :func:`add_models_package`
has registered it with a parser.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant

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


def load_plant(url: str, time_step: float = 0.0) -> MultibodyPlant:
    """A finalized standalone MultibodyPlant (no SceneGraph) of one model,
    e.g. a controller's nominal plant."""
    plant = MultibodyPlant(time_step)
    parser = Parser(plant)
    add_models_package(parser)
    parser.AddModels(url=url)
    plant.Finalize()
    return plant


def add_plant(builder, url: str, time_step: float = 0.0):
    """Adds a MultibodyPlant with SceneGraph of the model at ``url`` to
    ``builder`` and finalizes it; returns (plant, scene_graph)."""
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step)
    parser = Parser(plant)
    add_models_package(parser)
    parser.AddModels(url=url)
    plant.Finalize()
    return plant, scene_graph
