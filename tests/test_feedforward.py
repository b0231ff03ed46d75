"""Tests of NominalFeedforwardTable (paper feature ii) and of the controller
reading it. Expected model values come from the closed-form two-link model
(Spong, Robot Modeling and Control), never from ManipulatorDynamics."""

from __future__ import annotations

import numpy as np
import pytest

from rsdac_drake.control.controller import RobustAdaptiveController
from rsdac_drake.control.feedforward import NominalFeedforwardTable
from rsdac_drake.control.params import RdacParams
from rsdac_drake.sim.trajectories import SinusoidalTrajectory
from spong import coriolis_matrix as cf_C  # closed form, tests/spong.py
from spong import gravity as cf_G
from spong import mass_matrix as cf_M

RTOL = 1e-9


# Fixtures two_link, iiwa (nominal plants) and g: tests/conftest.py.


TIMES = np.linspace(0.0, 2.0, 21)


@pytest.fixture(scope="module")
def traj2():
    return SinusoidalTrajectory(
        q0=[0.3, -0.4],
        amplitude=[[0.6, 0.9], [0.2, 0.1]],
        frequency=[[0.5, 0.8], [1.3, 2.1]],
        phase=[[0.0, 0.4], [1.0, -0.5]])


@pytest.fixture(scope="module")
def table2(two_link, traj2):
    return NominalFeedforwardTable.from_trajectory(two_link, traj2, TIMES)


@pytest.fixture(scope="module")
def traj7():
    n = 7
    return SinusoidalTrajectory(
        q0=np.linspace(-0.5, 0.5, n),
        amplitude=np.linspace(0.2, 0.5, n),
        frequency=np.linspace(0.3, 0.9, n),
        phase=np.linspace(0.0, 1.0, n))


def _set(ctrl, ctx, t, x, x_d, a_d, a_hat, b_hat):
    ctx.SetTime(t)
    ctrl.get_input_port_estimated_state().FixValue(ctx, x)
    ctrl.get_input_port_desired_state().FixValue(ctx, x_d)
    ctrl.get_input_port_desired_acceleration().FixValue(ctx, a_d)
    ctrl.set_adaptive_state(ctx, a_hat, b_hat)


def _compare_online_and_table(plant, traj, knots, params, seed):
    n = plant.num_velocities()
    table = NominalFeedforwardTable.from_trajectory(plant, traj, knots)
    online = RobustAdaptiveController(plant, params)
    tabled = RobustAdaptiveController(plant, params, feedforward=table)
    ctx_on = online.CreateDefaultContext()
    ctx_tab = tabled.CreateDefaultContext()
    rng = np.random.default_rng(seed)
    for t in knots:
        q_d, v_d, a_d = traj.eval(t)
        x_d = np.concatenate([q_d, v_d])
        x = x_d + rng.uniform(-0.2, 0.2, 2 * n)
        a_hat = rng.uniform(0.0, 1.0, 3)
        b_hat = rng.uniform(0.0, 1.0, params.p + 1)
        _set(online, ctx_on, t, x, x_d, a_d, a_hat, b_hat)
        _set(tabled, ctx_tab, t, x, x_d, a_d, a_hat, b_hat)
        e_s = np.array(tabled.GetOutputPort("sliding_variable").Eval(ctx_tab))
        assert np.linalg.norm(e_s) > 1e-3
        for name in ("generalized_force", "nominal_torque", "robust_torque",
                     "actuation"):
            expected = np.array(online.GetOutputPort(name).Eval(ctx_on))
            actual = np.array(tabled.GetOutputPort(name).Eval(ctx_tab))
            np.testing.assert_allclose(
                actual, expected, rtol=RTOL,
                atol=RTOL * max(1.0, np.abs(expected).max()),
                err_msg=f"{name} at t = {t}")
        np.testing.assert_allclose(
            tabled.EvalTimeDerivatives(ctx_tab).CopyToVector(),
            online.EvalTimeDerivatives(ctx_on).CopyToVector(), rtol=RTOL,
            atol=1e-12)


