"""The shipped robot models (``models/``) and plants built from them.

Each robot has a nominal model (what the controller believes, M₀, C₀, G₀) and
a deliberately mismatched "true" model (what is simulated); docs/models.md
lists every mismatch. The models form a ROS package named ``rsdac_drake``, so
they load as ``package://rsdac_drake/...`` once :func:`add_models_package`
has registered it with a parser.

Wherever a model is named (:func:`load_plant`, :func:`load_true_plant`,
:func:`add_plant`, ``simulate_closed_loop``, a scenario's ``robot`` keys), it
may be given as a plain file path (relative to the working directory, or in
a scenario file to that file's folder), a ``file://`` URL (absolute path) or
a ``package://`` URL. A missing file or package raises
:class:`ModelNotFoundError` naming the path and what exists there
(:func:`resolve_model`).

Packages a model refers to (``package://my_robot/meshes/rod.stl``) are found
as ROS does (:func:`add_packages`): the ``package.xml`` nearest the model
(in its folder or one above it), the folders given as ``packages``, and
``ROS_PACKAGE_PATH``. Every model is parsed with its visuals and checked
before it is used (:func:`check_model`): a model the controller cannot drive
(no actuators, a floating base, a singular mass matrix, an invalid inertia)
raises :class:`ModelError` naming the file, the element and the fix.
"""


import dataclasses
import os
import xml.etree.ElementTree as ElementTree
from pathlib import Path
from typing import List, Optional, Sequence

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import PackageMap, Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import SpatialInertia

from ..control.model_checks import (  # noqa: F401 (re-exported)
    ModelError, _joints, check_model, check_same_joints, transmission_snippet)

PACKAGE_NAME = "rsdac_drake"


def models_path() -> Path:
    """The folder holding ``package.xml`` and the URDFs (installed as package
    data ``rsdac_drake/models``; in a source checkout, ``models/``)."""
    here = Path(__file__).resolve().parents[1]  # the package's root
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
                if not plant.HasBodyNamed(self.payload_link, model_instance):
                    raise ModelError(
                        f"Mismatch.payload_link: the model has no link "
                        f"'{self.payload_link}'; its links: " + ", ".join(
                            plant.get_body(index).name() for index in
                            plant.GetBodyIndices(model_instance)))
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


MODEL_SUFFIXES = (".urdf", ".sdf", ".xml", ".mjcf", ".usd", ".dmd.yaml")
"""File endings listed when a model is not found (the formats Drake's
Parser reads)."""


class ModelNotFoundError(FileNotFoundError):
    """A model file or package that does not exist; the message names the
    key (when known), the path and what exists there."""


def _model_files(folder: Path, limit: int = 12) -> list[str]:
    entries = sorted(folder.iterdir())
    names = [p.name for p in entries
             if p.is_file() and p.name.lower().endswith(MODEL_SUFFIXES)]
    names += [p.name + "/" for p in entries
              if p.is_dir() and not p.name.startswith(".")]
    return names[:limit] + (["..."] if len(names) > limit else [])


def _what_exists(path: Path) -> str:
    """"folder F holds: a.urdf, b/" for the deepest existing ancestor."""
    folder = path.parent
    while not folder.is_dir() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        return ""
    names = _model_files(folder)
    return (f"; {folder} holds: {', '.join(names)}" if names
            else f"; {folder} holds no model files")


PACKAGE_HINT = (
    "register the package: put its package.xml in the model's folder or one "
    "above it, list the package's folder in the scenario's 'robot.packages' "
    "(Python: packages=[...]), or add it to ROS_PACKAGE_PATH")


def package_xml_near(path) -> Optional[Path]:
    """The ``package.xml`` in the folder of the file ``path`` or the nearest
    one in a folder above it; None if there is none."""
    for folder in Path(os.path.abspath(path)).parents:
        candidate = folder / "package.xml"
        if candidate.is_file():
            return candidate
    return None


