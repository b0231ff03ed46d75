"""Theorem 1 and Lemma 1 checked along runs (rsdac_drake.analysis.certificate).

Every expected number here is computed in the test, by another route than
the code under test: an RK4 integration of eq. (15), Lagrange-multiplier
optima, the error equation (3) by finite differences, hand-evaluated
constants."""

import dataclasses
import json

import matplotlib.pyplot as plt
import numpy as np
import pytest

from rsdac_drake import (ManipulatorDynamics, RdacParams, make_controller,
                         simulate_closed_loop)
from rsdac_drake.analysis import certificate
from rsdac_drake.analysis.certificate import (certify_run, fit_uncertainty_bounds,
                                     inertia_bounds, lyapunov_envelope,
                                     predict_guarantee)
from rsdac_drake.study.demo import two_link_setup
from rsdac_drake.sim.closed_loop import default_simulator_config
from rsdac_drake.study import cli
from rsdac_drake.study import plots
from rsdac_drake.study.plots import plot_certificate
from rsdac_drake.sim.robots import load_plant, load_true_plant
from rsdac_drake.study.scenarios import list_scenarios, load_scenario, run_scenario
from rsdac_drake.sim.uncertainty import SensorNoise, effort_limits_of
from spong import mass_matrix as spong_M

RUN = 3.0            # seconds of each certified demo run
LOG_PERIOD = 1e-3


# ---------------------------------------------------------------------------
# The envelope: the closed form against a numerical integration of (15)
# ---------------------------------------------------------------------------
def _rk4_comparison_system(t_end, V0, gamma0, gamma, alpha, beta,
                           h=1e-3):
    """RK4 of dW/dt = −γ₀ W + 2 α e^(−β t) + γ; returns (times, W)."""
    def f(t, w):
        return -gamma0 * w + 2.0 * alpha * np.exp(-beta * t) + gamma
    steps = int(round(t_end / h))
    times = np.arange(steps + 1) * h
    W = np.empty(steps + 1)
    W[0] = w = V0
    for k in range(steps):
        t = times[k]
        k1 = f(t, w)
        k2 = f(t + h / 2, w + h / 2 * k1)
        k3 = f(t + h / 2, w + h / 2 * k2)
        k4 = f(t + h, w + h * k3)
        w = w + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        W[k + 1] = w
    return times, W


@pytest.mark.parametrize("beta, gamma0", [
    (0.0, 0.8),                  # boundary layer, eq. (16)
    (0.5, 0.8),                  # β < γ₀
    (2.0, 0.8),                  # β > γ₀
    (0.8, 0.8),                  # β = γ₀: middle term 2α t e^(−γ₀ t)
    (0.8 * (1 + 1e-9), 0.8),     # near-equal
    (0.8 * (1 - 1e-6), 0.8),
])
def test_envelope_matches_rk4_integration(beta, gamma0):
    V0, gamma, alpha = 3.0, 0.7, 0.4
    times, W = _rk4_comparison_system(8.0, V0, gamma0, gamma, alpha, beta)
    envelope = lyapunov_envelope(times, V0, gamma0, gamma, alpha, beta)
    np.testing.assert_allclose(envelope, W, rtol=1e-10, atol=1e-12)


def test_envelope_beta_zero_is_eq_16_and_limits():
    V0, gamma0, gamma, alpha = 5.0, 0.3, 0.2, 0.1
    t = np.linspace(0.0, 50.0, 11)
    V_r = (2 * alpha + gamma) / gamma0
    np.testing.assert_allclose(
        lyapunov_envelope(t, V0, gamma0, gamma, alpha, 0.0),
        np.exp(-gamma0 * t) * (V0 - V_r) + V_r, rtol=1e-12)
    # β > 0: the limit is γ/γ₀ (the paper's γ₀ = β branch says γ: misprint).
    for beta in (0.3, 1.0):
        far = lyapunov_envelope(200.0, V0, gamma0, gamma, alpha, beta)
        assert far == pytest.approx(gamma / gamma0, rel=1e-9)


def test_envelope_is_finite_far_out_and_rejects_bad_input():
    t = np.array([0.0, 10.0, 1e3, 1e5])
    W = lyapunov_envelope(t, 1.0, 0.01, 0.0, 1.0, 50.0)
    assert np.all(np.isfinite(W)) and W[-1] == pytest.approx(0.0, abs=1e-30)
    with pytest.raises(ValueError, match="gamma0"):
        lyapunov_envelope(t, 1.0, 0.0, 0.1, 0.1, 0.0)
    with pytest.raises(ValueError, match="t must be"):
        lyapunov_envelope([-1.0], 1.0, 1.0, 0.1, 0.1, 0.0)
    with pytest.raises(ValueError, match="alpha"):
        lyapunov_envelope(t, 1.0, 1.0, 0.1, -0.1, 0.0)


# ---------------------------------------------------------------------------
# The bound fit
# ---------------------------------------------------------------------------
def _gamma(params, a, b):
    return 0.5 * params.omega_r * a @ a + 0.5 * params.omega_u * b @ b


def _bound(x, a, b):
    return (x[:, None] ** np.arange(a.size)) @ a + (
        x[:, None] ** np.arange(b.size)) @ b


