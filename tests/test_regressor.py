"""The regressor Y(q, v, a, b) against independent computations: the
project's M a + C(q, v) b + G (two inverse-dynamics calls on the float
plant), Drake's CalcInverseDynamics with b = v, finite differences of the
float inverse dynamics in θ, and closed-form lumped parameters."""

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (MultibodyForces, SpatialInertia,
                                    UnitInertia)

from rsdac_drake.control.dynamics import ManipulatorDynamics
from rsdac_drake.baselines.regressor import (InertialParameterRegressor,
                                   parameter_scales)
from rsdac_drake.sim.robots import Mismatch, get_robot, load_true_plant

# An arm the defaults were never tuned on: three revolute joints about z, y
# and x, off-axis centres of mass, products of inertia, a tool welded to the
# last link, and drives with reflected rotor inertia.
UNSEEN_ARM = """<?xml version="1.0"?>
<robot name="unseen_arm">
  <link name="base"/>
  <joint name="weld" type="fixed"><parent link="world"/><child link="base"/>
  </joint>
  <link name="a1"><inertial><origin xyz="0.02 -0.01 0.15"/><mass value="2.3"/>
    <inertia ixx="0.031" ixy="0.002" ixz="-0.001" iyy="0.027" iyz="0.003"
             izz="0.009"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="100" velocity="5"/></joint>
  <link name="a2"><inertial><origin xyz="0.21 0.03 -0.02"/><mass value="1.7"/>
    <inertia ixx="0.004" ixy="-0.001" ixz="0.0007" iyy="0.022" iyz="0.0002"
             izz="0.025"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="a1"/><child link="a2"/>
    <origin xyz="0 0 0.3" rpy="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="5"/></joint>
  <link name="a3"><inertial><origin xyz="0.1 -0.02 0.01"/><mass value="0.9"/>
    <inertia ixx="0.002" ixy="0.0001" ixz="0" iyy="0.006" iyz="-0.0003"
             izz="0.007"/></inertial></link>
  <joint name="j3" type="revolute"><parent link="a2"/><child link="a3"/>
    <origin xyz="0.4 0 0" rpy="0 0.2 0.1"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="5"/></joint>
  <link name="tool"><inertial><origin xyz="0.03 0 0.02"/><mass value="0.4"/>
    <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0003"/>
    </inertial></link>
  <joint name="tool_weld" type="fixed"><parent link="a3"/><child link="tool"/>
    <origin xyz="0.2 0.01 0" rpy="0.1 0 0"/></joint>
  <transmission><type>transmission_interface/SimpleTransmission</type>
    <joint name="j1"/><actuator name="m1"/></transmission>
  <transmission><type>transmission_interface/SimpleTransmission</type>
    <joint name="j2"/><actuator name="m2"/></transmission>
  <transmission><type>transmission_interface/SimpleTransmission</type>
    <joint name="j3"/><actuator name="m3"/></transmission>
</robot>
"""


@pytest.fixture(scope="module")
def unseen_arm():
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(UNSEEN_ARM, "urdf")
    for k, index in enumerate(plant.GetJointActuatorIndices()):
        actuator = plant.get_mutable_joint_actuator(index)
        actuator.set_default_rotor_inertia(1e-4 * (k + 1))
        actuator.set_default_gear_ratio(50.0)
    plant.Finalize()
    return plant


@pytest.fixture(scope="module")
def arms(plants, unseen_arm):
    return {"two_link": plants["two_link", "nominal"],
            "iiwa14": plants["iiwa14", "nominal"], "unseen": unseen_arm}


def random_states(n, count, seed):
    rng = np.random.default_rng(seed)
    return [tuple(rng.uniform(-2.0, 2.0, n) for _ in range(4))
            for _ in range(count)]


@pytest.mark.parametrize("name", ["two_link", "iiwa14", "unseen"])
def test_y_theta0_is_the_manipulator_torque(arms, name):
    plant = arms[name]
    regressor = InertialParameterRegressor(plant)
    dynamics = ManipulatorDynamics(plant)
    n = plant.num_velocities()
    I_r = regressor.known_reflected_inertia
    for q, v, a, b in random_states(n, 8, seed=1):
        Y = regressor.calc(q, v, a, b)
        expected = dynamics.manipulator_torque(q, v, b, a)
        np.testing.assert_allclose(Y @ regressor.theta0 + I_r * a, expected,
                                   rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ["two_link", "iiwa14", "unseen"])
