"""A hand-written robot's usual mistakes are one-line errors naming the file,
the element and the fix, before anything runs, on every verb and in the
Python API; the quirks a real URDF has (continuous joints, a fixed joint
mid-chain, actuators in another order than the joints, a prismatic joint, a
massless link that carries a heavy one) keep working; and a model in a ROS
package with meshes loads (a package.xml beside or above the model,
``robot.packages``, ``ROS_PACKAGE_PATH``).

The arm is tests/arm4.py: four joints, a light wrist, no rotor inertia, a
1 kg tool on the true copy.
"""

import re
import textwrap

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from arm4 import WRIST_INERTIA, write_arm4, write_arm4_scenario
from rsdac_drake.study import cli
from rsdac_drake.sim.closed_loop import simulate_closed_loop
from rsdac_drake.control.controller import RobustAdaptiveController
from rsdac_drake.control.params import RdacParams
from rsdac_drake.sim.robots import (ModelError, ModelNotFoundError,
                                check_same_joints, load_plant, validate_model)
from rsdac_drake.study.scenarios import load_scenario, run_scenario
from rsdac_drake.sim.trajectories import SinusoidalTrajectory

NEGATIVE_MASS = ('<mass value="0.4"/>', '<mass value="-0.4"/>')

# id: (options of both files, of the nominal, of the true, a text edit of the
# nominal file, the file named, what the message says)
MISTAKES = {
    "no_transmissions": (
        dict(transmissions=False), {}, {}, None, "arm4_nominal.urdf",
        r"not fully actuated: joints 'j1', 'j2', 'j3', 'j4' have no "
        r"actuator \(0 of 4 velocities actuated\).*<transmission "
        r"name=\"j1_trans\" type=\"transmission_interface/"
        r"SimpleTransmission\"><joint name=\"j1\"/><actuator "
        r"name=\"j1_motor\"/></transmission>"),
    "no_transmissions_true": (
        {}, {}, dict(transmissions=False), None, "arm4_true.urdf",
        r"not fully actuated: joints 'j1', 'j2', 'j3', 'j4'"),
    "wrist_without_inertial": (
        {}, dict(no_inertial=("l4",)), {}, None, "arm4_nominal.urdf",
        r"M\(q\) is singular .*joint 'j4' moves no inertia \(link 'l4' has "
        r"mass 0 kg.*give link 'l4' an <inertial> with a mass > 0"),
    "wrist_of_zero_mass": (
        {}, dict(zero_mass=("l4",)), {}, None, "arm4_nominal.urdf",
        r"M\(q\) is singular .*joint 'j4' .*link 'l4'"),
    "floating_base": (
        dict(weld=False), {}, {}, None, "arm4_nominal.urdf",
        r"link 'base' is not joined to the world, so Drake gives it a "
        r"floating base .*weld it to the world, in a URDF with <joint "
        r"name=\"base_weld\" type=\"fixed\"><parent link=\"world\"/><child "
        r"link=\"base\"/></joint>"),
    "negative_mass": (
        {}, {}, {}, NEGATIVE_MASS, "arm4_nominal.urdf",
        r"link 'l4' <inertial>: mass -0.4 kg is negative"),
    "missing_mesh": (
        dict(mesh="meshes/rod.stl"), {}, {}, None, "arm4_nominal.urdf",
        # Drake's parser's words (drake 1.51), or ours where Drake defers it
        r"(URI 'meshes/rod.stl' resolved to '.*/meshes/rod.stl' which does "
        r"not exist|the mesh of .* is missing: .*/meshes/rod.stl); a "
        r"relative path starts at the model file's folder"),
    "unknown_package": (
        dict(mesh="package://my_robot/meshes/rod.stl"), {}, {}, None,
        "arm4_nominal.urdf",
        r"'package://my_robot/meshes/rod.stl' refers to unknown package "
        r"'my_robot'; register the package: .*'robot.packages'.*"
        r"ROS_PACKAGE_PATH"),
}

