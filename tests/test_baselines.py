"""Tests of the baselines: the matched-gain InverseDynamicsController, PD +
gravity and the fixed-bound sliding-mode controller. Expected values come
from the closed-form two-link model (Spong, Robot Modeling and Control) and
the formulas written out here, never from ManipulatorDynamics; closed-loop
tests check known behaviour (PD + exact gravity regulates; a sliding mode
with a bound above the load rejects it, and chatters)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (FixedOffsetFrame, RevoluteJoint,
                                    SpatialInertia)

from rsdac_drake.baselines.classical import (PdGravityController, SlidingModeController,
                                   make_idc, matched_idc_gains,
                                   matched_pd_gains)
from rsdac_drake.sim.closed_loop import simulate_closed_loop
from rsdac_drake.control.controller import RobustAdaptiveController
from rsdac_drake.analysis.metrics import (max_error, rms_error, settling_time,
                                 torque_total_variation_rate)
from rsdac_drake.control.params import RdacParams
from rsdac_drake.sim.robots import get_robot
from rsdac_drake.sim.trajectories import (MinimumJerkTrajectory,
                                      SinusoidalTrajectory)
from rsdac_drake.sim.uncertainty import StepDisturbance, UnstructuredUncertainty
from spong import coriolis_matrix as cf_C  # closed form, tests/spong.py
from spong import gravity as cf_G
from spong import mass_matrix as cf_M


# Fixtures two_link, iiwa (nominal plants) and g: tests/conftest.py.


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


# ---------------------------------------------------------------------------
# Helpers for the LeafSystem baselines
# ---------------------------------------------------------------------------
def _chain_plant(n, actuator_order, effort_limits=None):
    """A planar chain of n boxes on revolute z joints (gravity along -z, so
    G = 0), actuators declared in ``actuator_order``."""
    plant = MultibodyPlant(0.0)
    parent = plant.world_frame()
    joints = []
    for i in range(n):
        body = plant.AddRigidBody(
            f"link{i}", SpatialInertia.SolidBoxWithMass(1.0, 1.0, 0.1, 0.1))
        joints.append(plant.AddJoint(RevoluteJoint(
            f"joint{i}", parent, body.body_frame(), [0.0, 0.0, 1.0])))
        parent = plant.AddFrame(FixedOffsetFrame(
            f"tip{i}", body.body_frame(), RigidTransform([1.0, 0.0, 0.0])))
    for i in actuator_order:
        if effort_limits is None:
            plant.AddJointActuator(f"motor{i}", joints[i])
        else:
            plant.AddJointActuator(f"motor{i}", joints[i], effort_limits[i])
    plant.Finalize()
    return plant


def _fix(system, ctx, x, x_d, a_d=None):
    system.GetInputPort("estimated_state").FixValue(ctx, np.asarray(x, float))
    system.GetInputPort("desired_state").FixValue(ctx, np.asarray(x_d, float))
    if a_d is not None:
        system.GetInputPort("desired_acceleration").FixValue(
            ctx, np.asarray(a_d, float))


def _input_names(system):
    return [system.get_input_port(i).get_name()
            for i in range(system.num_input_ports())]


def _output_names(system):
    return [system.get_output_port(i).get_name()
            for i in range(system.num_output_ports())]


# ---------------------------------------------------------------------------
# matched_pd_gains
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("q_ref", Q_REFS)
@pytest.mark.parametrize("params", PARAMS, ids=["scalar", "joint"])
def test_matched_pd_gains_closed_form_and_poles(two_link, params, q_ref):
    mu = np.ones(2) * np.asarray(params.mu, float)
    k_a = np.ones(2) * np.asarray(params.k_a, float)
    m = np.diag(cf_M(q_ref))
    kp, kd = matched_pd_gains(two_link, params, q_ref)
    np.testing.assert_allclose(kp, mu * k_a, rtol=1e-12)
    np.testing.assert_allclose(kd, k_a + mu * m, rtol=1e-12)
    for i in range(2):
        # m ë + k_d ė + k_p e = 0  →  roots of m s² + k_d s + k_p.
        roots = np.roots([m[i], kd[i], kp[i]])
        np.testing.assert_allclose(np.sort(roots.real),
                                   np.sort([-mu[i], -k_a[i] / m[i]]),
                                   rtol=1e-9)
        assert np.all(np.abs(roots.imag) < 1e-9)


def test_matched_pd_gains_iiwa(iiwa):
    # diag M(0) of the iiwa (docs/models.md, rotor inertia included).
    m = np.array([3.454, 8.560, 3.414, 4.255, 1.333, 1.179, 1.163])
    kp, kd = matched_pd_gains(iiwa, RdacParams(mu=10.0, k_a=20.0), np.zeros(7))
    np.testing.assert_allclose(kp, np.full(7, 200.0), rtol=1e-12)
    np.testing.assert_allclose(kd, 20.0 + 10.0 * m, rtol=2e-3)


@pytest.mark.parametrize("q_ref", [[0.0], [0.0, 0.0, 0.0], [0.0, np.nan]],
                         ids=["short", "long", "nan"])
def test_matched_pd_gains_bad_q_ref(two_link, q_ref):
    with pytest.raises(ValueError, match="q_ref"):
        matched_pd_gains(two_link, RdacParams(), q_ref)


# ---------------------------------------------------------------------------
# PdGravityController
# ---------------------------------------------------------------------------
def test_pd_ports_match_inverse_dynamics_controller(two_link, iiwa):
    for plant in (two_link, iiwa):
        n = plant.num_velocities()
        pd = PdGravityController(plant, 100.0, 20.0)
        idc = make_idc(plant, RdacParams(), np.zeros(n))
        assert _input_names(pd) == ["estimated_state", "desired_state",
                                    "desired_acceleration"]
        for name in _input_names(idc):
            assert pd.GetInputPort(name).size() == idc.GetInputPort(
                name).size()
        assert _output_names(pd) == ["generalized_force", "actuation"]
        assert pd.GetOutputPort("generalized_force").size() == n
        assert pd.GetOutputPort("actuation").size() == n
        assert pd.get_output_port_generalized_force().get_name() == \
            "generalized_force"
        assert pd.get_output_port_actuation().get_name() == "actuation"
        assert pd.get_input_port_estimated_state().get_name() == \
            "estimated_state"
        assert pd.get_input_port_desired_state().get_name() == \
            "desired_state"
        assert pd.get_input_port_desired_acceleration().get_name() == \
            "desired_acceleration"
        assert pd.num_joints == n
        # The acceleration is accepted and unused: no feedthrough from it.
        force = pd.get_output_port_generalized_force().get_index()
        assert pd.HasDirectFeedthrough(0, force)
        assert pd.HasDirectFeedthrough(1, force)
        assert not pd.HasDirectFeedthrough(2, force)


@pytest.mark.parametrize("gains", [(50.0, 8.0), ([80.0, 30.0], [12.0, 3.0])],
                         ids=["scalar", "joint"])
def test_pd_torque_closed_form(two_link, g, gains):
    kp, kd = gains
    pd = PdGravityController(two_link, kp, kd)
    np.testing.assert_array_equal(pd.kp, np.ones(2) * kp)
    np.testing.assert_array_equal(pd.kd, np.ones(2) * kd)
    ctx = pd.CreateDefaultContext()
    rng = np.random.default_rng(3)
    for _ in range(4):
        q, v = rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 2)
        q_d, v_d = rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 2)
        # desired_acceleration left unconnected: it is never evaluated.
        _fix(pd, ctx, np.concatenate([q, v]), np.concatenate([q_d, v_d]))
        expected = (cf_G(q, g) - np.asarray(kp) * (q - q_d)
                    - np.asarray(kd) * (v - v_d))
        np.testing.assert_allclose(pd.GetOutputPort(
            "generalized_force").Eval(ctx), expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(pd.GetOutputPort("actuation").Eval(ctx),
                                   expected, rtol=1e-12, atol=1e-12)


def test_pd_two_contexts_and_clone(two_link, g):
    pd = PdGravityController(two_link, 40.0, 6.0)
    ctx_a, ctx_b = pd.CreateDefaultContext(), pd.CreateDefaultContext()
    x_a, x_b = np.array([0.3, -0.2, 0.1, 0.0]), np.array([-1.0, 2.0, 0, 1])
    _fix(pd, ctx_a, x_a, np.zeros(4))
    _fix(pd, ctx_b, x_b, np.zeros(4))
    out = pd.GetOutputPort("generalized_force")

    def expected(x):
        return cf_G(x[:2], g) - 40.0 * x[:2] - 6.0 * x[2:]
    np.testing.assert_allclose(out.Eval(ctx_a), expected(x_a), atol=1e-12)
    np.testing.assert_allclose(out.Eval(ctx_b), expected(x_b), atol=1e-12)
    clone = ctx_a.Clone()
    np.testing.assert_allclose(out.Eval(clone), expected(x_a), atol=1e-12)
    _fix(pd, clone, x_b, np.zeros(4))
    np.testing.assert_allclose(out.Eval(clone), expected(x_b), atol=1e-12)
    np.testing.assert_allclose(out.Eval(ctx_a), expected(x_a), atol=1e-12)


def test_pd_actuation_is_B_inverse_T_permuted_actuators():
    plant = _chain_plant(3, actuator_order=[1, 2, 0])
    B = np.asarray(plant.MakeActuationMatrix(), float)
    assert not np.allclose(B, np.eye(3)) and not np.allclose(B, B.T)
    pd = PdGravityController(plant, [1.0, 2.0, 3.0], [0.5, 0.25, 0.125])
    ctx = pd.CreateDefaultContext()
    x = np.array([0.1, 0.2, -0.3, 0.5, -0.4, 0.2])
    _fix(pd, ctx, x, np.zeros(6))
    T = np.array(pd.GetOutputPort("generalized_force").Eval(ctx))
    # Horizontal chain: G = 0, so T = -k_p e - k_d ė exactly.
    np.testing.assert_allclose(
        T, -np.array([1.0, 2.0, 3.0]) * x[:3]
        - np.array([0.5, 0.25, 0.125]) * x[3:], atol=1e-12)
    u = np.array(pd.GetOutputPort("actuation").Eval(ctx))
    np.testing.assert_allclose(B @ u, T, atol=1e-12)
    assert not np.allclose(u, T)


@pytest.mark.parametrize("kp, kd, name", [
    (0.0, 1.0, "kp"), (-1.0, 1.0, "kp"), (np.nan, 1.0, "kp"),
    (np.inf, 1.0, "kp"), ([1.0, 2.0, 3.0], 1.0, "kp"), ([[1.0, 1.0]], 1.0,
                                                         "kp"),
    ("big", 1.0, "kp"), (1.0, 0.0, "kd"), (1.0, [1.0, -1.0], "kd"),
    (1.0, [1.0], "kd")], ids=repr)
def test_pd_bad_gains_raise(two_link, kp, kd, name):
    with pytest.raises(ValueError, match=f"PdGravityController: {name}"):
        PdGravityController(two_link, kp, kd)


def test_pd_rejects_unsuitable_plant():
    plant = MultibodyPlant(0.0)
    body = plant.AddRigidBody("link", SpatialInertia.SolidBoxWithMass(
        1.0, 1.0, 0.1, 0.1))
    plant.AddJoint(RevoluteJoint("joint", plant.world_frame(),
                                 body.body_frame(), [0.0, 0.0, 1.0]))
    plant.Finalize()  # no actuator
    with pytest.raises(ValueError, match="PdGravityController.*actuated"):
        PdGravityController(plant, 1.0, 1.0)


@pytest.mark.parametrize("port", ["estimated_state", "desired_state"])
def test_pd_non_finite_input_raises_naming_port(two_link, port):
    pd = PdGravityController(two_link, 10.0, 1.0)
    ctx = pd.CreateDefaultContext()
    _fix(pd, ctx, np.zeros(4), np.zeros(4))
    bad = np.zeros(4)
    bad[1] = np.nan if port == "estimated_state" else np.inf
    pd.GetInputPort(port).FixValue(ctx, bad)
    with pytest.raises(RuntimeError, match=f"'{port}'"):
        pd.GetOutputPort("generalized_force").Eval(ctx)


def test_pd_regulates_the_exact_model(two_link):
    """PD + exact gravity compensation makes a set point asymptotically
    stable (Takegaki and Arimoto 1981): on the nominal model itself the
    error dies out."""
    q_set = [0.3, 0.5]
    hold = MinimumJerkTrajectory([q_set, q_set], 1.0)
    params = RdacParams()
    pd = PdGravityController(two_link, *matched_pd_gains(two_link, params,
                                                         q_set))
    log = simulate_closed_loop(get_robot("two_link").nominal_url, pd, hold,
                               duration=2.0, initial_error=[0.2, -0.2])
    norms = np.linalg.norm(log.e, axis=1)
    assert norms[0] == pytest.approx(math.hypot(0.2, 0.2))
    assert norms[log.t >= 1.0].max() < 2e-3
    assert norms[-1] < 1e-4


# ---------------------------------------------------------------------------
# SlidingModeController
# ---------------------------------------------------------------------------
SMC_OUTPUTS = ["generalized_force", "actuation", "sliding_variable",
               "nominal_torque", "robust_torque"]


def _smc_expected(params, g, x, x_d, a_d, rho, eps=0.0):
    """T^n, T^r, e_s written from the formulas, with the closed-form model."""
    mu = np.ones(2) * np.asarray(params.mu, float)
    k_a = np.ones(2) * np.asarray(params.k_a, float)
    q, v, q_d, v_d = x[:2], x[2:], x_d[:2], x_d[2:]
    e, e_dot = q - q_d, v - v_d
    e_r_dot = v_d - mu * e
    e_r_ddot = np.asarray(a_d) - mu * e_dot
    e_s = e_dot + mu * e
    T_n = (cf_M(q_d) @ e_r_ddot + cf_C(q_d, v_d) @ e_r_dot + cf_G(q_d, g)
           - k_a * e_s)
    x_e = math.sqrt(float(e @ e + e_dot @ e_dot))
    rho_value = sum(c * x_e**j for j, c in enumerate(np.atleast_1d(rho)))
    norm = math.sqrt(float(e_s @ e_s))
    den = max(norm, eps)
    T_r = np.zeros(2) if den == 0.0 else -rho_value * e_s / den
    return T_n, T_r, e_s


def test_smc_ports(two_link, iiwa):
    for plant in (two_link, iiwa):
        n = plant.num_velocities()
        smc = SlidingModeController(plant, RdacParams(), 5.0)
        assert _input_names(smc) == ["estimated_state", "desired_state",
                                     "desired_acceleration"]
        assert _output_names(smc) == SMC_OUTPUTS
        for name in SMC_OUTPUTS:
            assert smc.GetOutputPort(name).size() == n
        assert smc.GetInputPort("estimated_state").size() == 2 * n
        assert smc.GetInputPort("desired_state").size() == 2 * n
        assert smc.GetInputPort("desired_acceleration").size() == n
        assert smc.num_continuous_states() == 0
        assert smc.num_discrete_state_groups() == 0


@pytest.mark.parametrize("rho", [7.5, [2.0, 3.0, 0.5]], ids=["const", "poly"])
@pytest.mark.parametrize("params", PARAMS, ids=["scalar", "joint"])
def test_smc_law_closed_form(two_link, g, params, rho):
    smc = SlidingModeController(two_link, params, rho)
    np.testing.assert_array_equal(smc.bound_coefficients,
                                  np.atleast_1d(rho))
    ctx = smc.CreateDefaultContext()
    rng = np.random.default_rng(21)
    for _ in range(4):
        x, x_d = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4)
        a_d = rng.uniform(-3, 3, 2)
        _fix(smc, ctx, x, x_d, a_d)
        T_n, T_r, e_s = _smc_expected(params, g, x, x_d, a_d, rho)
        out = {name: np.array(smc.GetOutputPort(name).Eval(ctx))
               for name in SMC_OUTPUTS}
        np.testing.assert_allclose(out["nominal_torque"], T_n, rtol=1e-9,
                                   atol=1e-10)
        np.testing.assert_allclose(out["robust_torque"], T_r, rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(out["sliding_variable"], e_s, rtol=1e-12,
                                   atol=1e-14)
        np.testing.assert_allclose(out["generalized_force"], T_n + T_r,
                                   rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(out["actuation"], T_n + T_r, rtol=1e-9,
                                   atol=1e-10)
        # |T^r| is the bound itself: a unit vector times ρ(‖x_e‖).
        x_e = math.hypot(*(x - x_d))
        rho_value = np.polynomial.polynomial.polyval(x_e, np.atleast_1d(rho))
        assert np.linalg.norm(out["robust_torque"]) == pytest.approx(
            rho_value, rel=1e-12)
        assert smc.bound(x_e) == pytest.approx(rho_value, rel=1e-12)


def test_smc_robust_term_is_zero_on_the_surface(two_link, g):
    params = RdacParams(mu=4.0)
    smc = SlidingModeController(two_link, params, 3.0)
    ctx = smc.CreateDefaultContext()
    e = np.array([0.25, -0.5])          # e_s = ė + μ e = 0 exactly
    x_d = np.array([0.125, 0.25, 0.5, -0.5])   # dyadic: no rounding
    x = np.concatenate([x_d[:2] + e, x_d[2:] - 4.0 * e])
    _fix(smc, ctx, x, x_d, [1.0, -1.0])
    np.testing.assert_array_equal(smc.GetOutputPort("sliding_variable").Eval(
        ctx), np.zeros(2))
    np.testing.assert_array_equal(smc.GetOutputPort("robust_torque").Eval(
        ctx), np.zeros(2))


def test_smc_boundary_layer(two_link, g):
    params = RdacParams(mu=2.0, k_a=5.0)
    eps = 0.5
    smc = SlidingModeController(two_link, params, 4.0, boundary_layer=eps)
    assert smc.boundary_layer == eps
    ctx = smc.CreateDefaultContext()
    x_d = np.array([0.3, -0.3, 0.2, 0.1])
    for e_s_wanted, inside in (([0.1, -0.2], True), ([0.6, 0.8], False)):
        # e = 0, ė = e_s: ‖x_e‖ = ‖e_s‖.
        x = x_d + np.concatenate([np.zeros(2), e_s_wanted])
        _fix(smc, ctx, x, x_d, [0.0, 0.0])
        T_r = np.array(smc.GetOutputPort("robust_torque").Eval(ctx))
        e_s = np.asarray(e_s_wanted)
        if inside:   # linear: -ρ e_s / ε
            np.testing.assert_allclose(T_r, -4.0 * e_s / eps, rtol=1e-12)
        else:        # the signum law: -ρ e_s / ‖e_s‖ (‖e_s‖ = 1)
            np.testing.assert_allclose(T_r, -4.0 * e_s, rtol=1e-12)
        _, expected, _ = _smc_expected(params, g, x, x_d, [0.0, 0.0], 4.0,
                                       eps)
        np.testing.assert_allclose(T_r, expected, rtol=1e-12)


@pytest.mark.parametrize("bound", [0.0, -1.0, np.nan, np.inf, [], [0.0, 0.0],
                                   [1.0, -0.5], [1.0, np.nan], [[1.0, 2.0]],
                                   True, "rho", None], ids=repr)
def test_smc_bad_bound_raises(two_link, bound):
    with pytest.raises(ValueError, match="SlidingModeController: bound"):
        SlidingModeController(two_link, RdacParams(), bound)


@pytest.mark.parametrize("eps", [-0.1, np.nan, np.inf, "wide", True],
                         ids=repr)
def test_smc_bad_boundary_layer_raises(two_link, eps):
    with pytest.raises(ValueError, match="boundary_layer"):
        SlidingModeController(two_link, RdacParams(), 1.0,
                              boundary_layer=eps)


def test_smc_bad_params_raise(two_link):
    with pytest.raises(ValueError, match="params must be an RdacParams"):
        SlidingModeController(two_link, {"mu": 1.0}, 1.0)
    with pytest.raises(ValueError, match="mu"):
        SlidingModeController(two_link, RdacParams(mu=[1.0, 2.0, 3.0]), 1.0)


@pytest.mark.parametrize("port", ["estimated_state", "desired_state",
                                  "desired_acceleration"])
def test_smc_non_finite_input_raises_naming_port(two_link, port):
    smc = SlidingModeController(two_link, RdacParams(), 1.0)
    ctx = smc.CreateDefaultContext()
    _fix(smc, ctx, np.zeros(4), np.zeros(4), np.zeros(2))
    size = smc.GetInputPort(port).size()
    bad = np.zeros(size)
    bad[-1] = np.nan
    smc.GetInputPort(port).FixValue(ctx, bad)
    for name in ("generalized_force", "robust_torque"):
        with pytest.raises(RuntimeError, match=f"'{port}'"):
            smc.GetOutputPort(name).Eval(ctx)


def test_smc_rejects_a_step_load_and_chatters(two_link):
    """On the exact model (1 ms discrete plant), a step load of 5.8 N m is
    below ρ = 8 N m: the sliding mode rejects it, where T^n alone (RDAC's
    nominal part) is left with an offset. The price is chattering: the
    torque's total variation per second is two orders of magnitude larger."""
    params = RdacParams()
    url = get_robot("two_link").nominal_url
    traj = SinusoidalTrajectory([0.3, 0.5], [0.6, 0.8], [0.25, 0.35])
    logs = {}
    for name, ctrl in (
            ("smc", SlidingModeController(two_link, params, 8.0)),
            ("nominal", RobustAdaptiveController(two_link, params,
                                                  use_robust_term=False))):
        load = UnstructuredUncertainty(
            2, disturbance=StepDisturbance(0.5, [5.0, -3.0]))
        logs[name] = simulate_closed_loop(
            url, ctrl, traj, duration=2.0, uncertainty=load,
            initial_error=[0.1, -0.1], time_step=1e-3)
    smc, nominal = logs["smc"], logs["nominal"]
    assert rms_error(smc.t, smc.e, 1.0) < 0.3 * rms_error(nominal.t,
                                                          nominal.e, 1.0)
    assert settling_time(smc.t, smc.e, 0.01) < 1.0
    assert settling_time(nominal.t, nominal.e, 0.01) is None
    assert torque_total_variation_rate(smc.t, smc.tau) > 30.0 * \
        torque_total_variation_rate(nominal.t, nominal.tau)


def test_smc_boundary_layer_runs_in_continuous_time(two_link):
    traj = SinusoidalTrajectory([0.3, 0.5], [0.6, 0.8], [0.25, 0.35])
    smc = SlidingModeController(two_link, RdacParams(), 8.0,
                                boundary_layer=0.01)
    log = simulate_closed_loop(get_robot("two_link").nominal_url, smc, traj,
                               duration=1.5, initial_error=[0.1, -0.1])
    assert max_error(log.t, log.e, 1.0) < 1e-3
    e_s = log.diagnostics["sliding_variable"]
    np.testing.assert_allclose(e_s, log.e_dot + 10.0 * log.e, atol=1e-9)