def test_y_with_b_equal_v_is_drakes_inverse_dynamics(arms, name):
    plant = arms[name]
    regressor = InertialParameterRegressor(plant)
    context = plant.CreateDefaultContext()
    forces = MultibodyForces(plant)
    n = plant.num_velocities()
    for q, v, a, _ in random_states(n, 5, seed=2):
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        expected = (plant.CalcInverseDynamics(context, a, forces)
                    - plant.CalcGravityGeneralizedForces(context))
        np.testing.assert_allclose(
            regressor.model_torque(q, v, a, v, regressor.theta0), expected,
            rtol=0, atol=1e-9)


def _set_theta(plant, context, regressor, theta):
    """Writes θ (10 per body) into a float context, validity unchecked."""
    for k, name in enumerate(regressor.body_names):
        t = theta[10 * k:10 * k + 10]
        m = t[0]
        plant.GetBodyByName(name).SetSpatialInertiaInBodyFrame(
            context, SpatialInertia(m, t[1:4] / m, UnitInertia(*(t[4:] / m)),
                                    True))


@pytest.mark.parametrize("name", ["two_link", "iiwa14", "unseen"])
def test_columns_are_finite_differences_of_inverse_dynamics(arms, name):
    # A second method: perturb θ in a float context and difference.
    plant = arms[name]
    regressor = InertialParameterRegressor(plant)
    context = plant.CreateDefaultContext()
    dynamics = ManipulatorDynamics(plant, context)
    theta0 = regressor.theta0
    scales = parameter_scales(regressor)
    (q, v, a, b), = random_states(plant.num_velocities(), 1, seed=3)
    Y = regressor.calc(q, v, a, b)
    for k in range(regressor.num_parameters):
        h = 1e-3 * scales[k]
        torques = []
        for sign in (1.0, -1.0):
            theta = theta0.copy()
            theta[k] += sign * h
            _set_theta(plant, context, regressor, theta)
            torques.append(dynamics.manipulator_torque(q, v, b, a))
        column = (torques[0] - torques[1]) / (2.0 * h)
        np.testing.assert_allclose(Y[:, k], column, rtol=1e-6,
                                   atol=1e-6 * max(1.0, np.abs(Y).max()),
                                   err_msg=regressor.parameter_names[k])


def test_parameter_count_and_names(arms):
    assert InertialParameterRegressor(arms["iiwa14"]).num_parameters == 70
    two = InertialParameterRegressor(arms["two_link"])
    assert two.num_parameters == 20
    assert two.parameter_names[:2] == ("link1.m", "link1.m*cx")
    # The welded tool is part of a3's composite, not a body of its own.
    unseen = InertialParameterRegressor(arms["unseen"])
    assert unseen.body_names == ("a1", "a2", "a3")
    withf = InertialParameterRegressor(arms["iiwa14"], viscous_friction=True,
                                       adapt_reflected_inertia=True)
    assert withf.num_parameters == 84
    assert withf.parameter_names[-1] == "F_v[6]"


def test_two_link_lumped_parameters_in_closed_form(arms):
    regressor = InertialParameterRegressor(arms["two_link"])
    # Uniform 1 kg rods of 1 m about the joint (origin): I_yy = m l² / 3.
    t = regressor.theta0
    np.testing.assert_allclose(t[[0, 1, 5]], [1.0, 0.5, 1.0 / 3.0],
                               atol=1e-12)
    # The mismatch recipe: 1.3 x, a 0.8 kg sphere at the tip of link 2.
    mismatch = Mismatch(mass_scale=1.3, payload_mass=0.8,
                        payload_radius=0.05, payload_offset=[1.0, 0.0, 0.0])
    plant, context = load_true_plant(get_robot("two_link").nominal_url,
                                     mismatch)
    theta = regressor.parameters_of(plant, context)
    sphere = 0.4 * 0.8 * 0.05**2
    np.testing.assert_allclose(theta[10:12], [1.3 + 0.8, 1.3 * 0.5 + 0.8],
                               atol=1e-12)
    np.testing.assert_allclose(theta[15], 1.3 / 3.0 + 0.8 + sphere,
                               atol=1e-12)
    np.testing.assert_allclose(theta[:10], 1.3 * np.where(
        np.arange(10) == 0, 1.0, 1.0) * t[:10], atol=1e-12)