# Nominal and true models that are not the same robot.
DIFFERENT = {
    "prismatic_true": (
        dict(prismatic=True),
        r"the nominal and the true model differ: joint 3 is 'j3' \(revolute\)"
        r" in 'robot.nominal_model' \(.*arm4_nominal.urdf\), 'j3' "
        r"\(prismatic\) in 'robot.true_model' \(.*arm4_true.urdf\)"),
    "renamed_joint": (
        dict(joint_names=("j1", "j2", "j3", "wrist")),
        r"joint 4 is 'j4' \(revolute\) in .*, 'wrist' \(revolute\) in"),
    "joints_in_another_order": (
        dict(joint_names=("j1", "j3", "j2", "j4")),
        r"joint 2 is 'j2' \(revolute\) in .*, 'j3' \(revolute\) in"),
    "one_joint_fewer": (
        dict(joints=3),
        r"'robot.true_model' \(.*arm4_true.urdf\) has 3 joints, "
        r"'robot.nominal_model' \(.*\) 4: .*first difference: joint 4 is "
        r"'j4' \(revolute\) in .*, no joint in"),
}


def _write_mistake(folder, mistake):
    both, nominal, true, edit, _, _ = MISTAKES[mistake]
    paths = write_arm4(folder, nominal=nominal, true=true, **both)
    if edit is not None:
        text = paths[0].read_text()
        assert edit[0] in text
        paths[0].write_text(text.replace(*edit))
    return paths


def _campaign(folder):
    path = folder / "camp.yaml"
    path.write_text(textwrap.dedent("""\
        scenario: arm4.yaml
        draws: 2
        dimensions:
          - {name: gains.mu, range: [4.0, 6.0]}
        controllers: [rdac]
        duration: 0.2
        """), encoding="utf-8")
    return path


def _assert_cli_error(capsys, argv, out, pattern):
    assert cli.main(argv + ["--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    errors = [line for line in err.splitlines()
              if line.startswith("rsdac-drake: error: ")]
    assert len(errors) == 1, err
    assert re.search(pattern, errors[0]), errors[0]
    assert not out.exists()


def _verbs(folder):
    scenario = folder / "arm4.yaml"
    return {"run": ["run", str(scenario)],
            "run_idc": ["run", str(scenario), "--controller", "idc"],
            "compare": ["compare", str(scenario)],
            "campaign": ["campaign", str(_campaign(folder))]}


@pytest.mark.parametrize("mistake", sorted(MISTAKES))
def test_a_mistake_is_a_one_line_error_on_every_verb(tmp_path, capsys,
                                                     mistake):
    _write_mistake(tmp_path, mistake)
    write_arm4_scenario(tmp_path)
    *_, culprit, message = MISTAKES[mistake]
    pattern = re.escape(str(tmp_path / culprit)) + ".*" + message
    for verb, argv in _verbs(tmp_path).items():
        _assert_cli_error(capsys, argv, tmp_path / f"out_{verb}", pattern)


@pytest.mark.parametrize("difference", sorted(DIFFERENT))
def test_nominal_and_true_of_different_robots_are_one_error(
        tmp_path, capsys, difference):
    options, message = DIFFERENT[difference]
    write_arm4(tmp_path, true=options)
    write_arm4_scenario(tmp_path)
    for verb, argv in _verbs(tmp_path).items():
        _assert_cli_error(capsys, argv, tmp_path / f"out_{verb}", message)
    nominal, true = (load_plant(str(tmp_path / f"arm4_{k}.urdf"))
                     for k in ("nominal", "true"))
    with pytest.raises(ModelError, match=r"joint|joints"):
        check_same_joints(nominal, true)


def _good_controller(folder):
    nominal, _ = write_arm4(folder / "good")
    return RobustAdaptiveController(load_plant(str(nominal)), RdacParams())


def _trajectory():
    return SinusoidalTrajectory(q0=[0.0, 0.3, 0.05, -0.3], amplitude=[0.05] * 4,
                                frequency=[0.5] * 4)


@pytest.mark.parametrize("mistake", sorted(MISTAKES))
def test_a_mistake_is_a_model_error_in_the_python_api(tmp_path, mistake):
    nominal, true = _write_mistake(tmp_path, mistake)
    culprit = nominal if MISTAKES[mistake][4] == "arm4_nominal.urdf" else true
    message = MISTAKES[mistake][5]
    pattern = re.escape(str(culprit)) + ".*" + message
    visual_only = mistake in ("missing_mesh", "unknown_package")
    if not visual_only:  # a standalone plant parses no visuals
        with pytest.raises(ModelError, match=pattern):
            load_plant(str(culprit))
    with pytest.raises(ModelError, match=pattern):
        validate_model(str(culprit))
    # simulate_closed_loop: before any simulation is built.
    controller = _good_controller(tmp_path)
    with pytest.raises(ModelError, match=pattern):
        simulate_closed_loop(str(culprit), controller, _trajectory(),
                             duration=0.1)
    if visual_only or culprit == true or mistake == "negative_mass":
        return  # (Drake's parser replaces a negative mass, with a warning:
        # only the file shows it)
    # A plant the user parses and finalizes: the controller says the same.
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(culprit))
    plant.Finalize()
    with pytest.raises(ModelError,
                       match="RobustAdaptiveController: nominal_plant: .*"
                       + message):
        RobustAdaptiveController(plant, RdacParams())


