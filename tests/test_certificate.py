"""Theorem 1 and Lemma 1 checked along runs (rsdac_drake.certificate).

Every expected number here is computed in the test, by another route than
the code under test: an RK4 integration of eq. (15), Lagrange-multiplier
optima, the error equation (3) by finite differences, hand-evaluated
constants."""

import dataclasses

import numpy as np
import pytest

from rsdac_drake import (ManipulatorDynamics, RdacParams, make_controller,
                         simulate_closed_loop)
from rsdac_drake import certificate
from rsdac_drake.certificate import (certify_run, fit_uncertainty_bounds,
                                     inertia_bounds, lyapunov_envelope,
                                     predict_guarantee)
from rsdac_drake.demo import two_link_setup
from rsdac_drake.plots import plot_certificate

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
         log_period=LOG_PERIOD):
    _, nominal = two_link
    q_ref = setup.trajectory.eval(0.0)[0]
    return simulate_closed_loop(
        setup.robot.true_url, make_controller(kind, nominal, params,
                                              q_ref=q_ref),
        setup.trajectory, duration=duration,
        uncertainty=setup.make_uncertainty(),
        initial_error=setup.initial_error, log_period=log_period, name=kind)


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


def test_error_equation_3_holds_along_a_run(setup, two_link):
    # M(q) ė_s + C(q, q̇) e_s + k_a e_s − T^r = −(T_u + ΔR_r), with ė_s by
    # central differences of the logged e_s and T^r the logged robust torque.
    params = RdacParams()
    log = _run(setup, two_link, params, duration=1.0, log_period=5e-4)
    cert = certify_run(log, *two_link, params)
    np.testing.assert_array_equal(cert.damping, [0.5, 0.5])  # the URDF's
    dyn = ManipulatorDynamics(two_link[0])
    e_s = log.diagnostics["sliding_variable"]
    T_r = log.diagnostics["robust_torque"]
    e_s_dot = (e_s[2:] - e_s[:-2]) / (log.t[2:] - log.t[:-2])[:, None]
    interior = range(5, len(log.t) - 5)
    residual, without_damping = [], []
    for k in interior:
        q, v = log.q[k], log.v[k]
        lhs = (dyn.mass_matrix(q) @ e_s_dot[k - 1]
               + dyn.coriolis_product(q, v, e_s[k]) + params.k_a * e_s[k]
               - T_r[k])
        rhs = -(cert.T_u[k] + cert.delta_R_r[k])
        residual.append(np.linalg.norm(lhs - rhs))
        without_damping.append(np.linalg.norm(
            lhs - rhs - 0.5 * log.v[k]))   # ΔR_r + logged T_u only
    scale = np.max(cert.uncertainty_norm)
    assert scale > 10.0
    assert np.max(residual) < 2e-3 * scale
    assert np.median(residual) < 1e-5 * scale
    # The damping D q̇ is part of T_u: without it the identity fails.
    assert np.median(without_damping) > 100 * np.median(residual)


def _check_constants(cert, params, log, true_plant):
    dyn = ManipulatorDynamics(true_plant)
    Ms = [dyn.mass_matrix(q) for q in log.q]
    eig = np.array([np.linalg.eigvalsh(M) for M in Ms])
    inv_lambda = 1.0 / np.asarray(params.lambda_r, float)  # scalar λ here
    Q_max = max(eig.max(), inv_lambda)
    Q_min = min(eig.min(), inv_lambda)
    assert cert.Q_max == pytest.approx(Q_max, rel=1e-12)
    assert cert.Q_min == pytest.approx(Q_min, rel=1e-12)
    gamma0 = min(2 * params.k_a, params.omega_r, params.omega_u) / Q_max
    assert cert.gamma0 == pytest.approx(gamma0, rel=1e-12)
    gamma = 0.5 * (params.omega_r * cert.a @ cert.a
                   + params.omega_u * cert.b @ cert.b)
    assert cert.gamma == pytest.approx(gamma, rel=1e-12)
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
    return gamma0, gamma, Q_min


def _time_to_ball_by_definition(cert):
    above = np.nonzero(cert.V > cert.V_r)[0]
    if above.size == 0:
        return cert.t[0]
    return None if above[-1] == len(cert.t) - 1 else cert.t[above[-1] + 1]