def check_package_folder(folder, *, base=None, key: str = "") -> str:
    """The absolute path of ``folder`` (relative paths start at ``base``, else
    the working directory), a package's folder holding its ``package.xml``;
    ModelNotFoundError names ``key`` and the folder otherwise."""
    who = f"'{key}': " if key else ""
    path = Path(os.fspath(folder)).expanduser()
    if not path.is_absolute():
        path = Path(base or os.getcwd()) / path
    path = Path(os.path.abspath(path))
    if not (path / "package.xml").is_file():
        what = ("is not a folder" if not path.is_dir()
                else "holds no package.xml")
        raise ModelNotFoundError(
            f"{who}{path} {what}; give the folder that holds the package's "
            f"package.xml{_what_exists(path / 'package.xml')}")
    return str(path)


def _add_package_xml(package_map: PackageMap, xml: Path) -> None:
    try:
        name = ElementTree.parse(xml).getroot().findtext("name", "").strip()
    except ElementTree.ParseError as error:
        raise ModelError(f"{xml}: not a valid package.xml ({error})") from None
    if not name:
        raise ModelError(f"{xml}: the package.xml has no <name>; give it "
                         "<name>my_robot</name>")
    if not package_map.Contains(name):  # the first folder of a name wins
        package_map.AddPackageXml(str(xml))


def add_packages(package_map: PackageMap, *, model_file=None,
                 packages: Sequence = ()) -> None:
    """Registers with ``package_map`` the packages a model may refer to, in
    this order (the first registered of a name wins): the shipped
    ``rsdac_drake`` package; each folder of ``packages`` (a package's folder,
    holding its package.xml); the package.xml nearest ``model_file``
    (:func:`package_xml_near`); and the packages under the folders of
    ``ROS_PACKAGE_PATH`` (Drake's ``PackageMap.PopulateFromRosPackagePath``).
    """
    if not package_map.Contains(PACKAGE_NAME):
        package_map.AddPackageXml(str(models_path() / "package.xml"))
    for folder in packages:
        _add_package_xml(package_map,
                         Path(check_package_folder(folder)) / "package.xml")
    if model_file is not None:
        xml = package_xml_near(model_file)
        if xml is not None:
            _add_package_xml(package_map, xml)
    if os.environ.get("ROS_PACKAGE_PATH", "").strip(os.pathsep + " "):
        package_map.PopulateFromRosPackagePath()


def resolve_model(model, *, base=None, key: str = "",
                  packages: Sequence = ()) -> tuple[str, str]:
    """Where the model named ``model`` is, checked before Drake parses it.

    ``model`` is a plain file path (relative paths start at ``base``, else
    the working directory), a ``file://`` URL (an absolute path) or a
    ``package://PACKAGE/PATH`` URL (the ``rsdac_drake`` package of the
    shipped models, one of ``packages`` or of ``ROS_PACKAGE_PATH``
    (:func:`add_packages`), or a package Drake knows, e.g.
    ``drake_models``). ``key`` names the argument or scenario key in error
    messages.

    Returns ``("file", absolute_path)`` or ``("url", package_url)``. Raises
    :class:`ModelNotFoundError` for a missing file, package or packaged
    file (listing what exists), ValueError for an empty name or another URL
    scheme.
    """
    who = f"'{key}': " if key else ""
    if isinstance(model, os.PathLike):
        model = os.fspath(model)
    if not isinstance(model, str) or not model.strip():
        raise ValueError(f"{who}a model must be a file path, file:// or "
                         f"package:// URL (a string); got {model!r}")
    text = model.strip()
    if text.startswith("package://"):
        package, _, inner = text[len("package://"):].partition("/")
        package_map = PackageMap()
        drakes = set(package_map.GetPackageNames())
        add_packages(package_map, packages=packages)
        if not package or not package_map.Contains(package):
            raise ModelNotFoundError(
                f"{who}{text}: no package named '{package}'; known packages:"
                f" {', '.join(sorted(package_map.GetPackageNames()))}; "
                f"{PACKAGE_HINT}")
        if package not in drakes:  # a local folder (Drake's may download)
            target = Path(package_map.GetPath(package)) / inner
            if not target.is_file():
                raise ModelNotFoundError(
                    f"{who}{text}: package '{package}' "
                    f"({package_map.GetPath(package)}) has no file "
                    f"'{inner}'{_what_exists(target)}")
        return "url", text
    if text.startswith("file://"):
        path = Path(text[len("file://"):])
        if not path.is_absolute():
            raise ValueError(f"{who}{text}: a file:// URL needs an absolute "
                             f"path (file:///abs/path); or give the plain "
                             f"path {text[len('file://'):]!r}")
    elif "://" in text:
        raise ValueError(f"{who}{text}: unsupported URL scheme; give a file "
                         "path, a file:// URL or a package:// URL")
    else:
        path = Path(text).expanduser()
        if not path.is_absolute():
            path = Path(base or os.getcwd()) / path
    path = Path(os.path.abspath(path))
    if not path.is_file():
        given = "" if str(path) == text else f" (given as {text!r})"
        raise ModelNotFoundError(
            f"{who}model file not found: {path}{given}{_what_exists(path)}")
    return "file", str(path)