# ---- what must keep working ------------------------------------------------
def test_the_new_users_arm_is_what_the_helper_says(tmp_path):
    nominal, true = (load_plant(str(path)) for path in write_arm4(tmp_path))
    M = nominal.CalcMassMatrix(nominal.CreateDefaultContext())
    # The wrist: I_yy about the com plus m d², by hand.
    assert M[3, 3] == pytest.approx(0.00144 + 0.4 * 0.08 ** 2, rel=1e-12)
    assert WRIST_INERTIA == pytest.approx(0.004, abs=1e-4)
    assert true.GetBodyByName("tool").default_mass() == 1.0
    assert nominal.num_actuated_dofs() == 4


@pytest.fixture(scope="module")
def plain_log(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plain")
    write_arm4(folder)
    scenario = load_scenario(write_arm4_scenario(folder,
                                                 controllers=("pd_gravity",)))
    return run_scenario(scenario, warn=lambda message: None)["pd_gravity"]


@pytest.mark.parametrize("options", [
    dict(continuous=True), dict(mid_fixed=True),
    dict(actuator_order=(3, 1, 0, 2)),
    dict(continuous=True, mid_fixed=True, actuator_order=(2, 0, 3, 1))],
    ids=["continuous", "mid_fixed", "actuator_order", "all_three"])
def test_a_urdfs_quirks_give_the_plain_arms_run(tmp_path, plain_log,
                                                options):
    # The same robot written differently: the same run.
    write_arm4(tmp_path, **options)
    scenario = load_scenario(write_arm4_scenario(
        tmp_path, controllers=("pd_gravity",)))
    log = run_scenario(scenario, warn=lambda message: None)["pd_gravity"]
    assert log.q.shape == plain_log.q.shape
    np.testing.assert_allclose(log.q, plain_log.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(log.tau, plain_log.tau, rtol=0,
                               atol=1e-7)
    if "actuator_order" in options:
        plant = load_plant(str(tmp_path / "arm4_nominal.urdf"))
        B = plant.MakeActuationMatrix()
        order = options["actuator_order"]
        assert [int(np.argmax(B[:, k])) for k in range(4)] == list(order)


def test_a_massless_link_carrying_a_heavy_one_is_fine(tmp_path):
    # The true wrist without <inertial> carries the 1 kg tool; l1 without
    # one carries the rest of the arm about j1's axis.
    _, true = write_arm4(tmp_path, true=dict(no_inertial=("l4", "l1")))
    plant = validate_model(str(true))
    M = plant.CalcMassMatrix(plant.CreateDefaultContext())
    assert np.linalg.eigvalsh(M)[0] > 1e-4
    assert plant.GetBodyByName("l4").default_mass() == 0.0


def test_run_on_the_arm_with_every_quirk(tmp_path, capsys):
    import json
    write_arm4(tmp_path, continuous=True, mid_fixed=True,
               actuator_order=(3, 2, 1, 0))
    scenario = write_arm4_scenario(tmp_path, controllers=("pd_gravity",))
    assert cli.main(["run", str(scenario), "--out",
                     str(tmp_path / "res")]) == 0
    metrics = json.loads((tmp_path / "res" / "metrics.json").read_text())
    for label in ("pd_gravity",):
        result = metrics["controllers"][label]["metrics"]
        assert not result["diverged"]
        assert result["rms_error"] < 0.1
    assert "Traceback" not in capsys.readouterr().err


def test_run_on_the_prismatic_arm(tmp_path):
    write_arm4(tmp_path, prismatic=True)
    scenario = load_scenario(write_arm4_scenario(
        tmp_path, controllers=("rdac",)))
    plant = load_plant(str(tmp_path / "arm4_true.urdf"))
    assert plant.GetJointByName("j3").type_name() == "prismatic"
    log = run_scenario(scenario, warn=lambda message: None)["rdac"]
    assert not log.diverged
    # j3 (m) carries the 1.2 kg forearm and the 1 kg tool, unmodelled:
    # within 2 cm of q_d over the run.
    assert np.all(np.isfinite(log.q))
    assert np.max(np.abs(log.q[:, 2] - log.q_d[:, 2])) < 0.02


# ---- a model in a ROS package with meshes -----------------------------------
STL = """\
solid rod
  facet normal 0 0 1
    outer loop
      vertex 0 0 0
      vertex 0.1 0 0
      vertex 0 0.1 0
    endloop
  endfacet
endsolid rod
"""
MESH_URL = "package://my_robot/meshes/rod.stl"


def _package(root, name="my_robot"):
    """A ROS package folder with package.xml and meshes/rod.stl."""
    (root / "meshes").mkdir(parents=True)
    (root / "meshes" / "rod.stl").write_text(STL)
    (root / "package.xml").write_text(textwrap.dedent(f"""\
        <?xml version="1.0"?>
        <package format="2">
          <name>{name}</name>
          <version>0.1.0</version>
          <description>my arm</description>
          <maintainer email="me@example.com">me</maintainer>
          <license>BSD</license>
        </package>
        """))
    return root


def _mesh_files(url, packages=()):
    """The mesh files of the plant add_plant builds from ``url``."""
    from rsdac_drake.sim.robots import add_plant
    from pydrake.systems.framework import DiagramBuilder
    _, scene_graph = add_plant(DiagramBuilder(), url, packages=packages)
    inspector = scene_graph.model_inspector()
    return {str(inspector.GetShape(g).source().path())
            for g in inspector.GetAllGeometryIds()}


@pytest.fixture(autouse=True)
def no_ros_package_path(monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)


@pytest.mark.parametrize("subfolder", ["", "urdf"], ids=["beside", "above"])
def test_a_package_xml_beside_or_above_the_model_is_found(tmp_path,
                                                          subfolder):
    package = _package(tmp_path / "my_robot")
    write_arm4(package / subfolder, mesh=MESH_URL)
    models = package / subfolder
    scenario = load_scenario(write_arm4_scenario(
        tmp_path, nominal=models / "arm4_nominal.urdf",
        true=models / "arm4_true.urdf", controllers=("pd_gravity",)))
    log = run_scenario(scenario, warn=lambda message: None)["pd_gravity"]
    assert not log.diverged and log.t[-1] == pytest.approx(0.2)
    rod = str(package / "meshes" / "rod.stl")
    assert _mesh_files(str(models / "arm4_true.urdf")) == {rod}


def test_ros_package_path_is_honoured(tmp_path, monkeypatch, capsys):
    _package(tmp_path / "workspace" / "src" / "my_robot")
    nominal, true = write_arm4(tmp_path / "models", mesh=MESH_URL)
    scenario = write_arm4_scenario(tmp_path / "models",
                                   controllers=("pd_gravity",))
    with pytest.raises(ModelError, match="unknown package 'my_robot'"):
        validate_model(str(true))
    _assert_cli_error(capsys, ["run", str(scenario)], tmp_path / "out",
                      "unknown package 'my_robot'.*ROS_PACKAGE_PATH")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "workspace"))
    rod = str(tmp_path / "workspace" / "src" / "my_robot" / "meshes"
              / "rod.stl")
    assert _mesh_files(str(true)) == {rod}
    loaded = load_scenario(scenario)
    log = run_scenario(loaded, warn=lambda message: None)["pd_gravity"]
    assert not log.diverged


