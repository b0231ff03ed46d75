"""Tests of RobustAdaptiveController against an independent evaluation of the
law (eqs. 2, 7-9 as docs/theory.md restates them).

Expected values never come from rsdac_drake.control.law or ManipulatorDynamics:

- two-link: the closed-form textbook model (Spong, Robot Modeling and
  Control) with the shipped nominal parameters (docs/models.md);
- iiwa14: M from Drake's recursive Newton-Euler inverse dynamics (columns of
  CalcInverseDynamics at v = 0), the Christoffel-symbol C from autodiff of the
  mass matrix in q, and G from autodiff of the potential energy in q.
"""

from __future__ import annotations

import math

import numpy as np
import spong
import pytest
from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (FixedOffsetFrame, MultibodyForces,
                                    RevoluteJoint, SpatialInertia)

from rsdac_drake.baselines.classical import make_idc
from rsdac_drake.control.controller import RobustAdaptiveController
from rsdac_drake.control.params import RdacParams

RTOL = 1e-9
ATOL = 1e-10

OUTPUT_NAMES = ("generalized_force", "actuation", "sliding_variable",
                "nominal_torque", "robust_torque", "bound_estimates",
                "adaptive_state")
INPUT_NAMES = ("estimated_state", "desired_state", "desired_acceleration")



# ---------------------------------------------------------------------------
# Fixtures
# ---------------------------------------------------------------------------
# Fixtures two_link, iiwa (nominal plants) and g: tests/conftest.py.


# ---------------------------------------------------------------------------
# Independent models
# ---------------------------------------------------------------------------
class TwoLinkClosedForm:
    """The textbook two-link planar elbow arm (tests/spong.py)."""

    def __init__(self, g):
        self.g = g

    def M(self, q):
        return spong.mass_matrix(q)

    def C(self, q, v):
        return spong.coriolis_matrix(q, v)

    def G(self, q):
        return spong.gravity(q, self.g)


class DrakeIndependentModel:
    """M, Christoffel C and G of a plant, by routes the package does not use.
    """

    def __init__(self, plant):
        self.plant = plant
        self.n = plant.num_velocities()
        self.context = plant.CreateDefaultContext()
        self.ad_plant = plant.ToAutoDiffXd()
        self.ad_context = self.ad_plant.CreateDefaultContext()

    def M(self, q):
        # Columns of M by Newton-Euler inverse dynamics at v = 0, no forces.
        p, ctx, n = self.plant, self.context, self.n
        p.SetPositions(ctx, q)
        p.SetVelocities(ctx, np.zeros(n))
        forces = MultibodyForces(p)
        return np.column_stack([
            p.CalcInverseDynamics(ctx, np.eye(n)[j], forces)
            for j in range(n)])

    def dM_dq(self, q):
        self.ad_plant.SetPositions(self.ad_context,
                                   InitializeAutoDiff(q).reshape(-1))
        Mad = self.ad_plant.CalcMassMatrix(self.ad_context)
        return ExtractGradient(Mad.reshape(-1)).reshape(self.n, self.n,
                                                        self.n)

    def C(self, q, v):
        # Christoffel symbols: C_ij = ½ Σ_k (∂_k M_ij + ∂_j M_ik - ∂_i M_jk) v_k
        d = self.dM_dq(q)  # d[i, j, k] = ∂M_ij / ∂q_k
        return 0.5 * (np.einsum("ijk,k->ij", d, v)
                      + np.einsum("ikj,k->ij", d, v)
                      - np.einsum("jki,k->ij", d, v))

    def G(self, q):
        # G = ∂U/∂q (gravity potential energy).
        self.ad_plant.SetPositions(self.ad_context,
                                   InitializeAutoDiff(q).reshape(-1))
        U = self.ad_plant.CalcPotentialEnergy(self.ad_context)
        return ExtractGradient(np.array([U])).reshape(-1)


