"""Tests of the matched-gain InverseDynamicsController baseline. Expected
values come from the closed-form two-link model (Spong, Robot Modeling and
Control), never from ManipulatorDynamics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint, SpatialInertia

from rsdac_drake.baselines import make_idc, matched_idc_gains
from rsdac_drake.params import RdacParams
from rsdac_drake.robots import get_robot, load_plant

# Shipped two-link nominal model (docs/models.md).
M1 = M2 = 1.0
L1 = 1.0
LC1 = LC2 = 0.5
I1 = I2 = 1.0 / 12.0


def cf_M(q):
    c2 = math.cos(q[1])
    m11 = M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2) + I1 + I2
    m12 = M2 * (LC2**2 + L1 * LC2 * c2) + I2
    m22 = M2 * LC2**2 + I2
    return np.array([[m11, m12], [m12, m22]])


def cf_C(q, v):
    h = -M2 * L1 * LC2 * math.sin(q[1])
    return np.array([[h * v[1], h * (v[0] + v[1])], [-h * v[0], 0.0]])


def cf_G(q, g):
    c1, c12 = math.cos(q[0]), math.cos(q[0] + q[1])
    return np.array([(M1 * LC1 + M2 * L1) * g * c1 + M2 * LC2 * g * c12,
                     M2 * LC2 * g * c12])


@pytest.fixture(scope="module")
def two_link():
    return load_plant(get_robot("two_link").nominal_url)


@pytest.fixture(scope="module")
def iiwa():
    return load_plant(get_robot("iiwa14").nominal_url)


@pytest.fixture(scope="module")
def g(two_link):
    return float(np.linalg.norm(two_link.gravity_field().gravity_vector()))


PARAMS = [RdacParams(mu=10.0, k_a=20.0),
          RdacParams(mu=[3.0, 7.0], k_a=[50.0, 4.0])]
Q_REFS = [np.zeros(2), np.array([0.4, -1.1]), np.array([-2.0, 2.5])]


@pytest.mark.parametrize("q_ref", Q_REFS)
@pytest.mark.parametrize("params", PARAMS, ids=["scalar", "joint"])
def test_matched_gains_closed_form(two_link, params, q_ref):
    mu = np.ones(2) * np.asarray(params.mu, float)
    k_a = np.ones(2) * np.asarray(params.k_a, float)
    m = np.diag(cf_M(q_ref))
    kp, kd = matched_idc_gains(two_link, params, q_ref)
    kp, kd = np.asarray(kp, float), np.asarray(kd, float)
    assert kp.shape == kd.shape == (2,)
    np.testing.assert_allclose(kp, mu * k_a / m, rtol=1e-12)
    np.testing.assert_allclose(kd, mu + k_a / m, rtol=1e-12)
    for i in range(2):
        poles = np.sort(np.roots([1.0, kd[i], kp[i]]).real)
        wanted = np.sort([-mu[i], -k_a[i] / m[i]])
        np.testing.assert_allclose(poles, wanted, rtol=1e-9)
        assert np.all(np.abs(np.roots([1.0, kd[i], kp[i]]).imag) < 1e-9)


def test_matched_gains_depend_on_q_ref(two_link):
    params = PARAMS[0]
    kp0, _ = matched_idc_gains(two_link, params, np.array([0.0, 0.0]))
    kp1, _ = matched_idc_gains(two_link, params, np.array([0.0, 2.0]))
    assert kp1[0] > kp0[0]  # m_11 shrinks as cos q2 falls
    np.testing.assert_allclose(kp1[1], kp0[1], rtol=1e-12)  # m_22 constant


def test_matched_gains_iiwa_uses_diagonal_of_mass_matrix(iiwa):
    # docs/models.md: diag M(0) ≈ [3.454, 8.560, 3.414, 4.255, 1.333, 1.179,
    # 1.163] kg m² (includes the reflected rotor inertia).
    m = np.array([3.454, 8.560, 3.414, 4.255, 1.333, 1.179, 1.163])
    params = RdacParams(mu=10.0, k_a=20.0)
    kp, kd = matched_idc_gains(iiwa, params, np.zeros(7))
    np.testing.assert_allclose(kp, 10.0 * 20.0 / m, rtol=2e-3)
    np.testing.assert_allclose(kd, 10.0 + 20.0 / m, rtol=2e-3)


def test_make_idc_ports(two_link, iiwa):
    for plant in (two_link, iiwa):
        n = plant.num_velocities()
        idc = make_idc(plant, RdacParams(), np.zeros(n))
        inputs = {idc.get_input_port(i).get_name(): idc.get_input_port(i)
                  for i in range(idc.num_input_ports())}
        assert set(inputs) == {"estimated_state", "desired_state",
                               "desired_acceleration"}
        assert inputs["estimated_state"].size() == 2 * n
        assert inputs["desired_state"].size() == 2 * n
        assert inputs["desired_acceleration"].size() == n
        assert idc.HasOutputPort("generalized_force")
        assert idc.GetOutputPort("generalized_force").size() == n


@pytest.mark.parametrize("params", PARAMS, ids=["scalar", "joint"])
def test_make_idc_torque_uses_matched_gains(two_link, g, params):
    """Drake's IDC: τ = M(q)(q̈_d + k_p (q_d - q) + k_d (q̇_d - q̇))
    + C(q, q̇) q̇ + G(q), with the matched k_p, k_d (written here from the
    formula, not from matched_idc_gains)."""
    q_ref = np.array([0.4, -1.1])
    mu = np.ones(2) * np.asarray(params.mu, float)
    k_a = np.ones(2) * np.asarray(params.k_a, float)
    m = np.diag(cf_M(q_ref))
    kp, kd = mu * k_a / m, mu + k_a / m
    idc = make_idc(two_link, params, q_ref)
    ctx = idc.CreateDefaultContext()
    rng = np.random.default_rng(12)
    for _ in range(3):
        q, v = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        q_d, v_d = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        a_d = rng.uniform(-3, 3, 2)
        idc.GetInputPort("estimated_state").FixValue(
            ctx, np.concatenate([q, v]))
        idc.GetInputPort("desired_state").FixValue(
            ctx, np.concatenate([q_d, v_d]))
        idc.GetInputPort("desired_acceleration").FixValue(ctx, a_d)
        vdot = a_d + kp * (q_d - q) + kd * (v_d - v)
        expected = cf_M(q) @ vdot + cf_C(q, v) @ v + cf_G(q, g)
        np.testing.assert_allclose(
            idc.GetOutputPort("generalized_force").Eval(ctx), expected,
            rtol=1e-9, atol=1e-10)


def test_make_idc_rejects_unsuitable_plant():
    plant = MultibodyPlant(0.0)
    body = plant.AddRigidBody("link", SpatialInertia.SolidBoxWithMass(
        1.0, 1.0, 0.1, 0.1))
    joint = plant.AddJoint(RevoluteJoint("joint", plant.world_frame(),
                                         body.body_frame(), [0.0, 0.0, 1.0]))
    plant.AddJointActuator("motor", joint)
    with pytest.raises(ValueError, match="make_idc"):
        make_idc(plant, RdacParams(), np.zeros(1))