def test_robot_packages_registers_a_folder(tmp_path, capsys):
    package = _package(tmp_path / "pkgs" / "my_robot")
    write_arm4(tmp_path / "arm", mesh=MESH_URL)
    extra = "robot: {nominal_model: arm4_nominal.urdf, true_model: " \
        "arm4_true.urdf, packages: [../pkgs/my_robot]}\n"
    path = write_arm4_scenario(tmp_path / "arm", controllers=("pd_gravity",))
    text = path.read_text().splitlines()
    path.write_text("\n".join([extra.strip()] + text[1:]) + "\n")
    scenario = load_scenario(path)
    assert scenario.robot.packages == [str(package)]
    log = run_scenario(scenario, warn=lambda message: None)["pd_gravity"]
    assert not log.diverged
    assert _mesh_files(scenario.robot.true_model, [str(package)]) == {
        str(package / "meshes" / "rod.stl")}
    # The model itself named by its package.
    (package / "urdf").mkdir()
    (package / "urdf" / "arm.urdf").write_text(
        (tmp_path / "arm" / "arm4_nominal.urdf").read_text())
    assert load_plant("package://my_robot/urdf/arm.urdf",
                      packages=[str(package)]).num_actuated_dofs() == 4
    with pytest.raises(ModelNotFoundError,
                       match=r"package 'my_robot' \(.*\) has no file "
                       r"'urdf/arn.urdf'.*holds: arm.urdf"):
        load_plant("package://my_robot/urdf/arn.urdf",
                   packages=[str(package)])
    # A folder without package.xml is named.
    path.write_text(path.read_text().replace("../pkgs/my_robot", "../pkgs"))
    _assert_cli_error(capsys, ["run", str(path)], tmp_path / "out",
                      r"'robot.packages\[0\]': .*/pkgs holds no package.xml;"
                      r" give the folder that holds the package's "
                      r"package.xml")


def test_a_missing_mesh_drake_would_defer_is_named(tmp_path):
    # Whatever Drake's parser does with a missing mesh file, a mesh visual
    # whose file is missing is an error before a run is built.
    from pydrake.geometry import Mesh, SceneGraph
    from pydrake.math import RigidTransform
    from pydrake.multibody.tree import SpatialInertia
    from rsdac_drake.sim.robots import _check_visual_files
    plant = MultibodyPlant(0.0)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    body = plant.AddRigidBody("rod", SpatialInertia.SolidSphereWithMass(
        1.0, 0.1))
    missing = tmp_path / "meshes" / "rod.stl"
    plant.RegisterVisualGeometry(body, RigidTransform(), Mesh(str(missing)),
                                 "rod_visual", [0.5, 0.5, 0.5, 1.0])
    plant.Finalize()
    with pytest.raises(ModelError, match=r"my\.urdf: the mesh of "
                       r"'.*rod_visual' is missing: " + re.escape(str(missing))):
        _check_visual_files(plant, scene_graph, "my.urdf")
    missing.parent.mkdir()
    missing.write_text(STL)
    _check_visual_files(plant, scene_graph, "my.urdf")