# ---------------------------------------------------------------------------
# Independent evaluation of the law, written from docs/theory.md
# ---------------------------------------------------------------------------
def expected_law(params, model, n, t, x, x_d, a_d, a_hat, b_hat,
                 use_robust_term=True):
    q, v = np.asarray(x[:n], float), np.asarray(x[n:], float)
    q_d, v_d = np.asarray(x_d[:n], float), np.asarray(x_d[n:], float)
    a_d = np.asarray(a_d, float)
    a_hat = np.asarray(a_hat, float)
    b_hat = np.asarray(b_hat, float)
    mu = np.ones(n) * np.asarray(params.mu, float)
    k_a = np.ones(n) * np.asarray(params.k_a, float)
    p = params.p
    lam_r = np.ones(3) * np.asarray(params.lambda_r, float)
    lam_u = np.ones(p + 1) * np.asarray(params.lambda_u, float)

    e = q - q_d
    e_dot = v - v_d
    e_r_dot = v_d - mu * e
    e_r_ddot = a_d - mu * e_dot
    e_s = v - e_r_dot
    x_e_norm = math.sqrt(float(np.sum(e * e) + np.sum(e_dot * e_dot)))
    e_s_norm = math.sqrt(float(np.sum(e_s * e_s)))

    T_n = (model.M(q_d) @ e_r_ddot + model.C(q_d, v_d) @ e_r_dot
           + model.G(q_d) - k_a * e_s)

    R_r = np.array([x_e_norm**i for i in range(3)])
    R_u = np.array([x_e_norm**i for i in range(p + 1)])
    phi_r = float(np.dot(R_r, a_hat))
    phi_u = float(np.dot(R_u, b_hat))
    xi = params.xi_alpha * math.exp(-params.xi_beta * t)

    def term(phi):
        den = e_s_norm * phi + xi
        if den == 0.0:
            return np.zeros(n)
        return -phi**2 * e_s / den

    T_r = term(phi_r) + term(phi_u) if use_robust_term else np.zeros(n)
    rate = np.concatenate([
        lam_r * (R_r * e_s_norm - params.omega_r * a_hat),
        lam_u * (R_u * e_s_norm - params.omega_u * b_hat)])
    return {
        "generalized_force": T_n + T_r,
        "nominal_torque": T_n,
        "robust_torque": T_r,
        "sliding_variable": e_s,
        "bound_estimates": np.array([phi_r, phi_u]),
        "adaptive_state": np.concatenate([a_hat, b_hat]),
        "derivatives": rate,
    }


# ---------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------
def make_context(ctrl, t, x, x_d, a_d, a_hat=None, b_hat=None):
    ctx = ctrl.CreateDefaultContext()
    set_inputs(ctrl, ctx, t, x, x_d, a_d, a_hat, b_hat)
    return ctx


def set_inputs(ctrl, ctx, t, x, x_d, a_d, a_hat=None, b_hat=None):
    ctx.SetTime(t)
    ctrl.get_input_port_estimated_state().FixValue(ctx, np.asarray(x, float))
    ctrl.get_input_port_desired_state().FixValue(ctx, np.asarray(x_d, float))
    ctrl.get_input_port_desired_acceleration().FixValue(
        ctx, np.asarray(a_d, float))
    if a_hat is not None:
        ctrl.set_adaptive_state(ctx, a_hat, b_hat)


def outputs(ctrl, ctx):
    out = {name: np.array(ctrl.GetOutputPort(name).Eval(ctx), dtype=float)
           for name in OUTPUT_NAMES}
    out["derivatives"] = np.array(
        ctrl.EvalTimeDerivatives(ctx).CopyToVector(), dtype=float)
    return out


def assert_matches(actual, expected, names=None):
    for name in names or expected:
        np.testing.assert_allclose(actual[name], expected[name], rtol=RTOL,
                                   atol=ATOL, err_msg=name)


def random_inputs(rng, n, p, error_scale):
    q_d = rng.uniform(-math.pi, math.pi, n)
    v_d = rng.uniform(-2.0, 2.0, n)
    a_d = rng.uniform(-5.0, 5.0, n)
    q = q_d + error_scale * rng.uniform(-1.0, 1.0, n)
    v = v_d + error_scale * rng.uniform(-1.0, 1.0, n)
    a_hat = rng.uniform(0.0, 2.0, 3)
    b_hat = rng.uniform(0.0, 2.0, p + 1)
    t = rng.uniform(0.1, 3.0)
    return t, np.concatenate([q, v]), np.concatenate([q_d, v_d]), a_d, \
        a_hat, b_hat


def make_params(mode, p, per_joint, n=2):
    xi = {"discontinuous": (0.0, 0.0), "boundary_layer": (0.7, 0.0),
          "continuous": (0.9, 0.6)}[mode]
    if per_joint:
        gains = dict(mu=[3.0, 7.0, 5.0][:n], k_a=[15.0, 25.0, 8.0][:n],
                     lambda_r=[1.0, 2.5, 4.0],
                     lambda_u=[0.5 + i for i in range(p + 1)])
    else:
        gains = dict(mu=5.0, k_a=20.0, lambda_r=10.0, lambda_u=3.0)
    return RdacParams(p=p, xi_alpha=xi[0], xi_beta=xi[1], omega_r=0.07,
                      omega_u=0.3, **gains)


# ---------------------------------------------------------------------------
# The law at random inputs
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("per_joint", [False, True], ids=["scalar", "joint"])
@pytest.mark.parametrize("p", [0, 2, 3])
@pytest.mark.parametrize("mode", ["discontinuous", "boundary_layer",
                                  "continuous"])