def test_certificate_holds_on_the_boundary_layer_demo(boundary_layer,
                                                       two_link):
    params, log, cert = boundary_layer
    gamma0, gamma, Q_min = _check_constants(cert, params, log, two_link[0])
    V_r = (2 * params.xi_alpha + gamma) / gamma0           # eq. (16)
    assert cert.V_r == pytest.approx(V_r, rel=1e-12)
    assert cert.e_s_ball == pytest.approx(np.sqrt(2 * V_r / Q_min),
                                          rel=1e-12)
    assert cert.holds and cert.signal_bounds_hold
    assert cert.max_ratio <= 1.0 and cert.margin >= 0.0
    assert np.all(cert.V <= cert.V_envelope * (1 + 1e-6))
    assert np.all(cert.e_norm <= cert.e_envelope * (1 + 1e-6))
    assert np.all(cert.e_dot_norm <= cert.e_dot_envelope * (1 + 1e-6))
    # ‖e_s‖ ≤ sqrt(2 V / Q_min); Lemma 1 with γ_s between the smallest and
    # the largest e_s envelope of the run sandwiches the propagated one.
    np.testing.assert_allclose(cert.e_s_envelope,
                               np.sqrt(2 * cert.V_envelope / Q_min),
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
    gamma0, gamma, Q_min = _check_constants(cert, params, log, two_link[0])
    assert cert.V_r == pytest.approx(gamma / gamma0, rel=1e-12)
    # The envelope is the integral of (15) with ξ = α e^(−β t), γ₀ ≠ β.
    t = log.t - log.t[0]
    alpha, beta = params.xi_alpha, params.xi_beta
    expected = (np.exp(-gamma0 * t) * cert.V[0]
                + 2 * alpha * (np.exp(-beta * t) - np.exp(-gamma0 * t))
                / (gamma0 - beta)
                + gamma / gamma0 * (1 - np.exp(-gamma0 * t)))
    np.testing.assert_allclose(cert.V_envelope, expected, rtol=1e-9)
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
    cert = certify_run(dataclasses.replace(log, q=q), *two_link, params)
    assert not cert.holds
    assert cert.max_ratio > 1.0
    assert cert.margin < 0.0
    assert cert.max_ratio_time == pytest.approx(1.5, abs=2 * LOG_PERIOD)

    # A 5 rad glitch on [1, 2) s: V leaves the ball and comes back.
    q = log.q.copy()
    q[(log.t >= 1.0) & (log.t < 2.0), 0] += 5.0
    cert = certify_run(dataclasses.replace(log, q=q), *two_link, params)
    assert not cert.holds and not cert.signal_bounds_hold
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
    assert changed.max_ratio == pytest.approx(1.0 + excess, rel=1e-9)
    assert changed.max_ratio_time == log.t[k]


def test_the_robust_term_off_breaks_the_certificate(setup, two_link):
    # RDAC without T^r (the rdac_nominal baseline, adaptation still running)
    # is not the law of Theorem 1: â drifts up and V leaves the envelope.
    params = RdacParams()
    log = _run(setup, two_link, params, kind="rdac_nominal")
    cert = certify_run(log, *two_link, params)
    assert not cert.holds and cert.max_ratio > 2.0


def test_given_bounds_that_do_not_cover_the_run(boundary_layer, two_link):
    params, log, cert = boundary_layer
    half = certify_run(log, *two_link, params,
                       bounds=(cert.a / 2, cert.b / 2))
    assert half.bound_ratio == pytest.approx(2.0, rel=1e-9)
    np.testing.assert_array_equal(half.a, cert.a / 2)


def test_plot_certificate_writes_a_png(boundary_layer, tmp_path):
    path = plot_certificate(boundary_layer[2], tmp_path / "cert.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------------------
# The design aid
# ---------------------------------------------------------------------------
def test_predict_guarantee_by_hand():
    params = RdacParams(mu=5.0, k_a=[3.0, 4.0], lambda_r=2.0, lambda_u=4.0,
                        omega_r=1.0, omega_u=2.0, p=1, xi_alpha=0.2)
    a, b = [1.0, 2.0, 0.0], [3.0, 0.0]
    g = predict_guarantee(params, a, b, inertia_bounds=(0.2, 1.5))
    # Q_max = max(1.5, 1/2) = 1.5, Q_min = min(0.2, 1/4) = 0.2,
    # γ₀ = min(2·3, 1, 2)/1.5, γ = ½·1·5 + ½·2·9 = 11.5, V_r = (0.4 + γ)/γ₀.
    assert (g.Q_max, g.Q_min) == (1.5, 0.2)
    assert g.gamma0 == pytest.approx(1 / 1.5)
    assert g.gamma == pytest.approx(11.5)
    assert g.V_r == pytest.approx(11.9 * 1.5)
    assert g.e_s_ball == pytest.approx(np.sqrt(2 * 11.9 * 1.5 / 0.2))
    assert g.e_ball == pytest.approx(g.e_s_ball / 5.0)
    assert g.e_dot_ball == pytest.approx(2 * g.e_s_ball)
    assert g.decay_time == pytest.approx(1.5)
    # β > 0: ξ → 0 and V_r = γ/γ₀; small λ: 1/λ sets Q_max.
    g = predict_guarantee(dataclasses.replace(params, xi_beta=0.3), a, b,
                          (0.2, 1.5))
    assert g.V_r == pytest.approx(11.5 * 1.5)
    g = predict_guarantee(dataclasses.replace(params, lambda_r=0.1), a, b,
                          (0.2, 1.5))
    assert g.Q_max == pytest.approx(10.0)
    assert g.gamma0 == pytest.approx(0.1)


def test_predict_guarantee_rejects_bad_input():
    params = RdacParams()
    with pytest.raises(ValueError, match="p \\+ 1"):
        predict_guarantee(params, [1, 0, 0], [1, 0], (0.1, 1.0))
    with pytest.raises(ValueError, match=">= 0"):
        predict_guarantee(params, [-1, 0, 0], [1, 0, 0], (0.1, 1.0))
    with pytest.raises(ValueError, match="σ_min"):
        predict_guarantee(params, [1, 0, 0], [1, 0, 0], (1.0, 0.1))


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