def _one_line(text) -> str:
    return " ".join(str(text).split())


def _parse_error(url: str, error: Exception) -> ModelError:
    """Drake's parse error as one line, with the fix for the usual ones."""
    message = _one_line(error).rstrip(".")
    if "refers to unknown package" in message:
        message += f"; {PACKAGE_HINT}"
    elif "does not exist" in message:
        message += ("; a relative path starts at the model file's folder; "
                    "fix the path or add the file")
    return ModelError(f"Drake could not parse the model {url}: {message}")


def _urdf_inertia_errors(path: Path) -> None:
    """ModelError for a URDF ``<inertial>`` Drake would replace with a
    warning: a negative mass, or a rotational inertia that is not physically
    valid (a negative principal moment, or one larger than the sum of the
    other two)."""
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError:
        return  # Drake's parser names the XML error
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        where = f"{path}: link '{link.get('name')}' <inertial>"
        try:
            mass_element = inertial.find("mass")
            mass = float(mass_element.get("value", "0")
                         if mass_element is not None else 0.0)
            element = inertial.find("inertia")
            values = {k: float(element.get(k, "0") if element is not None
                               else 0.0)
                      for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
        except ValueError:
            continue  # not a number: Drake's parser names it
        if not mass >= 0.0:
            raise ModelError(f"{where}: mass {mass} kg is negative; give "
                             "<mass value=...> >= 0")
        matrix = np.array(
            [[values["ixx"], values["ixy"], values["ixz"]],
             [values["ixy"], values["iyy"], values["iyz"]],
             [values["ixz"], values["iyz"], values["izz"]]])
        if not np.all(np.isfinite(matrix)):
            continue
        moments = np.linalg.eigvalsh(matrix)
        scale = max(abs(moments).max(), 1e-300)
        if (moments[0] < -1e-9 * scale
                or moments[2] > (moments[0] + moments[1]) * (1 + 1e-9)
                + 1e-12 * scale):
            raise ModelError(
                f"{where}: the inertia (ixx, iyy, izz = {values['ixx']:g}, "
                f"{values['iyy']:g}, {values['izz']:g}; principal moments "
                f"{', '.join(f'{m:.4g}' for m in moments)} kg m²) is not "
                "physically valid: the principal moments must be >= 0 and "
                "none larger than the sum of the other two; check the "
                "values (they are about the centre of mass, in kg m²)")


def _add_model(plant: MultibodyPlant, url: str,
               mismatch: Mismatch | None, packages: Sequence = ()):
    """Parses the model ``url`` (a path, file:// or package:// URL; see
    :func:`resolve_model`) into ``plant`` with the packages of
    :func:`add_packages`, adds the mismatch's pre-Finalize parts, finalizes,
    checks the result (:func:`check_model`); returns the model instance."""
    kind, where = resolve_model(url, key="url", packages=packages)
    parser = Parser(plant)
    add_packages(parser.package_map(),
                 model_file=where if kind == "file" else None,
                 packages=packages)
    try:
        path = (Path(where) if kind == "file"
                else Path(parser.package_map().ResolveUrl(where)))
        if path.suffix.lower() == ".urdf":
            _urdf_inertia_errors(path)
        models = (parser.AddModels(file_name=where) if kind == "file"
                  else parser.AddModels(url=where))
    except RuntimeError as error:
        raise _parse_error(url, error) from None
    if len(models) != 1:
        raise ModelError(f"the model {url} holds {len(models)} model "
                         "instances; give a file with exactly one robot")
    (model_instance,) = models
    if mismatch is not None:
        mismatch.add_to(plant, model_instance)
    plant.Finalize()
    check_model(plant, str(path))
    return model_instance


def _check_visual_files(plant: MultibodyPlant, scene_graph: SceneGraph,
                        where: str) -> None:
    """ModelError for a mesh visual whose file is missing (Drake's parser
    reports it itself; kept for a Drake that defers it)."""
    inspector = scene_graph.model_inspector()
    for geometry in inspector.GetAllGeometryIds():
        shape = inspector.GetShape(geometry)
        source = getattr(shape, "source", None)
        if source is None:
            continue
        mesh = source()
        if mesh.is_path() and not Path(mesh.path()).is_file():
            raise ModelError(
                f"{where}: the mesh of '{inspector.GetName(geometry)}' is "
                f"missing: {mesh.path()}; a relative path starts at the "
                "model file's folder; fix the path or add the file")


def validate_model(url: str, mismatch: Mismatch | None = None,
                   packages: Sequence = ()) -> MultibodyPlant:
    """Parses ``url`` exactly as :func:`add_plant` will (with a SceneGraph,
    so visuals and their meshes and packages are read), checks it
    (:func:`check_model`, missing meshes) and returns the finalized plant.
    ModelError or ModelNotFoundError say what is wrong, before any
    simulation is built."""
    plant = MultibodyPlant(0.0)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    _add_model(plant, url, mismatch, packages)
    _check_visual_files(plant, scene_graph, url)
    return plant


def load_plant(url: str, time_step: float = 0.0,
               packages: Sequence = ()) -> MultibodyPlant:
    """A finalized standalone MultibodyPlant (no SceneGraph) of one model,
    e.g. a controller's nominal plant. ``url``: a file path, a ``file://``
    or a ``package://`` URL (:func:`resolve_model`); ``packages``: folders
    of packages it refers to (:func:`add_packages`). ModelError names what
    makes it unusable (:func:`check_model`)."""
    plant = MultibodyPlant(time_step)
    _add_model(plant, url, None, packages)
    return plant


def load_true_plant(url: str, mismatch: Mismatch | None = None,
                    packages: Sequence = ()):
    """A finalized standalone plant of ``url`` with ``mismatch`` added, and a
    context holding the mismatch's masses: (plant, context)."""
    plant = MultibodyPlant(0.0)
    model_instance = _add_model(plant, url, mismatch, packages)
    context = plant.CreateDefaultContext()
    if mismatch is not None:
        mismatch.apply(plant, context, model_instance)
    return plant, context


def add_plant(builder, url: str, time_step: float = 0.0,
              mismatch: Mismatch | None = None, packages: Sequence = ()):
    """Adds a MultibodyPlant with SceneGraph of the model at ``url`` to
    ``builder`` and finalizes it; returns (plant, scene_graph). With a
    ``mismatch``, its payload and damping are added before Finalize; call
    ``mismatch.apply(plant, plant_context, model_instance)`` on each context
    for the masses (``simulate_closed_loop`` does). ``packages``: as for
    :func:`load_plant`."""
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step)
    _add_model(plant, url, mismatch, packages)
    _check_visual_files(plant, scene_graph, url)
    return plant, scene_graph