def test_law_two_link_random(two_link, g, mode, p, per_joint):
    params = make_params(mode, p, per_joint)
    ctrl = RobustAdaptiveController(two_link, params)
    model = TwoLinkClosedForm(g)
    for seed, scale in zip(range(4), (1.0, 0.1, 0.02, 0.5)):
        rng = np.random.default_rng(1000 * seed + 10 * p + int(per_joint))
        t, x, x_d, a_d, a_hat, b_hat = random_inputs(rng, 2, p, scale)
        ctx = make_context(ctrl, t, x, x_d, a_d, a_hat, b_hat)
        exp = expected_law(params, model, 2, t, x, x_d, a_d, a_hat, b_hat)
        assert_matches(outputs(ctrl, ctx), exp)


def test_xi_matters_in_boundary_layer_and_continuous_modes(two_link, g):
    """The three ξ modes give different torques at the same inputs (so the
    random test above really exercises ξ(t) = α exp(-β t))."""
    rng = np.random.default_rng(7)
    t, x, x_d, a_d, a_hat, b_hat = random_inputs(rng, 2, 2, 0.02)
    t = 1.5
    torques = {}
    for mode in ("discontinuous", "boundary_layer", "continuous"):
        params = make_params(mode, 2, False)
        ctrl = RobustAdaptiveController(two_link, params)
        ctx = make_context(ctrl, t, x, x_d, a_d, a_hat, b_hat)
        torques[mode] = np.array(ctrl.GetOutputPort("robust_torque").Eval(ctx))
    modes = list(torques)
    for i in range(3):
        for j in range(i + 1, 3):
            assert not np.allclose(torques[modes[i]], torques[modes[j]],
                                   rtol=1e-3), (modes[i], modes[j])


def test_continuous_mode_decays_towards_signum(two_link):
    """β > 0: ξ(t) → 0, so T^r(t) tends to the signum law."""
    params = RdacParams(xi_alpha=2.0, xi_beta=3.0)
    ctrl = RobustAdaptiveController(two_link, params)
    x = np.array([0.1, -0.2, 0.3, 0.1])
    x_d = np.zeros(4)
    a_hat, b_hat = [1.0, 0.5, 0.2], [0.3, 0.1, 0.0]
    ctx = make_context(ctrl, 0.0, x, x_d, np.zeros(2), a_hat, b_hat)
    phi_r, phi_u = ctrl.GetOutputPort("bound_estimates").Eval(ctx)
    e_s = np.array(ctrl.GetOutputPort("sliding_variable").Eval(ctx))
    signum = -(phi_r + phi_u) * e_s / np.linalg.norm(e_s)
    gaps = []
    for t in (0.0, 1.0, 3.0, 12.0):
        ctx.SetTime(t)
        gaps.append(np.linalg.norm(
            ctrl.GetOutputPort("robust_torque").Eval(ctx) - signum))
    assert all(b < a for a, b in zip(gaps, gaps[1:])), gaps
    assert gaps[-1] < 1e-12 * np.linalg.norm(signum) + 1e-12


# ---------------------------------------------------------------------------
# Special cases of the robust term
# ---------------------------------------------------------------------------
def _exact_zero_es_inputs():
    # Dyadic numbers: e_s = (v - v_d) + μ e is exactly 0 in floating point.
    mu = [2.0, 4.0]
    q_d = np.array([0.25, -0.5])
    e = np.array([0.25, 0.125])
    v_d = np.array([1.0, -0.75])
    q = q_d + e
    v = v_d - np.array(mu) * e
    return mu, np.concatenate([q, v]), np.concatenate([q_d, v_d])


@pytest.mark.parametrize("a_hat,b_hat", [([1.0, 2.0, 0.5], [0.5, 0.25, 1.0]),
                                        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])])
def test_signum_law_on_the_surface_is_exactly_zero(two_link, g, a_hat, b_hat):
    mu, x, x_d = _exact_zero_es_inputs()
    params = RdacParams(mu=mu, xi_alpha=0.0)
    ctrl = RobustAdaptiveController(two_link, params)
    a_d = np.array([0.5, -1.0])
    ctx = make_context(ctrl, 0.3, x, x_d, a_d, a_hat, b_hat)
    out = outputs(ctrl, ctx)
    assert np.all(out["sliding_variable"] == 0.0)
    assert np.all(np.isfinite(out["robust_torque"]))
    assert np.all(out["robust_torque"] == 0.0)
    assert np.all(out["generalized_force"] == out["nominal_torque"])
    exp = expected_law(params, TwoLinkClosedForm(g), 2, 0.3, x, x_d, a_d,
                       a_hat, b_hat)
    assert_matches(out, exp)
    # ‖e_s‖ = 0: the adaptation is pure leakage.
    leak = np.concatenate([-10.0 * 0.05 * np.asarray(a_hat),
                           -10.0 * 0.05 * np.asarray(b_hat)])
    np.testing.assert_allclose(out["derivatives"], leak, rtol=RTOL, atol=0)