def test_fit_at_zero_error_splits_by_the_leakage_gains():
    # All samples at ‖x_e‖ = 0 with max ‖Δ‖ = D: the constraint is a₀ + b₀ ≥ D
    # and min ω_r/2 a₀² + ω_u/2 b₀² gives a₀ : b₀ = ω_u : ω_r (Lagrange).
    params = RdacParams(omega_r=0.01, omega_u=0.03, p=3)
    rng = np.random.default_rng(1)
    d = rng.uniform(0.0, 4.0, 200)
    d[17] = D = 5.0
    a, b = fit_uncertainty_bounds(np.zeros(200), d, params)
    w_r, w_u = params.omega_r, params.omega_u
    np.testing.assert_allclose(a, [D * w_u / (w_r + w_u), 0, 0],
                               rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(b, [D * w_r / (w_r + w_u), 0, 0, 0],
                               rtol=1e-10, atol=1e-12)
    assert a[0] + b[0] == pytest.approx(D, rel=1e-12)   # tight after scaling


def test_fit_single_sample_at_unit_error():
    # One sample at ‖x_e‖ = 1: Σ a_j + Σ b_i ≥ D, so ω_r a_j = ω_u b_i = λ with
    # λ (3/ω_r + (p+1)/ω_u) = D.
    params = RdacParams(omega_r=0.2, omega_u=0.05, p=2)
    D = 7.0
    a, b = fit_uncertainty_bounds([1.0], [D], params)
    lam = D / (3 / params.omega_r + 3 / params.omega_u)
    np.testing.assert_allclose(a, np.full(3, lam / params.omega_r),
                               rtol=1e-10)
    np.testing.assert_allclose(b, np.full(3, lam / params.omega_u),
                               rtol=1e-10)


def test_fit_is_feasible_tight_and_locally_optimal():
    params = RdacParams(omega_r=0.01, omega_u=0.02, p=3)
    rng = np.random.default_rng(7)
    x = rng.uniform(0.0, 2.0, 400)
    d = (3.0 + 0.5 * x + 2.0 * x ** 3) * rng.uniform(0.2, 1.0, x.size)
    a, b = fit_uncertainty_bounds(x, d, params)
    assert np.all(a >= 0.0) and np.all(b >= 0.0)
    bound = _bound(x, a, b)
    assert np.all(d <= bound * (1 + 1e-12))
    assert np.max(d / bound) >= 1.0 - 1e-12
    # Convex problem: no feasible point near the solution has a smaller γ.
    w = np.concatenate([a, b])
    best = _gamma(params, a, b)
    for _ in range(300):
        trial = np.maximum(w + 1e-2 * np.max(w) * rng.normal(size=w.size),
                           0.0)
        trial = trial * np.max(d / _bound(x, trial[:3], trial[3:]))
        assert _gamma(params, trial[:3], trial[3:]) >= best * (1 - 1e-12)


@pytest.mark.parametrize("factor", [0.97, 1.03])
def test_fit_is_made_exactly_tight_after_an_inexact_solve(monkeypatch,
                                                          factor):
    # Solvers stop at a tolerance: an answer a few % off is scaled back to
    # a bound that holds everywhere and touches the samples at one point.
    monkeypatch.setattr(certificate, "_polish",
                        lambda weights, A, d, w0: factor * w0)
    params = RdacParams(p=1)
    x = np.linspace(0.0, 1.0, 50)
    d = 2.0 + np.sin(7 * x) + x
    a, b = fit_uncertainty_bounds(x, d, params)
    ratio = d / _bound(x, a, b)
    assert np.max(ratio) <= 1.0 and np.max(ratio) >= 1.0 - 1e-14


def test_fit_of_no_uncertainty_and_bad_input():
    params = RdacParams()
    a, b = fit_uncertainty_bounds([0.0, 1.0], [0.0, 0.0], params)
    assert not np.any(a) and not np.any(b)
    with pytest.raises(ValueError, match="same"):
        fit_uncertainty_bounds([0.0, 1.0], [1.0], params)
    with pytest.raises(ValueError, match=">= 0"):
        fit_uncertainty_bounds([0.0], [-1.0], params)


# ---------------------------------------------------------------------------
# Real runs of the two-link demo set-up
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def setup():
    return two_link_setup()


@pytest.fixture(scope="module")
def two_link(plants):
    return plants[("two_link", "true")], plants[("two_link", "nominal")]


def _run(setup, two_link, params, kind="rdac", duration=RUN,
         log_period=LOG_PERIOD, **options):
    _, nominal = two_link
    q_ref = setup.trajectory.eval(0.0)[0]
    return simulate_closed_loop(
        setup.robot.true_url, make_controller(kind, nominal, params,
                                              q_ref=q_ref),
        setup.trajectory, duration=duration,
        uncertainty=setup.make_uncertainty(),
        initial_error=setup.initial_error, log_period=log_period, name=kind,
        **options)


@pytest.fixture(scope="module")
def boundary_layer(setup, two_link):
    params = RdacParams()                 # α = 0.1, β = 0
    log = _run(setup, two_link, params)
    return params, log, certify_run(log, *two_link, params)


@pytest.fixture(scope="module")
def continuous(setup, two_link):
    params = RdacParams(xi_beta=0.5)      # ξ → 0
    log = _run(setup, two_link, params)
    return params, log, certify_run(log, *two_link, params)


def _error_equation_residuals(log, cert, params, true_plant, extra):
    """‖M ė_s + C e_s + k_a e_s − T^r + T_u + ΔR_r‖ at the interior samples
    (ė_s by central differences of the logged e_s, T^r the logged robust
    torque), and the same with ``extra`` (K, n) left out of T_u."""
    dyn = ManipulatorDynamics(true_plant)
    e_s = log.diagnostics["sliding_variable"]
    T_r = log.diagnostics["robust_torque"]
    e_s_dot = (e_s[2:] - e_s[:-2]) / (log.t[2:] - log.t[:-2])[:, None]
    residual, without = [], []
    for k in range(5, len(log.t) - 5):
        q, v = log.q[k], log.v[k]
        lhs = (dyn.mass_matrix(q) @ e_s_dot[k - 1]
               + dyn.coriolis_product(q, v, e_s[k]) + params.k_a * e_s[k]
               - T_r[k])
        rhs = -(cert.T_u[k] + cert.delta_R_r[k])
        residual.append(np.linalg.norm(lhs - rhs))
        without.append(np.linalg.norm(lhs - rhs - extra[k]))
    return np.array(residual), np.array(without)


@pytest.fixture(scope="module")
def fine(setup, two_link):
    """A 1 s boundary-layer run logged every 0.5 ms, integrated in steps
    of at most 0.5 ms (the finite differences of e_s below need that
    accuracy; logs no longer shorten the steps, docs/simulation.md "The
    logs")."""
    params = RdacParams()
    config = default_simulator_config()
    config.max_step_size = 5e-4
    log = _run(setup, two_link, params, duration=1.0, log_period=5e-4,
               simulator_config=config)
    return params, log, certify_run(log, *two_link, params)


def test_error_equation_3_holds_along_a_run(fine, two_link):
    # M(q) ė_s + C(q, q̇) e_s + k_a e_s − T^r = −(T_u + ΔR_r).
    params, log, cert = fine
    np.testing.assert_array_equal(cert.damping, [0.5, 0.5])  # the URDF's
    residual, without_damping = _error_equation_residuals(
        log, cert, params, two_link[0], 0.5 * log.v)
    scale = np.max(cert.uncertainty_norm)
    assert scale > 10.0
    assert np.max(residual) < 2e-3 * scale
    assert np.median(residual) < 1e-5 * scale
    # The damping D q̇ is part of T_u: without it the identity fails.
    assert np.median(without_damping) > 100 * np.median(residual)


LIMITS = [20.0, 8.0]     # N m: the demo's torques peak near 22 and 15


@pytest.fixture(scope="module")
def saturated(setup, two_link):
    params = RdacParams()
    _, nominal = two_link
    log = simulate_closed_loop(
        setup.robot.true_url, make_controller(
            "rdac", nominal, params, q_ref=setup.trajectory.eval(0.0)[0]),
        setup.trajectory, duration=1.0, uncertainty=setup.make_uncertainty(),
        initial_error=setup.initial_error, log_period=5e-4,
        torque_limits=LIMITS)
    return params, log


def test_saturation_goes_into_T_u(saturated, two_link):
    params, log = saturated
    assert log.diagnostics["saturated"].mean() > 0.2
    cert = certify_run(log, *two_link, params, torque_limits=LIMITS)
    removed = log.tau - np.clip(log.tau, -np.array(LIMITS), LIMITS)
    np.testing.assert_array_equal(cert.saturation, removed)
    np.testing.assert_allclose(cert.T_u, log.tau_u + 0.5 * log.v + removed,
                               rtol=1e-12, atol=1e-12)
    # With T − sat(T) in T_u the error equation (3) holds on the saturated
    # run; without it, it does not.
    residual, without = _error_equation_residuals(log, cert, params,
                                                  two_link[0], removed)
    scale = np.max(cert.uncertainty_norm)
    assert np.median(residual) < 1e-5 * scale
    assert np.median(without) > 1e3 * np.median(residual)
    # The fitted bound covers that torque too, and the theorem holds.
    assert cert.verdict == "holds", cert.summary()
    assert "limiter" in cert.reason
    # Limits that do not match the log's flags are refused, with the fix.
    with pytest.raises(ValueError, match="torque_limits"):
        certify_run(log, *two_link, params)        # the URDF's 200 N m
    with pytest.raises(ValueError, match="one per joint"):
        certify_run(log, *two_link, params, torque_limits=[1.0, 2.0, 3.0])


def test_noise_and_sampling_are_not_applicable(setup, two_link):
    params = RdacParams()
    _, nominal = two_link
    q_ref = setup.trajectory.eval(0.0)[0]

    def run(duration, **options):
        sample_period = options.pop("sample_period", None)
        return simulate_closed_loop(
            setup.robot.true_url, make_controller(
                "rdac", nominal, params, q_ref=q_ref,
                sample_period=sample_period),
            setup.trajectory, duration=duration,
            uncertainty=setup.make_uncertainty(),
            initial_error=setup.initial_error, log_period=1e-3, **options)

    noisy = run(0.2, sensor_noise=SensorNoise(2, 1e-4, 2e-3, 1e-3, seed=0))
    cert = certify_run(noisy, *two_link, params, sensor_noise=True)
    assert cert.verdict == "not applicable" and cert.where == 0.0
    assert "noisy state" in cert.reason
    # Not told, the certificate sees it: the controller's e_s is not the
    # true state's.
    cert = certify_run(noisy, *two_link, params)
    assert cert.verdict == "not applicable"
    assert "did not see the true state" in cert.reason
    assert cert.state_mismatch > 1e-4

    sampled = run(0.2, sample_period=1e-3)
    cert = certify_run(sampled, *two_link, params, sample_period=1e-3)
    assert cert.verdict == "not applicable" and "sampled" in cert.reason
    cert = certify_run(sampled, *two_link, params)
    assert cert.verdict == "not applicable"
    assert "did not see the true state" in cert.reason
    cert = certify_run(sampled, *two_link, params, plant_time_step=1e-3)
    assert cert.verdict == "not applicable" and "discrete" in cert.reason
    with pytest.raises(ValueError, match="sample_period"):
        certify_run(sampled, *two_link, params, sample_period=-1.0)


def _check_constants(cert, params, log, true_plant):
    dyn = ManipulatorDynamics(true_plant)
    Ms = [dyn.mass_matrix(q) for q in log.q]
    eig = np.array([np.linalg.eigvalsh(M) for M in Ms])
    inv_lambda = 1.0 / np.asarray(params.lambda_r, float)  # scalar λ here
    sigma_min, sigma_max = eig.min(), eig.max()
    Q_max = max(sigma_max, inv_lambda)
    Q_min = min(sigma_min, inv_lambda)
    assert cert.Q_max == pytest.approx(Q_max, rel=1e-12)
    assert cert.Q_min == pytest.approx(Q_min, rel=1e-12)
    # The paper's γ₀, as Theorem 1 states it.
    gamma0_paper = min(2 * params.k_a, params.omega_r,
                       params.omega_u) / Q_max
    assert cert.paper.gamma0 == pytest.approx(gamma0_paper, rel=1e-12)
    # The sharpened γ₀′ of eq. (14) without the Rayleigh step.
    gamma0 = min(2 * params.k_a / sigma_max,
                 params.lambda_r * params.omega_r,
                 params.lambda_u * params.omega_u)
    assert cert.gamma0 == pytest.approx(gamma0, rel=1e-12)
    assert cert.sharpened.gamma0 == cert.gamma0
    assert (cert.sharpened.sigma_min, cert.sharpened.sigma_max) == (
        pytest.approx(sigma_min, rel=1e-12),
        pytest.approx(sigma_max, rel=1e-12))
    gamma = 0.5 * (params.omega_r * cert.a @ cert.a
                   + params.omega_u * cert.b @ cert.b)
    assert cert.gamma == pytest.approx(gamma, rel=1e-12)
    assert cert.paper.gamma == pytest.approx(gamma, rel=1e-12)
    # V by hand at a few samples, with the true M and ã = a − â.
    e_s = log.e_dot + params.mu * log.e
    state = log.diagnostics["adaptive_state"]
    for k in (0, 7, len(log.t) // 2, len(log.t) - 1):
        a_t = cert.a - state[k, :3]
        b_t = cert.b - state[k, 3:]
        V = 0.5 * (e_s[k] @ Ms[k] @ e_s[k] + a_t @ a_t / params.lambda_r
                   + b_t @ b_t / params.lambda_u)
        assert cert.V[k] == pytest.approx(V, rel=1e-12)
    # The fitted bound covers the run and is tight somewhere.
    assert cert.bound_ratio == pytest.approx(1.0, abs=1e-12)
    assert np.all(cert.uncertainty_norm <= cert.bound * (1 + 1e-12))
    # The paper's envelope is never below the sharpened one.
    assert np.all(cert.V_envelope <= cert.V_envelope_paper * (1 + 1e-12))
    return gamma0, gamma, sigma_min, gamma0_paper, Q_min


def _time_to_ball_by_definition(cert):
    above = np.nonzero(cert.V > cert.V_r)[0]
    if above.size == 0:
        return cert.t[0]
    return None if above[-1] == len(cert.t) - 1 else cert.t[above[-1] + 1]


def test_certificate_holds_on_the_boundary_layer_demo(boundary_layer,
                                                       two_link):
    params, log, cert = boundary_layer
    gamma0, gamma, sigma_min, gamma0_paper, Q_min = _check_constants(
        cert, params, log, two_link[0])
    V_r = (2 * params.xi_alpha + gamma) / gamma0           # eq. (16)
    assert cert.V_r == pytest.approx(V_r, rel=1e-12)
    assert cert.e_s_ball == pytest.approx(np.sqrt(2 * V_r / sigma_min),
                                          rel=1e-12)
    V_r_paper = (2 * params.xi_alpha + gamma) / gamma0_paper
    assert cert.paper.V_r == pytest.approx(V_r_paper, rel=1e-12)
    assert cert.paper.e_s_ball == pytest.approx(
        np.sqrt(2 * V_r_paper / Q_min), rel=1e-12)
    assert cert.verdict == "holds" and cert.where is None
    assert cert.holds and cert.signal_bounds_hold and cert.informative
    assert cert.state_mismatch < 1e-12 and not cert.saturation.any()
    assert cert.max_ratio <= 1.0 and cert.margin >= 0.0
    assert np.all(cert.V <= cert.V_envelope * (1 + 1e-6))
    assert np.all(cert.e_norm <= cert.e_envelope * (1 + 1e-6))
    assert np.all(cert.e_dot_norm <= cert.e_dot_envelope * (1 + 1e-6))
    # ‖e_s‖ ≤ sqrt(2 V / σ_min); Lemma 1 with γ_s between the smallest and
    # the largest e_s envelope of the run sandwiches the propagated one.
    np.testing.assert_allclose(cert.e_s_envelope,
                               np.sqrt(2 * cert.V_envelope / sigma_min),
                               rtol=1e-12)
    t, mu = log.t - log.t[0], params.mu
    decay = np.exp(-mu * t)
    e0 = np.linalg.norm(log.e[0])
    low = decay * e0 + cert.e_s_envelope.min() / mu * (1 - decay)
    high = decay * e0 + cert.e_s_envelope.max() / mu * (1 - decay)
    assert np.all(low <= cert.e_envelope * (1 + 1e-12))
    assert np.all(cert.e_envelope <= high * (1 + 1e-12))
    np.testing.assert_allclose(cert.e_dot_envelope,
                               cert.e_s_envelope + mu * cert.e_envelope,
                               rtol=1e-12)
    # The envelope starts at V(t₀) and the run follows it at first.
    assert cert.V_envelope[0] == cert.V[0]
    assert cert.max_ratio > 0.9
    assert cert.time_to_ball == _time_to_ball_by_definition(cert)


def test_certificate_holds_with_a_decaying_xi(continuous, two_link):
    params, log, cert = continuous
    gamma0, gamma, *_ = _check_constants(cert, params, log, two_link[0])
    assert cert.V_r == pytest.approx(gamma / gamma0, rel=1e-12)
    # The envelope is the integral of (15) with ξ = α e^(−β t). Here the
    # sharpened γ₀′ = λ ω = 0.5 equals β: the middle term is 2α t e^(−γ₀t)
    # (the branch the paper's (17) misprints); the paper's γ₀ ≠ β.
    t = log.t - log.t[0]
    alpha, beta = params.xi_alpha, params.xi_beta
    assert gamma0 == beta
    expected = (np.exp(-gamma0 * t) * cert.V[0]
                + 2 * alpha * t * np.exp(-gamma0 * t)
                + gamma / gamma0 * (1 - np.exp(-gamma0 * t)))
    np.testing.assert_allclose(cert.V_envelope, expected, rtol=1e-9)
    g0 = cert.paper.gamma0
    expected = (np.exp(-g0 * t) * cert.V[0]
                + 2 * alpha * (np.exp(-beta * t) - np.exp(-g0 * t))
                / (g0 - beta)
                + gamma / g0 * (1 - np.exp(-g0 * t)))
    np.testing.assert_allclose(cert.V_envelope_paper, expected, rtol=1e-9)
    assert cert.holds and cert.signal_bounds_hold
    assert cert.time_to_ball == _time_to_ball_by_definition(cert)


def test_predicted_constants_match_the_run(boundary_layer, two_link):
    params, log, cert = boundary_layer
    bounds = inertia_bounds(two_link[0], log.q)
    prediction = predict_guarantee(params, cert.a, cert.b, bounds)
    assert prediction.gamma0 == pytest.approx(cert.gamma0, rel=1e-12)
    assert prediction.V_r == pytest.approx(cert.V_r, rel=1e-12)
    assert prediction.e_ball == pytest.approx(cert.e_ball, rel=1e-12)


def test_a_corrupted_log_is_caught(boundary_layer, two_link):
    params, log, _ = boundary_layer
    q = log.q.copy()
    q[log.t >= 1.5, 0] += 0.5          # a 0.5 rad jump of joint 1's reading
    corrupted = dataclasses.replace(log, q=q)
    cert = certify_run(corrupted, *two_link, params)
    # The controller's logged e_s no longer matches the logged state.
    assert cert.verdict == "not applicable" and not cert.holds
    assert cert.where == pytest.approx(1.5, abs=2 * LOG_PERIOD)
    assert "sliding_variable" in cert.reason
    assert cert.state_mismatch == pytest.approx(params.mu * 0.5, rel=1e-9)
    # Without that diagnostic the jump shows in V instead.
    blind = dataclasses.replace(corrupted, diagnostics={
        k: v for k, v in log.diagnostics.items()
        if k != "sliding_variable"})
    cert = certify_run(blind, *two_link, params)
    assert cert.verdict == "fails" and not cert.holds
    assert cert.max_ratio > 1.0
    assert cert.margin < 0.0
    assert cert.where == pytest.approx(1.5, abs=2 * LOG_PERIOD)
    assert cert.max_ratio_time >= cert.where

    # A 5 rad glitch on [1, 2) s: V leaves the ball and comes back.
    q = log.q.copy()
    q[(log.t >= 1.0) & (log.t < 2.0), 0] += 5.0
    cert = certify_run(dataclasses.replace(blind, q=q), *two_link, params)
    assert cert.verdict == "fails" and not cert.signal_bounds_hold
    assert np.max(cert.V) > cert.V_r
    assert cert.time_to_ball == _time_to_ball_by_definition(cert)
    assert cert.time_to_ball == pytest.approx(2.0, abs=2 * LOG_PERIOD)


@pytest.mark.parametrize("excess, holds", [(1e-7, True), (1e-5, False),
                                           (0.5, False)])
def test_the_verdict_and_its_tolerance(boundary_layer, two_link, excess,
                                       holds):
    # Rewrite the logged â₀ at one late sample so that V there is exactly
    # (1 + excess) V_env (a, b and the envelope do not depend on â there).
    params, log, cert = boundary_layer
    k = 2000
    target = (1.0 + excess) * cert.V_envelope[k]
    state = log.diagnostics["adaptive_state"].copy()
    a_tilde = cert.a[0] - state[k, 0]
    state[k, 0] = cert.a[0] + np.sqrt(
        a_tilde ** 2 + 2 * params.lambda_r * (target - cert.V[k]))
    bad = dataclasses.replace(
        log, diagnostics={**log.diagnostics, "adaptive_state": state})
    changed = certify_run(bad, *two_link, params)
    assert changed.V[k] == pytest.approx(target, rel=1e-12)
    assert changed.holds is holds
    # Tampered above the sharpened envelope: "fails", at that instant.
    assert changed.verdict == ("holds" if holds else "fails")
    assert changed.where == (None if holds else log.t[k])
    assert changed.first_violation_time == (None if holds else log.t[k])
    assert changed.max_ratio == pytest.approx(1.0 + excess, rel=1e-9)
    assert changed.max_ratio_time == log.t[k]


def test_the_robust_term_off_breaks_the_certificate(setup, two_link):
    # RDAC without T^r (the rdac_nominal baseline, adaptation still running)
    # is not the law of Theorem 1: â drifts up and V leaves the envelope.
    params = RdacParams()
    log = _run(setup, two_link, params, kind="rdac_nominal")
    cert = certify_run(log, *two_link, params)
    assert cert.verdict == "fails" and cert.max_ratio > 2.0


def test_given_bounds_that_do_not_cover_the_run(boundary_layer, two_link):
    params, log, cert = boundary_layer
    half = certify_run(log, *two_link, params,
                       bounds=(cert.a / 2, cert.b / 2))
    assert half.bound_ratio == pytest.approx(2.0, rel=1e-9)
    np.testing.assert_array_equal(half.a, cert.a / 2)
    assert half.verdict in ("fails", "not applicable")
    first = log.t[np.argmax(half.uncertainty_norm > half.bound * (1 + 1e-6))]
    assert half.hypothesis_end == first


def test_bounds_fitted_on_part_of_the_run_never_hold(boundary_layer,
                                                     two_link):
    # Gains fitted on the first half of the run: the second half exceeds
    # them, the theorem's hypothesis fails there, and the verdict says so.
    params, log, cert = boundary_layer
    K = len(log.t) // 2
    a, b = fit_uncertainty_bounds(cert.x_e_norm[:K],
                                  cert.uncertainty_norm[:K], params)
    part = certify_run(log, *two_link, params, bounds=(a, b))
    assert part.bound_ratio > 1.2
    assert part.verdict in ("fails", "not applicable") and not part.holds
    exceeded = part.uncertainty_norm > part.bound * (1 + part.rtol)
    assert not exceeded[:K].any()
    assert part.hypothesis_end == log.t[np.argmax(exceeded)] > log.t[K - 1]
    if part.verdict == "not applicable":
        assert part.where == part.hypothesis_end
        assert "hypothesis" in part.reason
        # V is under its envelope where the hypothesis holds.
        before = log.t < part.hypothesis_end
        assert np.all(part.V[before] <= part.V_envelope[before]
                      * (1 + part.rtol) + part.atol)
    assert "not applicable" in part.summary() or "fails" in part.summary()


# ---------------------------------------------------------------------------
# The sharpened constants: by hand, and the derivation checked
# ---------------------------------------------------------------------------
def _true_two_link_mass_matrix(q):
    """The shipped true two-link arm in closed form (docs/models.md): links
    of 1.3 and 1.4 kg with centres of mass at 0.55 and 0.6 m, I = m l²/12
    with l = 1 m, and a 0.5 kg solid sphere (I = 5e-4) welded at the tip of
    link 2, merged into link 2 by the parallel-axis theorem."""
    m_link, c_link, I_link = 1.4, 0.6, 1.4 / 12
    m_tip, c_tip, I_tip = 0.5, 1.0, 5e-4
    m2 = m_link + m_tip
    lc2 = (m_link * c_link + m_tip * c_tip) / m2
    I2 = (I_link + m_link * (c_link - lc2) ** 2
          + I_tip + m_tip * (c_tip - lc2) ** 2)
    return spong_M(q, m1=1.3, m2=m2, l1=1.0, lc1=0.55, lc2=lc2,
                   I1=1.3 / 12, I2=I2)


def _eig_2x2(M):
    half_trace = 0.5 * (M[0, 0] + M[1, 1])
    det = M[0, 0] * M[1, 1] - M[0, 1] ** 2
    root = np.sqrt(half_trace ** 2 - det)
    return half_trace - root, half_trace + root


def test_sharpened_constants_by_hand_on_the_two_link_arm(boundary_layer):
    params, log, cert = boundary_layer
    eig = np.array([_eig_2x2(_true_two_link_mass_matrix(q)) for q in log.q])
    sigma_min, sigma_max = eig[:, 0].min(), eig[:, 1].max()
    assert cert.sharpened.sigma_min == pytest.approx(sigma_min, rel=1e-9)
    assert cert.sharpened.sigma_max == pytest.approx(sigma_max, rel=1e-9)
    # RdacParams(): k_a = 20, λ = 100, ω = 0.005, α = 0.1, β = 0, μ = 10.
    # 2 k_a / σ_max ≈ 40 / 7.2 ≈ 5.6 against λ ω = 0.5: λ_r ω_r sets γ₀′.
    assert 2 * 20 / sigma_max > 100 * 0.005
    assert cert.gamma0 == pytest.approx(0.5, rel=1e-12)
    assert cert.sharpened.gamma0_set_by == "λ_r ω_r"
    gamma = 0.005 / 2 * (cert.a @ cert.a + cert.b @ cert.b)
    V_r = (2 * 0.1 + gamma) / 0.5
    assert cert.V_r == pytest.approx(V_r, rel=1e-9)
    assert cert.e_s_ball == pytest.approx(np.sqrt(2 * V_r / sigma_min),
                                          rel=1e-9)
    assert cert.e_ball == pytest.approx(cert.e_s_ball / 10, rel=1e-12)
    assert cert.e_dot_ball == pytest.approx(2 * cert.e_s_ball, rel=1e-12)
    # The paper's: Q_max = σ_max (> 1/λ = 0.01), Q_min = 1/λ = 0.01.
    assert cert.paper.gamma0 == pytest.approx(0.005 / sigma_max, rel=1e-9)
    assert cert.paper.Q_min == pytest.approx(0.01, rel=1e-12)
    V_r_paper = (2 * 0.1 + gamma) * sigma_max / 0.005
    assert cert.paper.V_r == pytest.approx(V_r_paper, rel=1e-9)
    assert cert.paper.e_ball == pytest.approx(
        np.sqrt(2 * V_r_paper / 0.01) / 10, rel=1e-9)
    # Over the whole workspace (cos q₂ ∈ [−1, 1]) for predict_guarantee.
    q2 = np.linspace(-np.pi, np.pi, 2001)
    eig = np.array([_eig_2x2(_true_two_link_mass_matrix([0.0, x]))
                    for x in q2])
    bounds = (eig[:, 0].min(), eig[:, 1].max())
    g = predict_guarantee(params, cert.a, cert.b, bounds)
    assert g.gamma0 == pytest.approx(min(40 / bounds[1], 0.5), rel=1e-12)
    assert g.e_ball == pytest.approx(
        np.sqrt(2 * (0.2 + gamma) / g.gamma0 / bounds[0]) / 10, rel=1e-9)


def test_the_sharpened_step_of_the_proof_is_valid_and_tight():
    # From (14): −k_a‖e_s‖² − ω_r/2‖ã‖² − ω_u/2‖b̃‖² ≤ −γ₀′ V, and
    # ‖e_s‖² ≤ 2 V / σ_min(M), for every M, e_s, ã, b̃; and no larger γ₀′
    # (no smaller σ factor) would do: equality in the extreme directions.
    rng = np.random.default_rng(3)
    for trial in range(40):
        n = int(rng.integers(2, 6))
        Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
        sig = np.sort(rng.uniform(0.05, 10.0, n))
        M = Q @ np.diag(sig) @ Q.T
        params = RdacParams(k_a=float(rng.uniform(0.5, 50)),
                            lambda_r=float(rng.uniform(0.1, 500)),
                            lambda_u=float(rng.uniform(0.1, 500)),
                            omega_r=float(rng.uniform(1e-3, 1)),
                            omega_u=float(rng.uniform(1e-3, 1)),
                            mu=1.0)
        g = predict_guarantee(params, np.zeros(3), np.zeros(3),
                              (sig[0], sig[-1]))
        paper = predict_guarantee(params, np.zeros(3), np.zeros(3),
                                  (sig[0], sig[-1]), constants="paper")
        assert g.gamma0 >= paper.gamma0 and g.e_s_factor >= paper.e_s_factor

        def decrease_over_V(e_s, a_t, b_t):
            decrease = (params.k_a * e_s @ e_s
                        + params.omega_r / 2 * a_t @ a_t
                        + params.omega_u / 2 * b_t @ b_t)
            V = 0.5 * (e_s @ M @ e_s + a_t @ a_t / params.lambda_r
                       + b_t @ b_t / params.lambda_u)
            return decrease / V, V

        for _ in range(20):
            e_s, a_t, b_t = (rng.normal(size=n), rng.normal(size=3),
                             rng.normal(size=3))
            ratio, V = decrease_over_V(e_s, a_t, b_t)
            assert ratio >= g.gamma0 * (1 - 1e-12)
            assert e_s @ e_s <= 2 * V / g.sigma_min * (1 + 1e-12)
        zero_n, zero_3 = np.zeros(n), np.zeros(3)
        extremes = [decrease_over_V(Q[:, -1], zero_3, zero_3)[0],
                    decrease_over_V(zero_n, np.ones(3), zero_3)[0],
                    decrease_over_V(zero_n, zero_3, np.ones(3))[0]]
        assert min(extremes) == pytest.approx(g.gamma0, rel=1e-9)
        _, V = decrease_over_V(Q[:, 0], zero_3, zero_3)
        assert 1.0 == pytest.approx(2 * V / g.sigma_min, rel=1e-9)


def test_dV_dt_along_a_run_is_under_the_sharpened_bound(fine):
    # dV/dt by central differences of V along the run, against the right
    # side of (14) and against −γ₀′ V + 2ξ + γ (ξ = α, β = 0).
    params, log, cert = fine
    dV = (cert.V[2:] - cert.V[:-2]) / (log.t[2:] - log.t[:-2])
    state = log.diagnostics["adaptive_state"]
    a_t, b_t = cert.a - state[:, :3], cert.b - state[:, 3:]
    rhs_14 = (-params.k_a * cert.e_s_norm ** 2
              - params.omega_r / 2 * np.sum(a_t ** 2, axis=1)
              - params.omega_u / 2 * np.sum(b_t ** 2, axis=1)
              + 2 * params.xi_alpha + cert.gamma)[1:-1]
    rhs_15 = (-cert.gamma0 * cert.V + 2 * params.xi_alpha
              + cert.gamma)[1:-1]
    assert np.all(dV <= rhs_14)
    assert np.all(rhs_14 <= rhs_15 + 1e-12)
    # The paper's γ₀ gives a larger right side still.
    rhs_paper = (-cert.paper.gamma0 * cert.V + 2 * params.xi_alpha
                 + cert.gamma)[1:-1]
    assert np.all(rhs_15 <= rhs_paper)
    assert np.min(rhs_15 - dV) < 0.5     # the bound is approached


def test_v_under_the_sharpened_envelope_on_every_continuous_scenario():
    # Every shipped scenario's continuous RDAC runs (noise-free, continuous
    # plant), 0.5 s each: V stays under the sharpened envelope.
    checked = []
    for name, _ in list_scenarios():
        scenario = load_scenario(name)
        configs = [c for c in scenario.controllers
                   if c.kind == "rdac" and not c.sample_period]
        if (not configs or scenario.uncertainty.sensor_noise is not None
                or scenario.robot.time_step):
            continue
        scenario.duration = 0.5
        scenario.events = [e for e in scenario.events if e.at < 0.5]
        logs = run_scenario(scenario, [c.label for c in configs])
        nominal = load_plant(scenario.robot.nominal_model)
        true_plant, true_context = load_true_plant(
            scenario.robot.true_model or scenario.robot.nominal_model,
            scenario.robot.mismatch)
        limits = (effort_limits_of(true_plant)
                  if scenario.uncertainty.torque_limits else None)
        for config in configs:
            params = (config.gains or scenario.gains).to_params()
            cert = certify_run(logs[config.label], true_plant, nominal,
                               params, true_context=true_context,
                               torque_limits=limits)
            assert cert.verdict == "holds", (name, cert.summary())
            assert np.all(cert.V <= cert.V_envelope * (1 + 1e-6))
            assert cert.gamma0 > cert.paper.gamma0
            checked.append(name)
    assert len(set(checked)) >= 6
    assert "iiwa14_payload" in checked


def test_a_vacuous_bound_is_labelled(boundary_layer, two_link):
    # Bounds 40× the fitted ones hold but make the ‖e‖ ball wider than the
    # joint range: "holds, but ... not informative", with the reason.
    params, log, cert = boundary_layer
    wide = certify_run(log, *two_link, params,
                       bounds=(40 * cert.a, 40 * cert.b))
    assert wide.verdict == "holds" and not wide.informative
    assert wide.joint_range == pytest.approx(np.linalg.norm([12.56] * 2))
    assert wide.e_ball > wide.joint_range
    assert wide.verdict_text == (
        f"holds, but the bound ({wide.e_ball:.3g} rad) is wider than the "
        f"joint range ({wide.joint_range:.3g} rad): not informative")
    assert "λ_r ω_r" in wide.note and "predict_guarantee" in wide.note
    # The suggestion is predict_guarantee's number for the named change.
    better = predict_guarantee(
        dataclasses.replace(params, lambda_r=1000.0, lambda_u=1000.0),
        wide.a, wide.b, (wide.sharpened.sigma_min, wide.sharpened.sigma_max))
    assert "λ_r = λ_u × 10" in wide.note
    assert f"{better.e_ball:.3g} rad" in wide.note
    assert "not informative" in wide.summary()
    # The fitted run is informative with the sharpened constants and not
    # with the paper's; the note says so.
    assert cert.informative and cert.paper.e_ball > cert.joint_range
    assert "paper's constants" in cert.note


def test_between_samples(fine, two_link):
    # The check is made at the log's samples. Fitting on every 8th sample
    # (4 ms) and checking on all (0.5 ms) measures what the samples miss:
    # the hypothesis is exceeded between samples by a few 1e-6 (relative),
    # and V stays under the envelope there (docs/certificates.md).
    params, log, cert = fine
    pick = slice(None, None, 8)
    coarse = dataclasses.replace(
        log, t=log.t[pick], q=log.q[pick], v=log.v[pick],
        q_d=log.q_d[pick], v_d=log.v_d[pick], a_d=log.a_d[pick],
        tau=log.tau[pick], tau_u=log.tau_u[pick],
        diagnostics={k: v[pick] for k, v in log.diagnostics.items()})
    sparse = certify_run(coarse, *two_link, params)
    assert sparse.holds and sparse.max_log_interval == pytest.approx(4e-3)
    dense = certify_run(log, *two_link, params,
                        bounds=(sparse.a, sparse.b))
    assert 1.0 <= dense.bound_ratio < 1.0 + 1e-4
    assert dense.envelope_holds


def test_plot_certificate_writes_a_png(boundary_layer, two_link, tmp_path):
    params, log, cert = boundary_layer
    path = plot_certificate(cert, tmp_path / "cert.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    half = certify_run(log, *two_link, params,
                       bounds=(cert.a / 2, cert.b / 2))
    path = plot_certificate(half, tmp_path / "half.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_error_norm_plot_keeps_the_axis_on_the_data(boundary_layer,
                                                    monkeypatch, tmp_path):
    # A bound 1000× above the data is an arrow and a note, not a line that
    # stretches the axis; one near the data is a dashed line.
    params, log, cert = boundary_layer
    figures = []
    monkeypatch.setattr(plots, "_save",
                        lambda fig, path: figures.append(fig) or path)
    far = dataclasses.replace(log, name="far")
    near = dataclasses.replace(log, name="near")
    top = float(np.max(np.linalg.norm(log.e, axis=1)))
    plots.plot_error_norms([far, near], tmp_path / "e.png",
                           {"far": 1e3 * top, "near": 1.5 * top})
    ax = figures[0].axes[0]
    assert ax.get_ylim()[1] < 3 * top
    notes = [child.get_text() for child in ax.texts]
    assert notes == [f"far: ultimate bound {1e3 * top:.3g} rad: off scale ↑"]
    labels = ax.get_legend_handles_labels()[1]
    assert f"near: ultimate bound {1.5 * top:.3g} rad" in labels
    assert not any(label.startswith("far:") for label in labels)
    plt.close(figures[0])


CLI_SCENARIO = """\
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
  torque_limits: true
NOISE
controllers:
  - {kind: rdac}
  - {kind: rdac, name: rdac_1khz, sample_period: 0.001}
  - {kind: idc}
duration: 0.2
settle_time: 0.1
log_period: 0.002
initial_error: [0.05, -0.05]
"""


@pytest.mark.parametrize("noise", [False, True])
def test_the_cli_certifies_what_the_theorem_covers(tmp_path, capsys, noise):
    path = tmp_path / "s.yaml"
    path.write_text(CLI_SCENARIO.replace("NOISE", (
        "  sensor_noise: {position_std: 1.0e-4, velocity_std: 1.0e-3}"
        if noise else "")), encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main(["compare", str(path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "rdac_1khz: Theorem 1 not applicable from t = 0 s (sampled " \
        "controller): the controller is sampled every 0.001 s" in printed
    entries = json.loads((out / "metrics.json").read_text())["controllers"]
    continuous = entries["rdac"]["certificate"]
    sampled = entries["rdac_1khz"]["certificate"]
    assert "certificate" not in entries["idc"]
    if noise:
        assert continuous["verdict"] == "not applicable"
        assert continuous["cause"] == "sensor noise"
    else:
        assert continuous["verdict"] == "holds" and continuous["holds"]
        assert continuous["saturated"] is False
        assert continuous["sharpened"]["gamma0"] == continuous["gamma0"]
        assert continuous["paper"]["gamma0"] < continuous["gamma0"]
    assert sampled["verdict"] == "not applicable" and sampled["where"] == 0
    assert sampled["cause"] == "sampled controller"
    assert "sampled every 0.001 s" in sampled["reason"]
    table = (out / "summary.md").read_text()
    assert "| not applicable from t = 0 s (sampled controller) |" in table
    assert ("| holds |" in table) is not noise
    assert (out / "certificate_rdac_1khz.png").exists()


# ---------------------------------------------------------------------------
# The design aid
# ---------------------------------------------------------------------------
def test_predict_guarantee_by_hand():
    params = RdacParams(mu=5.0, k_a=[3.0, 4.0], lambda_r=2.0, lambda_u=4.0,
                        omega_r=1.0, omega_u=2.0, p=1, xi_alpha=0.2)
    a, b = [1.0, 2.0, 0.0], [3.0, 0.0]
    # The paper's: Q_max = max(1.5, 1/2) = 1.5, Q_min = min(0.2, 1/4) = 0.2,
    # γ₀ = min(2·3, 1, 2)/1.5, γ = ½·1·5 + ½·2·9 = 11.5, V_r = (0.4 + γ)/γ₀.
    g = predict_guarantee(params, a, b, inertia_bounds=(0.2, 1.5),
                          constants="paper")
    assert g.constants == "paper" and g.gamma0_set_by == "ω_r / Q_max"
    assert (g.Q_max, g.Q_min) == (1.5, 0.2)
    assert g.gamma0 == pytest.approx(1 / 1.5)
    assert g.gamma == pytest.approx(11.5)
    assert g.V_r == pytest.approx(11.9 * 1.5)
    assert g.e_s_ball == pytest.approx(np.sqrt(2 * 11.9 * 1.5 / 0.2))
    assert g.e_ball == pytest.approx(g.e_s_ball / 5.0)
    assert g.e_dot_ball == pytest.approx(2 * g.e_s_ball)
    assert g.decay_time == pytest.approx(1.5)
    # Sharpened (the default): γ₀′ = min(2·3/1.5, 2·1, 4·2) = 2 (λ_r ω_r),
    # V_r = 11.9/2, ‖e_s‖ ball sqrt(2 V_r / σ_min) with σ_min = 0.2.
    s = predict_guarantee(params, a, b, inertia_bounds=(0.2, 1.5))
    assert s.constants == "sharpened" and s.gamma0_set_by == "λ_r ω_r"
    assert s.gamma0 == pytest.approx(2.0)
    assert s.gamma == pytest.approx(11.5)
    assert s.V_r == pytest.approx(11.9 / 2)
    assert s.e_s_ball == pytest.approx(np.sqrt(2 * 11.9 / 2 / 0.2))
    assert s.e_ball == pytest.approx(s.e_s_ball / 5.0)
    assert s.decay_time == pytest.approx(0.5)
    # Here σ_min = Q_min, so only γ₀ differs: 3× faster, balls √3 smaller.
    assert g.e_ball / s.e_ball == pytest.approx(np.sqrt(3.0))
    # k_a sets γ₀′ when λω is large: 2·3/1.5 = 4 < 10·1, 10·2.
    s = predict_guarantee(dataclasses.replace(params, lambda_r=10.0,
                                              lambda_u=10.0), a, b,
                          (0.2, 1.5))
    assert s.gamma0 == pytest.approx(4.0)
    assert s.gamma0_set_by == "2 k_a / σ_max(M)"
    # β > 0: ξ → 0 and V_r = γ/γ₀; small λ: 1/λ sets Q_max (paper).
    for constants, gamma0 in (("paper", 1 / 1.5), ("sharpened", 2.0)):
        g = predict_guarantee(dataclasses.replace(params, xi_beta=0.3), a,
                              b, (0.2, 1.5), constants=constants)
        assert g.V_r == pytest.approx(11.5 / gamma0)
    g = predict_guarantee(dataclasses.replace(params, lambda_r=0.1), a, b,
                          (0.2, 1.5), constants="paper")
    assert g.Q_max == pytest.approx(10.0)
    assert g.gamma0 == pytest.approx(0.1)
    s = predict_guarantee(dataclasses.replace(params, lambda_r=0.1), a, b,
                          (0.2, 1.5))
    assert s.gamma0 == pytest.approx(0.1 * 1.0)            # λ_r ω_r
    # Per-component λ: the smallest of each bound's.
    s = predict_guarantee(dataclasses.replace(
        params, lambda_r=[2.0, 0.5, 3.0], lambda_u=[4.0, 1.5]), a, b,
        (0.2, 1.5))
    assert s.gamma0 == pytest.approx(min(0.5 * 1.0, 1.5 * 2.0))


def test_predict_guarantee_rejects_bad_input():
    params = RdacParams()
    with pytest.raises(ValueError, match="p \\+ 1"):
        predict_guarantee(params, [1, 0, 0], [1, 0], (0.1, 1.0))
    with pytest.raises(ValueError, match=">= 0"):
        predict_guarantee(params, [-1, 0, 0], [1, 0, 0], (0.1, 1.0))
    with pytest.raises(ValueError, match="σ_min"):
        predict_guarantee(params, [1, 0, 0], [1, 0, 0], (1.0, 0.1))
    with pytest.raises(ValueError, match="constants"):
        predict_guarantee(params, [1, 0, 0], [1, 0, 0], (0.1, 1.0),
                          constants="tight")


# ---------------------------------------------------------------------------
# Bad input to certify_run
# ---------------------------------------------------------------------------
def test_certify_run_rejects_mismatched_plants(boundary_layer, plants):
    params, log, _ = boundary_layer
    with pytest.raises(ValueError, match="2 joints and nominal_plant 7"):
        certify_run(log, plants[("two_link", "true")],
                    plants[("iiwa14", "nominal")], params)


def test_certify_run_needs_the_adaptive_state(boundary_layer, setup,
                                              two_link):
    params, log, _ = boundary_layer
    with pytest.raises(ValueError, match="adaptive_state"):
        certify_run(dataclasses.replace(log, diagnostics={}), *two_link,
                    params)
    idc = _run(setup, two_link, params, kind="idc", duration=0.05)
    with pytest.raises(ValueError, match="no diagnostics\\['adaptive_state"):
        certify_run(idc, *two_link, params)
    with pytest.raises(ValueError, match="params.p = 3"):
        certify_run(log, *two_link, dataclasses.replace(params, p=3))
    with pytest.raises(ValueError, match="log.v has shape"):
        certify_run(dataclasses.replace(log, v=log.v[:, :1]), *two_link,
                    params)


# ---------------------------------------------------------------------------
# The fit's scaling: norms of any size (a saturated arm's reach 1e7 N m)
# ---------------------------------------------------------------------------
def _unscaled_fit(x, d, params):
    """The fit's program solved as written, on the raw data (Clarabel, no
    normalization, no refinement); None where the solver fails."""
    from pydrake.solvers import MathematicalProgram, Solve
    p = params.p
    A = np.hstack([x[:, None] ** np.arange(3), x[:, None] ** np.arange(p + 1)])
    weights = np.concatenate([np.full(3, params.omega_r),
                              np.full(p + 1, params.omega_u)])
    prog = MathematicalProgram()
    w = prog.NewContinuousVariables(A.shape[1], "w")
    prog.AddQuadraticCost(np.diag(weights), np.zeros(w.size), w,
                          is_convex=True)
    prog.AddLinearConstraint(A, d, np.full(d.size, np.inf), w)
    prog.AddBoundingBoxConstraint(0.0, np.inf, w)
    result = Solve(prog)
    return result.GetSolution(w) if result.is_success() else None


def _scipy_fit(x, d, params):
    """The same program by scipy alone (SLSQP on the data divided by its
    largest value, the solution multiplied back): an independent optimum."""
    from scipy.optimize import minimize
    p = params.p
    A = np.hstack([x[:, None] ** np.arange(3), x[:, None] ** np.arange(p + 1)])
    weights = np.concatenate([np.full(3, params.omega_r),
                              np.full(p + 1, params.omega_u)])
    s = d.max()
    result = minimize(lambda w: 0.5 * weights @ (w * w),
                      np.full(A.shape[1], 1.0),
                      jac=lambda w: weights * w, method="SLSQP",
                      bounds=[(0.0, None)] * A.shape[1],
                      constraints=[{"type": "ineq",
                                    "fun": lambda w: A @ w - d / s,
                                    "jac": lambda w: A}],
                      options={"ftol": 1e-14, "maxiter": 500})
    assert result.success, result.message
    return s * result.x


def _fit_data(seed=3, size=300):
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 2.5, size)
    d = (0.3 + 0.2 * x + 0.5 * x ** 2) * rng.uniform(0.2, 1.0, size)
    return x, d


def test_fit_equals_the_unscaled_program_where_that_one_solves():
    params = RdacParams(p=2)
    x, d = _fit_data()
    raw = _unscaled_fit(x, d, params)
    assert raw is not None
    a, b = fit_uncertainty_bounds(x, d, params)
    # The raw solve is at the solver's tolerance; both are the optimum.
    np.testing.assert_allclose(np.concatenate([a, b]), raw, rtol=1e-5,
                               atol=1e-7 * raw.max())
    assert _gamma(params, a, b) <= _gamma(params, raw[:3], raw[3:]) * (
        1 + 1e-9)


@pytest.mark.parametrize("scale", [1e-6, 1e-3, 1.0, 1e3, 1e6, 5.3e7, 1e9])
def test_fit_solves_on_norms_from_1e_minus_6_to_1e9(scale):
    # The program is linear in d: the fit of s d is s times the fit of d.
    # (Clarabel on the raw program reports it infeasible from about 1e6 on
    # with drake 1.51; the normalized program solves at every scale.)
    params = RdacParams(p=2)
    x, d = _fit_data()
    a1, b1 = fit_uncertainty_bounds(x, d, params)
    a, b = fit_uncertainty_bounds(x, scale * d, params)
    w = np.concatenate([a, b])
    np.testing.assert_allclose(w, scale * np.concatenate([a1, b1]),
                               rtol=1e-9, atol=1e-12 * scale)
    # It bounds every sample and touches them at one.
    bound = _bound(x, a, b)
    assert np.all(scale * d <= bound * (1 + 1e-12))
    assert np.max(scale * d / bound) >= 1.0 - 1e-12
    # Tight against scipy's optimum of the same program: same γ.
    ref = _scipy_fit(x, scale * d, params)
    assert np.all(_bound(x, ref[:3], ref[3:]) >= scale * d * (1 - 1e-6))
    assert _gamma(params, a, b) == pytest.approx(
        _gamma(params, ref[:3], ref[3:]), rel=1e-5)
    assert _gamma(params, a, b) <= _gamma(params, ref[:3], ref[3:]) * (
        1 + 1e-6)