@pytest.mark.parametrize("name", ["two_link", "iiwa14"])
def test_true_robot_parameters_reproduce_its_dynamics(plants, name):
    # θ of the true robot (other masses, a payload welded on) through the
    # nominal regressor gives the true plant's torque.
    robot = get_robot(name)
    nominal = plants[name, "nominal"]
    regressor = InertialParameterRegressor(nominal)
    mismatch = Mismatch(mass_scale=1.2, com_offset=[0.01, 0.0, 0.02],
                        payload_mass=1.5, payload_offset=[0.05, 0.0, 0.1])
    plant, context = load_true_plant(robot.nominal_url, mismatch)
    theta = regressor.parameters_of(plant, context)
    dynamics = ManipulatorDynamics(plant, context)
    for q, v, a, b in random_states(nominal.num_velocities(), 4, seed=4):
        np.testing.assert_allclose(
            regressor.model_torque(q, v, a, b, theta),
            dynamics.manipulator_torque(q, v, b, a), rtol=0, atol=1e-9)


def test_viscous_friction_columns(arms):
    plant = arms["iiwa14"]
    regressor = InertialParameterRegressor(plant, viscous_friction=True)
    np.testing.assert_allclose(regressor.theta0[-7:], 0.5)  # URDF damping
    q, v, a, b = random_states(7, 1, seed=5)[0]
    plain = InertialParameterRegressor(plant)
    np.testing.assert_allclose(
        regressor.model_torque(q, v, a, b, regressor.theta0),
        plain.model_torque(q, v, a, b, plain.theta0) + 0.5 * b, atol=1e-9)


def test_adapted_reflected_inertia_has_the_known_value(arms):
    plant = arms["iiwa14"]
    adapted = InertialParameterRegressor(plant, adapt_reflected_inertia=True)
    assert np.all(adapted.known_reflected_inertia == 0.0)
    # gear ratio² × rotor inertia from the URDF: 160² × 1.321e-4.
    np.testing.assert_allclose(adapted.theta0[70], 160.0**2 * 1.321e-4)
    q, v, a, b = random_states(7, 1, seed=6)[0]
    np.testing.assert_allclose(
        adapted.model_torque(q, v, a, b, adapted.theta0),
        ManipulatorDynamics(plant).manipulator_torque(q, v, b, a), atol=1e-9)


def test_bad_inputs(arms, two_link):
    regressor = InertialParameterRegressor(two_link)
    with pytest.raises(ValueError, match="q must have 2 values"):
        regressor.calc(np.zeros(3), np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="θ must have 20 values"):
        regressor.model_torque(np.zeros(2), np.zeros(2), np.zeros(2),
                               np.zeros(2), np.zeros(5))
    unfinished = MultibodyPlant(0.0)
    with pytest.raises(ValueError, match="not finalized"):
        InertialParameterRegressor(unfinished)
    with pytest.raises(ValueError, match="has 7 velocities"):
        regressor.parameters_of(arms["iiwa14"],
                                arms["iiwa14"].CreateDefaultContext())


@pytest.mark.parametrize("name", ["two_link", "iiwa14"])
def test_shipped_true_models_parameters_reproduce_their_dynamics(plants,
                                                                 name):
    # The shipped true URDFs (the iiwa's payload is a link of its own,
    # welded to the flange) map onto the nominal regressor too.
    regressor = InertialParameterRegressor(plants[name, "nominal"])
    plant, context = load_true_plant(get_robot(name).true_url)
    theta = regressor.parameters_of(plant, context)
    assert np.linalg.norm(theta - regressor.theta0) > 0.05 * np.linalg.norm(
        theta)
    dynamics = ManipulatorDynamics(plant, context)
    for q, v, a, b in random_states(plant.num_velocities(), 3, seed=7):
        np.testing.assert_allclose(
            regressor.model_torque(q, v, a, b, theta),
            dynamics.manipulator_torque(q, v, b, a), rtol=0, atol=1e-9)