def test_signum_law_with_zero_bounds_is_zero(two_link):
    params = RdacParams(xi_alpha=0.0)
    ctrl = RobustAdaptiveController(two_link, params)
    x = np.array([0.3, -0.1, 0.4, 0.2])
    ctx = make_context(ctrl, 0.0, x, np.zeros(4), np.zeros(2),
                       [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    e_s = np.array(ctrl.GetOutputPort("sliding_variable").Eval(ctx))
    assert np.linalg.norm(e_s) > 1.0
    T_r = np.array(ctrl.GetOutputPort("robust_torque").Eval(ctx))
    assert np.all(np.isfinite(T_r)) and np.all(T_r == 0.0)


@pytest.mark.parametrize("b_hat", [[0.4, 0.3, 0.2], [0.0, 0.0, 0.0]])
def test_signum_law_off_the_surface(two_link, b_hat):
    """α = 0, e_s ≠ 0: T^r = -(φ̂_r + φ̂_u) e_s / ‖e_s‖ (a term with φ̂ = 0
    contributes 0)."""
    params = RdacParams(mu=[4.0, 6.0], xi_alpha=0.0, p=2)
    ctrl = RobustAdaptiveController(two_link, params)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q_d, v_d = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        e, e_dot = rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.3, 0.3, 2)
        x = np.concatenate([q_d + e, v_d + e_dot])
        a_hat = rng.uniform(0.1, 2.0, 3)
        ctx = make_context(ctrl, 0.5, x, np.concatenate([q_d, v_d]),
                           rng.uniform(-1, 1, 2), a_hat, b_hat)
        xn = np.linalg.norm(np.concatenate([e, e_dot]))
        phi_r = a_hat[0] + a_hat[1] * xn + a_hat[2] * xn**2
        phi_u = b_hat[0] + b_hat[1] * xn + b_hat[2] * xn**2
        e_s = e_dot + np.array([4.0, 6.0]) * e
        expected = -(phi_r + phi_u) * e_s / np.linalg.norm(e_s)
        np.testing.assert_allclose(
            ctrl.GetOutputPort("robust_torque").Eval(ctx), expected,
            rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(
            ctrl.GetOutputPort("bound_estimates").Eval(ctx), [phi_r, phi_u],
            rtol=RTOL, atol=ATOL)


def test_robust_term_off(two_link, g):
    params = make_params("boundary_layer", 2, True)
    ctrl = RobustAdaptiveController(two_link, params, use_robust_term=False)
    rng = np.random.default_rng(11)
    t, x, x_d, a_d, a_hat, b_hat = random_inputs(rng, 2, 2, 0.3)
    ctx = make_context(ctrl, t, x, x_d, a_d, a_hat, b_hat)
    out = outputs(ctrl, ctx)
    assert np.all(out["robust_torque"] == 0.0)
    np.testing.assert_array_equal(out["generalized_force"],
                                  out["nominal_torque"])
    exp = expected_law(params, TwoLinkClosedForm(g), 2, t, x, x_d, a_d,
                       a_hat, b_hat, use_robust_term=False)
    assert_matches(out, exp)
    assert np.linalg.norm(out["derivatives"]) > 0.1  # (7), (8) still run


# ---------------------------------------------------------------------------
# Actuation, state layout, ports
# ---------------------------------------------------------------------------
def test_actuation_is_B_inverse_T_shipped(two_link, iiwa):
    for plant in (two_link, iiwa):
        n = plant.num_velocities()
        B = np.asarray(plant.MakeActuationMatrix(), float)
        np.testing.assert_array_equal(B, np.eye(n))
        ctrl = RobustAdaptiveController(plant, RdacParams())
        rng = np.random.default_rng(n)
        x = rng.uniform(-1, 1, 2 * n)
        ctx = make_context(ctrl, 0.0, x, 0.9 * x, rng.uniform(-1, 1, n),
                           [0.1, 0.2, 0.3], [0.1, 0.0, 0.2])
        T = np.array(ctrl.GetOutputPort("generalized_force").Eval(ctx))
        u = np.array(ctrl.GetOutputPort("actuation").Eval(ctx))
        np.testing.assert_allclose(B @ u, T, rtol=RTOL, atol=ATOL)


def _chain_plant(n, actuated=None, actuator_order=None, finalize=True):
    """A planar chain of n boxes on revolute z joints, built by hand."""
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
    order = actuator_order if actuator_order is not None else (
        range(n) if actuated is None else actuated)
    for i in order:
        plant.AddJointActuator(f"motor{i}", joints[i])
    if finalize:
        plant.Finalize()
    return plant


def test_actuation_is_B_inverse_T_permuted_actuators():
    # Actuators declared in the order joint1, joint2, joint0: B is a 3-cycle
    # permutation, so B⁻¹ ≠ B (a B T or Bᵀ... slip is caught).
    plant = _chain_plant(3, actuator_order=[1, 2, 0])
    B = np.asarray(plant.MakeActuationMatrix(), float)
    assert not np.allclose(B, np.eye(3)) and not np.allclose(B, B.T)
    ctrl = RobustAdaptiveController(plant, RdacParams(p=1))
    x = np.array([0.1, 0.2, -0.3, 0.5, -0.4, 0.2])
    ctx = make_context(ctrl, 0.0, x, np.zeros(6), [1.0, 2.0, 3.0],
                       [0.2, 0.1, 0.0], [0.3, 0.1])
    T = np.array(ctrl.GetOutputPort("generalized_force").Eval(ctx))
    u = np.array(ctrl.GetOutputPort("actuation").Eval(ctx))
    assert not np.allclose(T, u)
    np.testing.assert_allclose(u, np.linalg.solve(B, T), rtol=RTOL,
                               atol=ATOL)


@pytest.mark.parametrize("p", [0, 2, 3])
def test_state_layout_and_initial_value(two_link, p):
    ctrl = RobustAdaptiveController(two_link, RdacParams(p=p))
    ctx = ctrl.CreateDefaultContext()
    x0 = ctx.get_continuous_state_vector().CopyToVector()
    np.testing.assert_array_equal(x0, np.zeros(3 + p + 1))
    a0 = [0.5, 1.5, 2.5]
    b0 = [0.25 * (i + 1) for i in range(p + 1)]
    ctrl = RobustAdaptiveController(two_link,
                                    RdacParams(p=p, a_hat0=a0, b_hat0=b0))
    ctx = ctrl.CreateDefaultContext()
    np.testing.assert_array_equal(
        ctx.get_continuous_state_vector().CopyToVector(), a0 + b0)
    np.testing.assert_array_equal(
        ctrl.GetOutputPort("adaptive_state").Eval(ctx), a0 + b0)
    a_hat, b_hat = ctrl.get_adaptive_state(ctx)
    np.testing.assert_array_equal(a_hat, a0)
    np.testing.assert_array_equal(b_hat, b0)
    # set_adaptive_state writes [â, b̂] in this order.
    a1 = [3.0, 2.0, 1.0]
    b1 = [7.0 + i for i in range(p + 1)]
    ctrl.set_adaptive_state(ctx, a1, b1)
    np.testing.assert_array_equal(
        ctx.get_continuous_state_vector().CopyToVector(), a1 + b1)
    assert ctrl.GetOutputPort("bound_estimates").size() == 2
    assert ctrl.GetOutputPort("adaptive_state").size() == 3 + p + 1


def test_port_names_and_sizes(two_link):
    ctrl = RobustAdaptiveController(two_link, RdacParams(p=3))
    n = 2
    inputs = [ctrl.get_input_port(i).get_name()
              for i in range(ctrl.num_input_ports())]
    assert inputs == list(INPUT_NAMES)
    sizes = {"estimated_state": 2 * n, "desired_state": 2 * n,
             "desired_acceleration": n}
    for name, size in sizes.items():
        assert ctrl.GetInputPort(name).size() == size
    out_sizes = {"generalized_force": n, "actuation": n,
                 "sliding_variable": n, "nominal_torque": n,
                 "robust_torque": n, "bound_estimates": 2,
                 "adaptive_state": 3 + 4}
    for name, size in out_sizes.items():
        assert ctrl.HasOutputPort(name), name
        assert ctrl.GetOutputPort(name).size() == size
    assert (ctrl.get_output_port_generalized_force().get_name()
            == "generalized_force")
    assert ctrl.get_output_port_actuation().get_name() == "actuation"
    assert ctrl.get_input_port_estimated_state().get_name() == \
        "estimated_state"
    assert ctrl.get_input_port_desired_state().get_name() == "desired_state"
    assert (ctrl.get_input_port_desired_acceleration().get_name()
            == "desired_acceleration")


def test_port_names_match_inverse_dynamics_controller(two_link):
    params = RdacParams()
    ctrl = RobustAdaptiveController(two_link, params)
    idc = make_idc(two_link, params, np.zeros(2))
    idc_inputs = [idc.get_input_port(i).get_name()
                  for i in range(idc.num_input_ports())]
    ctrl_inputs = [ctrl.get_input_port(i).get_name()
                   for i in range(ctrl.num_input_ports())]
    assert sorted(idc_inputs) == sorted(ctrl_inputs)
    for name in idc_inputs:
        assert ctrl.GetInputPort(name).size() == idc.GetInputPort(name).size()
    for i in range(idc.num_output_ports()):
        name = idc.get_output_port(i).get_name()
        assert ctrl.HasOutputPort(name), name
        assert (ctrl.GetOutputPort(name).size()
                == idc.get_output_port(i).size())


# ---------------------------------------------------------------------------
# Contexts
# ---------------------------------------------------------------------------
def test_two_contexts_one_controller(two_link, g):
    params = make_params("boundary_layer", 2, True)
    ctrl = RobustAdaptiveController(two_link, params)
    model = TwoLinkClosedForm(g)
    rng = np.random.default_rng(5)
    inputs_a = random_inputs(rng, 2, 2, 0.3)
    inputs_b = random_inputs(rng, 2, 2, 0.3)
    inputs_a2 = random_inputs(rng, 2, 2, 0.3)
    ctx_a = make_context(ctrl, *inputs_a)
    ctx_b = make_context(ctrl, *inputs_b)
    assert_matches(outputs(ctrl, ctx_a),
                   expected_law(params, model, 2, *inputs_a))
    assert_matches(outputs(ctrl, ctx_b),
                   expected_law(params, model, 2, *inputs_b))
    assert_matches(outputs(ctrl, ctx_a),
                   expected_law(params, model, 2, *inputs_a))
    # New inputs in A force a recomputation there; B is unaffected.
    set_inputs(ctrl, ctx_a, *inputs_a2)
    assert_matches(outputs(ctrl, ctx_a),
                   expected_law(params, model, 2, *inputs_a2))
    assert_matches(outputs(ctrl, ctx_b),
                   expected_law(params, model, 2, *inputs_b))


def test_cloned_context(two_link, g):
    params = make_params("continuous", 3, False)
    ctrl = RobustAdaptiveController(two_link, params)
    model = TwoLinkClosedForm(g)
    rng = np.random.default_rng(9)
    inputs_a = random_inputs(rng, 2, 3, 0.3)
    inputs_b = random_inputs(rng, 2, 3, 0.3)
    exp_a = expected_law(params, model, 2, *inputs_a)
    exp_b = expected_law(params, model, 2, *inputs_b)
    ctx = make_context(ctrl, *inputs_a)
    # Fill the law's cache (but no output port's cache) before cloning.
    np.testing.assert_allclose(ctrl.EvalTimeDerivatives(ctx).CopyToVector(),
                               exp_a["derivatives"], rtol=RTOL, atol=ATOL)
    clone = ctx.Clone()
    np.testing.assert_allclose(
        ctrl.GetOutputPort("generalized_force").Eval(clone),
        exp_a["generalized_force"], rtol=RTOL, atol=ATOL)
    set_inputs(ctrl, clone, *inputs_b)
    assert_matches(outputs(ctrl, clone), exp_b)
    # The original keeps its own cached solution (not shared with the
    # clone's, which was just recomputed for other inputs).
    assert_matches(outputs(ctrl, ctx), exp_a)
    # And a clone of a fully evaluated context.
    clone2 = ctx.Clone()
    assert_matches(outputs(ctrl, clone2), exp_a)
    set_inputs(ctrl, clone2, *inputs_b)
    assert_matches(outputs(ctrl, clone2), exp_b)
    set_inputs(ctrl, ctx, *inputs_a)
    assert_matches(outputs(ctrl, ctx), exp_a)
    # An unevaluated clone works too.
    fresh = ctrl.CreateDefaultContext().Clone()
    set_inputs(ctrl, fresh, *inputs_b)
    assert_matches(outputs(ctrl, fresh),
                   expected_law(params, model, 2, *inputs_b))


# ---------------------------------------------------------------------------
# Non-finite values
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("port", INPUT_NAMES)
def test_non_finite_input_raises(two_link, port, bad):
    ctrl = RobustAdaptiveController(two_link, RdacParams())
    values = {"estimated_state": np.array([0.1, 0.2, 0.3, 0.4]),
              "desired_state": np.zeros(4),
              "desired_acceleration": np.zeros(2)}
    values[port][1] = bad
    ctx = ctrl.CreateDefaultContext()
    for name, value in values.items():
        ctrl.GetInputPort(name).FixValue(ctx, value)
    with pytest.raises(RuntimeError, match=port):
        ctrl.GetOutputPort("generalized_force").Eval(ctx)
    with pytest.raises(RuntimeError, match=port):
        ctrl.EvalTimeDerivatives(ctx)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_adaptive_state_raises(two_link, bad):
    ctrl = RobustAdaptiveController(two_link, RdacParams())
    ctx = make_context(ctrl, 0.0, [0.1, 0.2, 0.3, 0.4], np.zeros(4),
                       np.zeros(2))
    state = np.zeros(6)
    state[4] = bad
    ctx.get_mutable_continuous_state_vector().SetFromVector(state)
    with pytest.raises(RuntimeError, match="adaptive state"):
        ctrl.GetOutputPort("generalized_force").Eval(ctx)
    with pytest.raises(RuntimeError):
        ctrl.EvalTimeDerivatives(ctx)


# ---------------------------------------------------------------------------
# Construction errors
# ---------------------------------------------------------------------------
def test_params_must_be_rdac_params(two_link):
    with pytest.raises(ValueError, match="RdacParams"):
        RobustAdaptiveController(two_link, {"mu": 10.0})
    with pytest.raises(ValueError, match="RdacParams"):
        RobustAdaptiveController(two_link, None)


def test_plant_not_finalized():
    plant = _chain_plant(1, finalize=False)
    with pytest.raises(ValueError, match="not finalized"):
        RobustAdaptiveController(plant, RdacParams())


def test_plant_not_fully_actuated():
    plant = _chain_plant(2, actuated=[0])
    assert plant.num_actuated_dofs() == 1
    with pytest.raises(ValueError, match="not fully actuated"):
        RobustAdaptiveController(plant, RdacParams())


def test_plant_nq_not_nv():
    plant = MultibodyPlant(0.0)
    plant.AddRigidBody("free", SpatialInertia.SolidBoxWithMass(
        1.0, 0.2, 0.2, 0.2))
    plant.Finalize()
    assert plant.num_positions() == 7 and plant.num_velocities() == 6
    with pytest.raises(ValueError, match="nq = 7") as info:
        RobustAdaptiveController(plant, RdacParams())
    assert "nv = 6" in str(info.value)


@pytest.mark.parametrize("name,value", [("mu", [1.0, 2.0, 3.0]),
                                        ("k_a", [5.0])])
def test_per_joint_gain_wrong_length(two_link, name, value):
    params = RdacParams(**{name: value})
    with pytest.raises(ValueError, match=name) as info:
        RobustAdaptiveController(two_link, params)
    assert "2" in str(info.value)


@pytest.mark.parametrize("a_hat,b_hat", [
    ([1.0, 2.0], [0.0, 0.0, 0.0]),
    ([1.0, 2.0, 3.0, 4.0], [0.0, 0.0, 0.0]),
    ([1.0, 2.0, 3.0], [0.0, 0.0]),
    ([1.0, 2.0, 3.0], [0.0, 0.0, 0.0, 0.0]),
    ([1.0, -2.0, 3.0], [0.0, 0.0, 0.0]),
    ([1.0, 2.0, 3.0], [0.0, -1e-9, 0.0]),
    ([1.0, np.nan, 3.0], [0.0, 0.0, 0.0]),
    ([1.0, 2.0, 3.0], [0.0, np.inf, 0.0]),
])
def test_set_adaptive_state_rejects_bad_values(two_link, a_hat, b_hat):
    ctrl = RobustAdaptiveController(two_link, RdacParams(p=2))
    ctx = ctrl.CreateDefaultContext()
    ctrl.set_adaptive_state(ctx, [0.5, 0.5, 0.5], [0.5, 0.5, 0.5])
    with pytest.raises(ValueError, match="set_adaptive_state"):
        ctrl.set_adaptive_state(ctx, a_hat, b_hat)
    # Rejected before reaching Drake: the state is untouched.
    np.testing.assert_array_equal(
        ctx.get_continuous_state_vector().CopyToVector(), np.full(6, 0.5))


# ---------------------------------------------------------------------------
# iiwa14
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def iiwa_model(iiwa):
    return DrakeIndependentModel(iiwa)


def test_iiwa_independent_model_sanity(iiwa, iiwa_model):
    """The independent iiwa model reproduces Drake's inverse dynamics
    M a + C(q, v) v + G = ID(q, v, a) + G (checks the Christoffel route)."""
    rng = np.random.default_rng(21)
    q, v, a = (rng.uniform(-1, 1, 7) for _ in range(3))
    ctx = iiwa.CreateDefaultContext()
    iiwa.SetPositions(ctx, q)
    iiwa.SetVelocities(ctx, v)
    tau = iiwa.CalcInverseDynamics(ctx, a, MultibodyForces(iiwa))
    tau_g = iiwa.CalcGravityGeneralizedForces(ctx)
    m = iiwa_model
    np.testing.assert_allclose(m.M(q) @ a + m.C(q, v) @ v, tau, rtol=1e-9,
                               atol=1e-9)
    np.testing.assert_allclose(m.G(q), -tau_g, rtol=1e-9, atol=1e-9)
    # Ṁ - 2C is skew (Property 2).
    Mdot = np.einsum("ijk,k->ij", m.dM_dq(q), v)
    S = Mdot - 2 * m.C(q, v)
    np.testing.assert_allclose(S, -S.T, atol=1e-9)


def test_iiwa_on_trajectory_equals_inverse_dynamics(iiwa):
    """e = 0, ė = 0: T^n = M₀ q̈_d + C₀ q̇_d + G₀ = ID(q_d, q̇_d, q̈_d) + G₀,
    with no joint damping (the paper's model has none)."""
    params = RdacParams(p=2)
    ctrl = RobustAdaptiveController(iiwa, params)
    plant_ctx = iiwa.CreateDefaultContext()
    rng = np.random.default_rng(8)
    damping = np.concatenate([iiwa.get_joint(j).default_damping_vector()
                              for j in iiwa.GetJointIndices()])
    assert damping.size == 7 and np.all(damping > 0)
    for _ in range(3):
        q_d = rng.uniform(-1.5, 1.5, 7)
        v_d = rng.uniform(-1.0, 1.0, 7)
        a_d = rng.uniform(-2.0, 2.0, 7)
        x_d = np.concatenate([q_d, v_d])
        ctx = make_context(ctrl, 0.2, x_d, x_d, a_d, [1.0, 1.0, 1.0],
                           [1.0, 1.0, 1.0])
        iiwa.SetPositions(plant_ctx, q_d)
        iiwa.SetVelocities(plant_ctx, v_d)
        tau_id = iiwa.CalcInverseDynamics(plant_ctx, a_d,
                                          MultibodyForces(iiwa))
        tau_g = iiwa.CalcGravityGeneralizedForces(plant_ctx)
        expected = tau_id - tau_g
        T_n = np.array(ctrl.GetOutputPort("nominal_torque").Eval(ctx))
        np.testing.assert_allclose(T_n, expected, rtol=1e-9, atol=1e-9)
        # With the force elements (gravity and joint damping) Drake adds
        # +d q̇_d; T^n must not contain it.
        forces = MultibodyForces(iiwa)
        iiwa.CalcForceElementsContribution(plant_ctx, forces)
        tau_damped = iiwa.CalcInverseDynamics(plant_ctx, a_d, forces)
        np.testing.assert_allclose(tau_damped - T_n, damping * v_d,
                                   rtol=1e-8, atol=1e-9)
        np.testing.assert_array_equal(
            ctrl.GetOutputPort("sliding_variable").Eval(ctx), np.zeros(7))
        np.testing.assert_array_equal(
            ctrl.GetOutputPort("robust_torque").Eval(ctx), np.zeros(7))


@pytest.mark.parametrize("mode", ["discontinuous", "boundary_layer",
                                  "continuous"])
def test_iiwa_law_random(iiwa, iiwa_model, mode):
    params = RdacParams(mu=[4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0],
                        k_a=30.0, p=3, xi_alpha=0.0 if mode ==
                        "discontinuous" else 0.8,
                        xi_beta=0.4 if mode == "continuous" else 0.0)
    ctrl = RobustAdaptiveController(iiwa, params)
    rng = np.random.default_rng(31)
    for scale in (0.3, 0.02):
        t, x, x_d, a_d, a_hat, b_hat = random_inputs(rng, 7, 3, scale)
        x_d[:7] = np.clip(x_d[:7], -2.0, 2.0)
        ctx = make_context(ctrl, t, x, x_d, a_d, a_hat, b_hat)
        out = outputs(ctrl, ctx)
        assert all(np.all(np.isfinite(v)) for v in out.values())
        exp = expected_law(params, iiwa_model, 7, t, x, x_d, a_d, a_hat,
                           b_hat)
        for name in exp:
            np.testing.assert_allclose(out[name], exp[name], rtol=1e-9,
                                       atol=1e-9, err_msg=name)


def test_robust_gain_is_eq_9_by_hand():
    from rsdac_drake.control.law import robust_gain
    # T^r = -g e_s with g = φ̂_r²/(‖e_s‖φ̂_r + ξ) + φ̂_u²/(‖e_s‖φ̂_u + ξ).
    assert robust_gain(2.0, 3.0, 0.5, 0.1) == pytest.approx(
        4.0 / 1.1 + 9.0 / 1.6, rel=1e-15)
    # An exactly zero denominator contributes 0 (ξ = 0 and e_s = 0; or
    # φ̂ = 0 and ξ = 0), the discontinuous law's value on e_s = 0.
    assert robust_gain(2.0, 3.0, 0.0, 0.0) == 0.0
    assert robust_gain(0.0, 3.0, 0.5, 0.0) == pytest.approx(9.0 / 1.5)