def test_table_matches_online_two_link(two_link, traj2):
    params = RdacParams(mu=[6.0, 9.0], k_a=[20.0, 12.0], p=2, xi_alpha=0.3)
    _compare_online_and_table(two_link, traj2, TIMES, params, seed=1)


def test_table_matches_online_iiwa(iiwa, traj7):
    params = RdacParams(mu=8.0, k_a=40.0, p=3, xi_alpha=0.2, xi_beta=0.5)
    _compare_online_and_table(iiwa, traj7, np.linspace(0.0, 1.0, 6), params,
                              seed=2)


def test_table_knots_equal_closed_form(table2, traj2, g):
    assert table2.num_joints == 2
    np.testing.assert_array_equal(table2.times, TIMES)
    for k, t in enumerate(TIMES):
        q_d, v_d, _ = traj2.eval(t)
        np.testing.assert_allclose(table2.q_d[k], q_d, rtol=1e-15, atol=0)
        np.testing.assert_allclose(table2.v_d[k], v_d, rtol=1e-15, atol=0)
        np.testing.assert_allclose(table2.M0[k], cf_M(q_d), rtol=RTOL,
                                   atol=1e-12)
        np.testing.assert_allclose(table2.C0[k], cf_C(q_d, v_d), rtol=RTOL,
                                   atol=1e-12)
        np.testing.assert_allclose(table2.G0[k], cf_G(q_d, g), rtol=RTOL,
                                   atol=1e-12)
        M, C, G = table2.eval(t)
        np.testing.assert_allclose(M, cf_M(q_d), rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(C, cf_C(q_d, v_d), rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(G, cf_G(q_d, g), rtol=RTOL, atol=1e-12)


@pytest.mark.parametrize("w", [0.5, 0.25, 0.9])
def test_linear_interpolation_between_knots(table2, traj2, g, w):
    for k in (0, 7, len(TIMES) - 2):
        t = (1.0 - w) * TIMES[k] + w * TIMES[k + 1]
        qa, va, _ = traj2.eval(TIMES[k])
        qb, vb, _ = traj2.eval(TIMES[k + 1])
        M, C, G = table2.eval(t)
        np.testing.assert_allclose(
            M, (1 - w) * cf_M(qa) + w * cf_M(qb), rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(
            C, (1 - w) * cf_C(qa, va) + w * cf_C(qb, vb), rtol=RTOL,
            atol=1e-12)
        np.testing.assert_allclose(
            G, (1 - w) * cf_G(qa, g) + w * cf_G(qb, g), rtol=RTOL,
            atol=1e-12)


def test_controller_uses_interpolated_table_at_midpoints(two_link, table2,
                                                         traj2, g):
    mu, k_a = np.array([6.0, 9.0]), np.array([20.0, 12.0])
    params = RdacParams(mu=list(mu), k_a=list(k_a))
    ctrl = RobustAdaptiveController(two_link, params, feedforward=table2)
    ctx = ctrl.CreateDefaultContext()
    rng = np.random.default_rng(4)
    for k in (2, 11):
        t = 0.5 * (TIMES[k] + TIMES[k + 1])
        qa, va, _ = traj2.eval(TIMES[k])
        qb, vb, _ = traj2.eval(TIMES[k + 1])
        M = 0.5 * (cf_M(qa) + cf_M(qb))
        C = 0.5 * (cf_C(qa, va) + cf_C(qb, vb))
        G = 0.5 * (cf_G(qa, g) + cf_G(qb, g))
        q_d, v_d, a_d = traj2.eval(t)
        e, e_dot = rng.uniform(-0.2, 0.2, 2), rng.uniform(-0.2, 0.2, 2)
        x = np.concatenate([q_d + e, v_d + e_dot])
        _set(ctrl, ctx, t, x, np.concatenate([q_d, v_d]), a_d,
             [0.1, 0.1, 0.1], [0.1, 0.1, 0.1])
        e_s = e_dot + mu * e
        expected = (M @ (a_d - mu * e_dot) + C @ (v_d - mu * e) + G
                    - k_a * e_s)
        np.testing.assert_allclose(
            ctrl.GetOutputPort("nominal_torque").Eval(ctx), expected,
            rtol=RTOL, atol=1e-10)


@pytest.mark.parametrize("t", [-0.01, 2.0 + 1e-9, 5.0])
def test_time_outside_span_raises(two_link, table2, t):
    with pytest.raises(RuntimeError, match="span") as info:
        table2.eval(t)
    assert "[0.0, 2.0]" in str(info.value)
    ctrl = RobustAdaptiveController(two_link, RdacParams(), feedforward=table2)
    ctx = ctrl.CreateDefaultContext()
    _set(ctrl, ctx, t, np.zeros(4), np.zeros(4), np.zeros(2), [0, 0, 0],
         [0, 0, 0])
    with pytest.raises(RuntimeError, match="span"):
        ctrl.GetOutputPort("generalized_force").Eval(ctx)


def test_span_end_points_are_valid(table2, traj2, g):
    for t in (TIMES[0], TIMES[-1]):
        q_d, v_d, _ = traj2.eval(t)
        M, C, G = table2.eval(t)
        np.testing.assert_allclose(M, cf_M(q_d), rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(G, cf_G(q_d, g), rtol=RTOL, atol=1e-12)


def _good_arrays(K=4, n=2):
    rng = np.random.default_rng(0)
    return dict(times=np.linspace(0.0, 1.0, K),
                q_d=rng.normal(size=(K, n)), v_d=rng.normal(size=(K, n)),
                M0=rng.normal(size=(K, n, n)), C0=rng.normal(size=(K, n, n)),
                G0=rng.normal(size=(K, n)))


def test_constructor_accepts_good_arrays():
    table = NominalFeedforwardTable(**_good_arrays())
    assert table.num_joints == 2


@pytest.mark.parametrize("field,value", [
    ("times", np.array([0.0])),
    ("times", np.array([0.0, 0.5, 0.5, 1.0])),
    ("times", np.array([0.0, 0.6, 0.4, 1.0])),
    ("times", np.array([1.0, 0.5, 0.2, 0.0])),
    ("q_d", np.zeros((4, 3))),
    ("v_d", np.zeros((3, 2))),
    ("M0", np.zeros((4, 2, 3))),
    ("C0", np.zeros((4, 2))),
    ("G0", np.zeros((4, 2, 1))),
    ("G0", np.zeros(4)),
])
def test_constructor_rejects_bad_shapes_and_times(field, value):
    arrays = _good_arrays()
    arrays[field] = value
    with pytest.raises(ValueError, match="NominalFeedforwardTable"):
        NominalFeedforwardTable(**arrays)


@pytest.mark.parametrize("field", ["q_d", "v_d", "M0", "C0", "G0"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_constructor_rejects_non_finite(field, bad):
    arrays = _good_arrays()
    arrays[field].reshape(-1)[1] = bad
    with pytest.raises(ValueError, match=field):
        NominalFeedforwardTable(**arrays)


def test_constructor_rejects_non_finite_times():
    arrays = _good_arrays()
    arrays["times"] = np.array([0.0, 0.5, np.nan, 1.0])
    with pytest.raises(ValueError):
        NominalFeedforwardTable(**arrays)


def test_from_samples_rejects_wrong_shapes(two_link):
    with pytest.raises(ValueError, match="from_samples"):
        NominalFeedforwardTable.from_samples(
            two_link, [0.0, 1.0], np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="from_samples"):
        NominalFeedforwardTable.from_samples(
            two_link, [0.0, 1.0], np.zeros((2, 2)), np.zeros((3, 2)))


def test_controller_rejects_table_of_wrong_size(iiwa, table2):
    with pytest.raises(ValueError, match="joints"):
        RobustAdaptiveController(iiwa, RdacParams(), feedforward=table2)


def test_controller_rejects_non_table(two_link):
    with pytest.raises(ValueError, match="NominalFeedforwardTable"):
        RobustAdaptiveController(two_link, RdacParams(),
                                 feedforward={"M0": np.eye(2)})
