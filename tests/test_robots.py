"""The shipped models against their documentation.

Every expected number is typed in from docs/models.md or
tests/reference/iiwa14.md (our copy of the values of Drake's iiwa 14 model,
RobotLocomotion/models iiwa_description/urdf/iiwa14_no_collision.urdf at
commit deee02d4d79937e112cb428e638e7ee44d51305f), or is derived from them
here by a textbook formula. A test checks the typed-in iiwa numbers against
that copy.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.tree import BodyIndex

from rsdac_drake.sim.robots import (PACKAGE_NAME, ROBOTS, get_robot, load_plant,
                                models_path)

MODELS = [(name, kind) for name in ROBOTS for kind in ("nominal", "true")]
IDS = [f"{n}-{k}" for n, k in MODELS]
NUM_JOINTS = {"two_link": 2, "iiwa14": 7}

# ---- tests/reference/iiwa14.md -------------------------------------------------------------
IIWA_JOINTS = [f"iiwa_joint_{i}" for i in range(1, 8)]
IIWA_POSITION_LIMIT = [2.967, 2.094, 2.967, 2.094, 2.967, 2.094, 3.054]
IIWA_VELOCITY_LIMIT = [1.483, 1.483, 1.745, 1.309, 2.269, 2.356, 2.356]
IIWA_EFFORT_LIMIT = [320, 320, 176, 176, 110, 40, 40]
IIWA_GEAR_RATIO = [160, 160, 160, 160, 100, 160, 160]
IIWA_ROTOR_INERTIA = [1.321e-4] * 5 + [4.54e-5] * 2
IIWA_DIAG_M0 = [3.45, 8.56, 3.41, 4.26, 1.33, 1.18, 1.16]
# link: (mass, com, (Ixx, Iyy, Izz) about the com)
IIWA_LINKS = {
    0: (5.0, (-0.1, 0, 0.07), (0.05, 0.06, 0.03)),
    1: (5.76, (0, -0.03, 0.12), (0.033, 0.0333, 0.0123)),
    2: (6.35, (0.0003, 0.059, 0.042), (0.0305, 0.011, 0.0304)),
    3: (3.5, (0, 0.03, 0.13), (0.025, 0.0238, 0.0076)),
    4: (3.5, (0, 0.067, 0.034), (0.017, 0.006, 0.0164)),
    5: (3.5, (0.0001, 0.021, 0.076), (0.01, 0.0087, 0.00449)),
    6: (1.8, (0, 0.0006, 0.0004), (0.0049, 0.0047, 0.0036)),
    7: (1.2, (0, 0, 0.02), (0.001, 0.001, 0.001)),
}
# docs/models.md, iiwa14_true.urdf rules (links 1-7 only) and payload.
IIWA_MASS_FACTOR = 1.15
IIWA_INERTIA_FACTOR = 1.15
IIWA_COM_DZ = 0.01
IIWA_PAYLOAD_MASS = 2.0
IIWA_DAMPING = {"nominal": 0.5, "true": 2.0}

# ---- docs/models.md, two-link ----------------------------------------------
TWO_LINK = {
    # m1, m2, lc1, lc2, I1 (iyy), I2 (iyy)
    "nominal": dict(m1=1.0, m2=1.0, lc1=0.5, lc2=0.5, I1=1 / 12, I2=1 / 12),
    "true": dict(m1=1.3, m2=1.4, lc1=0.55, lc2=0.6, I1=1.3 / 12,
                 I2=1.4 / 12),
}
TWO_LINK_L1 = TWO_LINK_L2 = 1.0
TWO_LINK_PAYLOAD = dict(nominal=0.0, true=0.5)  # at the tip of link 2
PAYLOAD_RADIUS = 0.05
TWO_LINK_DAMPING = {"nominal": 0.0, "true": 0.5}


def total_mass(plant):
    context = plant.CreateDefaultContext()
    if hasattr(plant, "CalcTotalMass"):
        return plant.CalcTotalMass(context)
    world = plant.world_body().index()
    bodies = (plant.get_body(BodyIndex(i)) for i in range(plant.num_bodies()))
    return sum(b.default_mass() for b in bodies if b.index() != world)


def body_inertia_about_com(body):
    spatial = body.default_spatial_inertia()  # about the body origin
    return spatial.Shift(body.default_com()).CalcRotationalInertia() \
        .CopyToFullMatrix3()


REFERENCE = Path(__file__).resolve().parent / "reference" / "iiwa14.md"


def test_typed_in_iiwa_numbers_match_the_reference_copy():
    text = REFERENCE.read_text(encoding="utf-8")
    links = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0].split(" ")[0].isdigit():
            links[int(cells[0].split(" ")[0])] = (
                float(cells[1]),
                tuple(float(x) for x in cells[2].split(",")),
                tuple(float(x) for x in cells[3].split(",")))
    assert links == {k: (m, tuple(map(float, c)), tuple(map(float, i)))
                     for k, (m, c, i) in IIWA_LINKS.items()}
    effort = text.split("- effort (N m):", 1)[1].splitlines()[0]
    assert [float(x) for x in effort.split(",")] == IIWA_EFFORT_LIMIT
    velocity = text.split("- velocity (rad/s):", 1)[1].splitlines()[0]
    assert [float(x) for x in velocity.split(",")] == IIWA_VELOCITY_LIMIT
    assert "1.321e-4" in text and "4.54e-5" in text
    assert "160 (100 on joint 5)" in text


# ---------------------------------------------------------------------------
def test_robot_table():
    assert set(ROBOTS) == {"two_link", "iiwa14"}
    for name, robot in ROBOTS.items():
        assert get_robot(name) is robot
        assert robot.name == name
        for url in (robot.nominal_url, robot.true_url):
            prefix = f"package://{PACKAGE_NAME}/"
            assert url.startswith(prefix)
            assert (models_path() / url[len(prefix):]).is_file()


@pytest.mark.parametrize("key", MODELS, ids=IDS)
def test_models_load_fully_actuated(plants, key):
    plant = plants[key]
    n = NUM_JOINTS[key[0]]
    assert plant.is_finalized()
    assert plant.num_positions() == n
    assert plant.num_velocities() == n
    assert plant.num_actuators() == n
    assert plant.num_actuated_dofs() == plant.num_velocities()


@pytest.mark.parametrize("key", MODELS, ids=IDS)
def test_gravity_is_documented(plants, key):
    np.testing.assert_allclose(plants[key].gravity_field().gravity_vector(),
                               [0, 0, -9.81], rtol=0, atol=1e-12)


def test_get_robot_unknown_name():
    with pytest.raises(ValueError) as info:
        get_robot("nope")
    message = str(info.value)
    assert "nope" in message
    for name in ("two_link", "iiwa14"):
        assert name in message


def test_models_path_has_package_xml():
    path = models_path()
    assert isinstance(path, Path)
    assert (path / "package.xml").is_file()
    assert f"<name>{PACKAGE_NAME}</name>" in (path / "package.xml").read_text()


# ---- iiwa14 ----------------------------------------------------------------
def test_iiwa_nominal_mass_matrix_diagonal_at_zero(plants):
    plant = plants["iiwa14", "nominal"]
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, np.zeros(7))
    np.testing.assert_allclose(np.diag(plant.CalcMassMatrix(context)),
                               IIWA_DIAG_M0, rtol=0, atol=0.01)


@pytest.mark.parametrize("kind", ["nominal", "true"])
def test_iiwa_limits(plants, kind):
    plant = plants["iiwa14", kind]
    for i, name in enumerate(IIWA_JOINTS):
        joint = plant.GetJointByName(name)
        actuator = plant.GetJointActuatorByName(f"{name}_motor")
        assert actuator.joint().name() == name
        assert actuator.effort_limit() == pytest.approx(IIWA_EFFORT_LIMIT[i])
        np.testing.assert_allclose(joint.velocity_upper_limits(),
                                   [IIWA_VELOCITY_LIMIT[i]], rtol=1e-12)
        np.testing.assert_allclose(joint.velocity_lower_limits(),
                                   [-IIWA_VELOCITY_LIMIT[i]], rtol=1e-12)
        np.testing.assert_allclose(joint.position_upper_limits(),
                                   [IIWA_POSITION_LIMIT[i]], rtol=1e-12)
        np.testing.assert_allclose(joint.position_lower_limits(),
                                   [-IIWA_POSITION_LIMIT[i]], rtol=1e-12)


@pytest.mark.parametrize("kind", ["nominal", "true"])
def test_iiwa_reflected_rotor_inertia(plants, kind):
    plant = plants["iiwa14", kind]
    context = plant.CreateDefaultContext()
    q = np.linspace(-1.0, 1.0, 7)
    plant.SetPositions(context, q)
    M_with = plant.CalcMassMatrix(context)
    expected = []
    for i, name in enumerate(IIWA_JOINTS):
        actuator = plant.GetJointActuatorByName(f"{name}_motor")
        reflected = IIWA_GEAR_RATIO[i] ** 2 * IIWA_ROTOR_INERTIA[i]
        expected.append(reflected)
        assert actuator.default_gear_ratio() == pytest.approx(
            IIWA_GEAR_RATIO[i], rel=1e-12)
        assert actuator.default_rotor_inertia() == pytest.approx(
            IIWA_ROTOR_INERTIA[i], rel=1e-12)
        assert actuator.default_reflected_inertia() == pytest.approx(
            reflected, rel=1e-12)
        actuator.SetRotorInertia(context, 0.0)  # in this context only
    # The rotor inertia enters M(q) only as a diagonal term.
    M_without = plant.CalcMassMatrix(context)
    np.testing.assert_allclose(M_with - M_without, np.diag(expected),
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("link", range(8))
def test_iiwa_link_inertias(plants, link):
    mass, com, principal = IIWA_LINKS[link]
    name = f"iiwa_link_{link}"
    factor_m = IIWA_MASS_FACTOR if link > 0 else 1.0
    factor_i = IIWA_INERTIA_FACTOR if link > 0 else 1.0
    dz = IIWA_COM_DZ if link > 0 else 0.0
    for kind, fm, fi, shift in (("nominal", 1.0, 1.0, 0.0),
                                ("true", factor_m, factor_i, dz)):
        body = plants["iiwa14", kind].GetBodyByName(name)
        assert body.default_mass() == pytest.approx(fm * mass, rel=1e-12)
        np.testing.assert_allclose(body.default_com(),
                                   np.add(com, [0, 0, shift]), rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(body_inertia_about_com(body),
                                   fi * np.diag(principal), rtol=0,
                                   atol=1e-12)


def test_iiwa_payload(plants):
    nominal, true = plants["iiwa14", "nominal"], plants["iiwa14", "true"]
    assert not nominal.HasBodyNamed("payload")
    body = true.GetBodyByName("payload")
    assert body.default_mass() == pytest.approx(IIWA_PAYLOAD_MASS)
    sphere = 0.4 * IIWA_PAYLOAD_MASS * PAYLOAD_RADIUS**2
    np.testing.assert_allclose(body_inertia_about_com(body),
                               sphere * np.eye(3), rtol=0, atol=1e-12)
    # Welded to iiwa_link_ee at (0, 0, 0.05); the ee is 0.045 from link 7.
    context = true.CreateDefaultContext()
    X = true.CalcRelativeTransform(context, true.GetFrameByName("iiwa_link_7"),
                                   body.body_frame())
    np.testing.assert_allclose(X.translation(), [0, 0, 0.095], atol=1e-12)


def test_iiwa_total_mass(plants):
    links_1_to_7 = sum(IIWA_LINKS[i][0] for i in range(1, 8))
    nominal = IIWA_LINKS[0][0] + links_1_to_7  # link_ee is massless
    true = IIWA_LINKS[0][0] + IIWA_MASS_FACTOR * links_1_to_7 \
        + IIWA_PAYLOAD_MASS
    assert total_mass(plants["iiwa14", "nominal"]) == pytest.approx(
        nominal, rel=1e-12)
    assert total_mass(plants["iiwa14", "true"]) == pytest.approx(
        true, rel=1e-12)


@pytest.mark.parametrize("kind", ["nominal", "true"])
def test_iiwa_joint_damping(plants, kind):
    plant = plants["iiwa14", kind]
    for name in IIWA_JOINTS:
        assert plant.GetJointByName(name).default_damping() == \
            pytest.approx(IIWA_DAMPING[kind])


# ---- two-link --------------------------------------------------------------
@pytest.mark.parametrize("kind", ["nominal", "true"])
def test_two_link_limits_and_drives(plants, kind):
    plant = plants["two_link", kind]
    for name in ("joint1", "joint2"):
        joint = plant.GetJointByName(name)
        actuator = plant.GetJointActuatorByName(f"{name}_motor")
        assert actuator.joint().name() == name
        assert actuator.effort_limit() == pytest.approx(200.0)
        np.testing.assert_allclose(joint.velocity_upper_limits(), [10.0])
        np.testing.assert_allclose(joint.position_upper_limits(), [6.28])
        np.testing.assert_allclose(joint.position_lower_limits(), [-6.28])
        assert actuator.default_reflected_inertia() == 0.0
        assert joint.default_damping() == pytest.approx(
            TWO_LINK_DAMPING[kind])


def test_two_link_total_mass(plants):
    p_nom, p_true = TWO_LINK["nominal"], TWO_LINK["true"]
    nominal = p_nom["m1"] + p_nom["m2"]  # base is massless
    assert total_mass(plants["two_link", "nominal"]) == pytest.approx(
        nominal, rel=1e-12)
    true = nominal + (p_true["m1"] - p_nom["m1"]) \
        + (p_true["m2"] - p_nom["m2"]) + TWO_LINK_PAYLOAD["true"]
    assert total_mass(plants["two_link", "true"]) == pytest.approx(
        true, rel=1e-12)


def _two_link_with_payload(q, m1, m2, lc1, lc2, I1, I2, mp, g):
    """Spong's two-link M and G with a point-like solid sphere (mass mp,
    radius r) rigidly at the tip of link 2: link 2 becomes a composite body
    with mass m2 + mp, first moment m2 lc2 + mp l2 and inertia about joint 2
    J2 = I2 + m2 lc2² + Ip + mp l2²."""
    l1, l2 = TWO_LINK_L1, TWO_LINK_L2
    Ip = 0.4 * mp * PAYLOAD_RADIUS**2
    mass2 = m2 + mp
    moment2 = m2 * lc2 + mp * l2
    J2 = I2 + m2 * lc2**2 + Ip + mp * l2**2
    c2 = math.cos(q[1])
    M11 = m1 * lc1**2 + I1 + mass2 * l1**2 + J2 + 2 * l1 * moment2 * c2
    M12 = J2 + l1 * moment2 * c2
    M22 = J2
    G1 = (m1 * lc1 + mass2 * l1) * g * math.cos(q[0]) \
        + moment2 * g * math.cos(q[0] + q[1])
    G2 = moment2 * g * math.cos(q[0] + q[1])
    return np.array([[M11, M12], [M12, M22]]), np.array([G1, G2])


@pytest.mark.parametrize("kind", ["nominal", "true"])
def test_two_link_matches_documented_parameters(plants, kind):
    plant = plants["two_link", kind]
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(3)
    for _ in range(4):
        q = rng.uniform(-np.pi, np.pi, 2)
        plant.SetPositions(context, q)
        M_ref, G_ref = _two_link_with_payload(
            q, mp=TWO_LINK_PAYLOAD[kind], g=9.81, **TWO_LINK[kind])
        np.testing.assert_allclose(plant.CalcMassMatrix(context), M_ref,
                                   rtol=1e-10, atol=1e-10)
        # Drake returns the generalized force of gravity, -G.
        np.testing.assert_allclose(
            -plant.CalcGravityGeneralizedForces(context), G_ref,
            rtol=1e-10, atol=1e-10)


# ---- a model named by path, file:// or package:// URL ----------------------
def test_a_users_urdf_loads_by_path_file_url_and_relative_path(
        tmp_path, monkeypatch):
    from user_arm import LINKS, three_link_urdf
    from rsdac_drake import load_true_plant
    path = three_link_urdf(tmp_path)
    monkeypatch.chdir(tmp_path)
    for name in (str(path), path, f"file://{path}", "arm3.urdf",
                 "./arm3.urdf"):
        plant = load_plant(name)
        assert plant.num_velocities() == plant.num_actuators() == 3
        assert total_mass(plant) == pytest.approx(sum(m for m, _ in LINKS))
    plant, _ = load_true_plant("arm3.urdf")
    assert plant.num_velocities() == 3


def test_shipped_models_load_by_package_url_and_by_path():
    for name in ROBOTS:
        robot = get_robot(name)
        path = models_path() / robot.true_url.split(f"{PACKAGE_NAME}/", 1)[1]
        by_url, by_path = load_plant(robot.true_url), load_plant(path)
        assert total_mass(by_url) == pytest.approx(total_mass(by_path))
        assert by_url.num_velocities() == NUM_JOINTS[name]


@pytest.mark.parametrize("name, expected", [
    ("arm4.urdf", r"'url': model file not found: .*arm4.urdf \(given as "
     r"'arm4.urdf'\); .* holds: arm3.urdf"),
    ("file:///nowhere/arm3.urdf", r"model file not found: /nowhere/arm3"),
    (f"package://{PACKAGE_NAME}/two_link/two_link_tru.urdf",
     r"has no file 'two_link/two_link_tru.urdf'; .*two_link holds: "
     r"two_link_nominal.urdf, two_link_true.urdf"),
    ("package://no_such_package/arm.urdf",
     r"no package named 'no_such_package'; known packages: .*rsdac_drake"),
])
def test_a_missing_model_names_the_path_and_what_exists(
        tmp_path, monkeypatch, name, expected):
    from user_arm import three_link_urdf
    from rsdac_drake.sim.robots import ModelNotFoundError
    three_link_urdf(tmp_path)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ModelNotFoundError, match=expected):
        load_plant(name)
    assert issubclass(ModelNotFoundError, FileNotFoundError)


@pytest.mark.parametrize("name, expected", [
    ("file://arm3.urdf", r"needs an absolute path"),
    ("http://example.com/arm3.urdf", r"unsupported URL scheme"),
    ("", r"must be a file path, file:// or package:// URL"),
])
def test_a_malformed_model_name_says_which_forms_work(name, expected):
    with pytest.raises(ValueError, match=expected):
        load_plant(name)
