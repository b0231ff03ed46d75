"""The sampled law's remedies (the dead zone of the adaptation, the default,
and the sampling-aware boundary layer), and the design rules before a run
(check_sampling, check_stiffness), on two unseen arms: a three-link arm
with a light last link and a four-link arm whose true mass distribution
differs from its model's (tests/light_arm.py)."""

import dataclasses
import math
import time

import numpy as np
import pytest

from rsdac_drake import (RdacParams, RobustAdaptiveController,
                         SinusoidalTrajectory, UnstructuredUncertainty,
                         check_sampling, check_stiffness, load_plant,
                         simulate_closed_loop)
from rsdac_drake.study.demo import two_link_setup
from rsdac_drake.control.law import (DEFAULT_SAMPLING_REMEDY, SAMPLING_REMEDIES,
                             chatter_dead_zone, chatter_loop_gain,
                             chatter_scale, dead_zone_drive, robust_term,
                             sampled_loop_gain, sampled_robust_torque,
                             sampling_boundary_layer, sampling_remedy_mode)

from light_arm import (LIGHT_ARM_TRAJECTORY, STUDY_PARAMS,
                       study_initial_error, study_uncertainty,
                       write_four_link_arm, write_light_arm)

# The gains with which the paper's sampled law runs away (docs/sampled.md).
PARAMS = STUDY_PARAMS
TRAJECTORY = LIGHT_ARM_TRAJECTORY
INITIAL_ERROR = study_initial_error(3)


def _uncertainty():
    return study_uncertainty(3)


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    nominal_url, true_url = write_light_arm(tmp_path_factory.mktemp("arm3"))
    return load_plant(nominal_url), true_url, load_plant(true_url)


def _run(arm, duration, h, remedy):
    nominal, true_url, _ = arm
    controller = RobustAdaptiveController(nominal, PARAMS, sample_period=h,
                                          sampling_remedy=remedy)
    return simulate_closed_loop(
        true_url, controller, TRAJECTORY, duration=duration,
        uncertainty=_uncertainty(), initial_error=INITIAL_ERROR,
        log_period=4e-3, error_cap=3.0)


# ---------------------------------------------------------------------------
# The law's pieces, against independent computations
# ---------------------------------------------------------------------------
def _one_joint_samples(m, h, k_a, phi, xi, e0, steps=60):
    """The sampled loop of one joint with a held torque and no
    uncertainty, integrated exactly over each period (ė_s = T/m)."""
    e = [e0]
    for _ in range(steps):
        tau = -k_a * e[-1] + robust_term(phi, np.array([e[-1]]),
                                         abs(e[-1]), xi)[0]
        e.append(e[-1] + h * tau / m)
    return np.array(e)


@pytest.mark.parametrize("m,k_a", [(0.07, 30.0), (0.02, 5.0), (0.5, 100.0)])
def test_boundary_layer_stops_the_one_joint_loop_alternating(m, k_a):
    # docs/sampled.md: with ξ from sampling_boundary_layer, the sampled
    # one-joint loop decays without changing sign (discrete gain ≤ 1), from
    # inside and outside the layer; with the paper's ξ it alternates.
    h, phi, xi = 1e-3, 20.0, 0.05
    assert h * k_a <= m / 2
    layer = float(sampling_boundary_layer(xi, phi, 0.0, h, k_a, m))
    assert layer > xi
    for e0 in (1e-4, 0.1, 3.0):
        e = _one_joint_samples(m, h, k_a, phi, layer, e0)
        # (At the layer's edge the gain is 1: e_s reaches 0 in one step.)
        assert np.all(e >= 0.0) and np.all(np.diff(e) <= 0.0)
        assert e[-1] < 1e-3 * e0
        paper = _one_joint_samples(m, h, k_a, phi, xi, e0)
        assert np.any(paper < 0.0)
    # At the layer's edge the linear gain is exactly ρ = 1.
    assert h * (k_a + phi ** 2 / layer) / m == pytest.approx(1.0)


def test_boundary_layer_with_a_large_pd_share_and_a_delay():
    h, m, phi, xi = 1e-3, 0.05, 20.0, 0.05
    # h k_a > m/2: the robust part gets ρ/2 of the budget.
    k_a = 40.0
    layer = float(sampling_boundary_layer(xi, phi, 0.0, h, k_a, m))
    assert h * phi ** 2 / (layer * m) == pytest.approx(0.5)
    # A one-sample delay: e_{k+1} = e_k − g e_{k−1} is stable for g < 1;
    # ρ = ½ keeps it there.
    assert sampled_loop_gain(True) == 0.5 and sampled_loop_gain(False) == 1.0
    layer = float(sampling_boundary_layer(xi, phi, 0.0, h, 5.0, m, 0.5))
    g = h * (5.0 + phi ** 2 / layer) / m
    assert g == pytest.approx(0.5)
    assert np.max(np.abs(np.roots([1.0, -1.0, g]))) < 1.0
    # Small h: no raise at all, the paper's ξ.
    assert float(sampling_boundary_layer(xi, phi, 0.0, 1e-6, k_a, m)) == xi


def test_sampled_robust_torque_per_inertia_direction():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(3, 3))
    M0 = A @ A.T + np.diag([0.02, 0.5, 2.0])
    e_s = rng.normal(size=3) * 0.05
    norm = float(np.linalg.norm(e_s))
    h, k_a, xi, phi_r, phi_u = 1e-3, 20.0, 0.1, 12.0, 7.0
    T = sampled_robust_torque(phi_r, phi_u, e_s, norm, xi, h, k_a, M0)
    # Independent: loop over the eigenvectors one by one.
    m, V = np.linalg.eigh(M0)
    expected = np.zeros(3)
    for i in range(3):
        layer = max(xi, h * (phi_r ** 2 + phi_u ** 2)
                    / max(m[i] - h * k_a, m[i] / 2))
        g = (phi_r ** 2 / (norm * phi_r + layer)
             + phi_u ** 2 / (norm * phi_u + layer))
        expected -= g * (V[:, i] @ e_s) * V[:, i]
    np.testing.assert_allclose(T, expected, rtol=1e-12, atol=1e-14)
    # Never larger than the paper's term: |T^r| ≤ φ̂_r + φ̂_u still.
    paper = robust_term(phi_r, e_s, norm, xi) + robust_term(phi_u, e_s,
                                                            norm, xi)
    assert np.linalg.norm(T) <= np.linalg.norm(paper) * (1 + 1e-12)
    assert np.linalg.norm(T) <= phi_r + phi_u
    # The dead zone's safety net: only the directions where the PD part
    # alone overshoots (h k_a > g* m_i) get the wider layer.
    k_a_net = 1.2 * m[1] / h  # above m_0 and m_1, below m_2
    assert h * k_a_net < m[2]
    T = sampled_robust_torque(phi_r, phi_u, e_s, norm, xi, h, k_a_net, M0,
                              pd_gain_threshold=1.0)
    expected = np.zeros(3)
    for i in range(3):
        layer = xi
        if h * k_a_net > m[i]:
            layer = max(xi, h * (phi_r ** 2 + phi_u ** 2)
                        / max(m[i] - h * k_a_net, m[i] / 2))
        g = (phi_r ** 2 / (norm * phi_r + layer)
             + phi_u ** 2 / (norm * phi_u + layer))
        expected -= g * (V[:, i] @ e_s) * V[:, i]
    np.testing.assert_allclose(T, expected, rtol=1e-12, atol=1e-14)
    # ξ = 0 (the signum law) in the directions left alone: still finite,
    # and 0 at e_s = 0.
    T = sampled_robust_torque(phi_r, phi_u, np.zeros(3), 0.0, 0.0, h,
                              k_a_net, M0, pd_gain_threshold=1.0)
    assert np.array_equal(T, np.zeros(3))
    # Where no direction is raised it is eq. (9), bit for bit.
    heavy = M0 + 10.0 * np.eye(3)
    T = sampled_robust_torque(phi_r, phi_u, e_s, norm, 10.0, h, k_a, heavy)
    assert np.array_equal(T, robust_term(phi_r, e_s, norm, 10.0)
                          + robust_term(phi_u, e_s, norm, 10.0))


def test_chatter_dead_zone_against_a_hand_computation():
    # δ = max(0, κ ‖e_s,k − e_s,k−1‖ − L* Φ̂ / Σ R_j²/ω_j), term by term.
    e_s = np.array([0.03, -0.02, 0.01])
    previous = np.array([-0.025, 0.02, 0.0])
    R = np.array([1.0, 0.1, 0.01, 1.0, 0.1, 0.01])
    omega = np.array([0.01] * 3 + [0.02] * 3)
    phi_r, phi_u = 4.0, 3.0
    jump = math.sqrt(0.055 ** 2 + 0.04 ** 2 + 0.01 ** 2)
    spread = 1.0101 / 0.01 + 1.0101 / 0.02
    for delay, kappa, cap in ((False, 0.5, 0.25), (True, 1.0, 0.0)):
        assert chatter_scale(delay) == kappa
        assert chatter_loop_gain(delay) == cap
        expected = max(0.0, kappa * jump - cap * 7.0 / spread)
        assert chatter_dead_zone(e_s, previous, phi_r, phi_u, R, omega,
                                 delay) == pytest.approx(expected, rel=1e-12)
    # Large bounds leave room for the chattering: no dead zone.
    assert chatter_dead_zone(e_s, previous, 400.0, 300.0, R, omega) == 0.0
    # A smooth e_s (no jump) passes untouched.
    assert chatter_dead_zone(e_s, e_s, phi_r, phi_u, R, omega) == 0.0
    assert dead_zone_drive(0.05, 0.02) == pytest.approx(0.03)
    assert dead_zone_drive(0.05, 0.08) == 0.0


def test_chatter_dead_zone_vanishes_as_h_goes_to_0():
    # A smooth e_s(t) sampled at h changes by about h ‖ė_s‖ per sample, so
    # δ_k ≤ κ h max ‖ė_s‖ → 0 (first order), the law → the paper's.
    def e_s(t):
        return np.array([0.05 * math.sin(3.0 * t), 0.02 * math.cos(5.0 * t)])
    R, omega = np.ones(4), np.full(4, 0.005)
    worst = []
    for h in (4e-3, 2e-3, 1e-3, 5e-4):
        worst.append(max(chatter_dead_zone(e_s(t), e_s(t - h), 1e-3, 1e-3,
                                           R, omega)
                         for t in np.arange(h, 2.0, h)))
        assert worst[-1] <= 0.5 * h * math.hypot(0.15, 0.1) * (1 + 1e-9)
    assert np.all(np.diff(np.log2(worst)) < -0.9), worst


def _one_joint_adaptive(dead_zone, m, omega, h=1e-3, k_a=30.0, lam=10.0,
                        xi=1e-3, duration=30.0):
    """One joint, the paper's sampled law with one bound φ̂ (R = [1]) and an
    uncertainty d(t) = 5 + 2 sin t, plant and law written out here:
    s_{k+1} = s_k + (h/m)(d_k − T_k), φ̂ by the exact discretization of
    dφ̂/dt = λ (r − ω φ̂), r = |s_k| or its dead-zoned value."""
    s = s_previous = 0.05
    phi = 1.0
    decay = math.exp(-lam * omega * h)
    times, bounds, errors = [], [], []
    for k in range(int(round(duration / h))):
        t = k * h
        torque = k_a * s + phi * phi * s / (abs(s) * phi + xi)
        drive = abs(s)
        if dead_zone and drive > 0.0:
            drive = dead_zone_drive(drive, chatter_dead_zone(
                np.array([s]), np.array([s_previous]), phi, 0.0,
                np.array([1.0]), np.array([omega])))
        phi = decay * phi + (1.0 - decay) * drive / omega
        s_previous, s = s, s + h / m * (5.0 + 2.0 * math.sin(t) - torque)
        times.append(t), bounds.append(phi), errors.append(s)
    return np.array(times), np.array(bounds), np.array(errors)


def test_dead_zone_breaks_the_one_joint_chattering_loop():
    # docs/sampled.md: a sampled relay of size φ̂ keeps a cycle of about
    # h φ̂ / (2m) in s; at the σ-leakage level φ̂ ≈ |s| / ω it feeds itself
    # with the loop gain L = h / (2 m ω). L = 2: the paper's bound runs
    # away; the dead zone's settles.
    t, paper, _ = _one_joint_adaptive(False, m=0.05, omega=0.005)
    _, remedied, s = _one_joint_adaptive(True, m=0.05, omega=0.005)
    first, last = t < 10.0, t >= 20.0
    assert paper[last].max() > 3.0 * paper[first].max()
    assert remedied[last].max() < 1.2 * remedied[first].max()
    assert np.sqrt(np.mean(s[t >= 5.0] ** 2)) < 0.1
    # L = 0.5: nothing to remove beyond what the leakage absorbs (L* Φ̂/S
    # covers it): the dead zone leaves the paper's law as it is.
    _, paper, s_paper = _one_joint_adaptive(False, m=0.05, omega=0.02)
    _, remedied, s = _one_joint_adaptive(True, m=0.05, omega=0.02)
    np.testing.assert_allclose(remedied, paper, rtol=1e-3)


def test_remedy_flag_values(arm):
    nominal = arm[0]
    assert DEFAULT_SAMPLING_REMEDY == "dead_zone"
    assert set(SAMPLING_REMEDIES) == {"dead_zone", "boundary_layer"}
    assert sampling_remedy_mode(True) == "dead_zone"
    assert sampling_remedy_mode(False) is None
    for value, mode in ((True, "dead_zone"), ("dead_zone", "dead_zone"),
                        ("boundary_layer", "boundary_layer"), (False, None)):
        controller = RobustAdaptiveController(nominal, PARAMS,
                                              sample_period=1e-3,
                                              sampling_remedy=value)
        assert controller.sampling_remedy_mode == mode
        assert controller.sampling_remedy == (mode is not None)
    for bad in ("deadzone", None, 1, "True"):
        with pytest.raises(ValueError, match="sampling_remedy must be"):
            RobustAdaptiveController(nominal, PARAMS, sample_period=1e-3,
                                     sampling_remedy=bad)
        with pytest.raises(ValueError, match="sampling_remedy must be"):
            check_sampling(nominal, PARAMS, 1e-3, TRAJECTORY,
                           sampling_remedy=bad)


def test_scenario_key_sampling_remedy(tmp_path):
    from rsdac_drake.study.scenarios import ScenarioError, load_scenario
    path = _scenario_yaml(tmp_path, "[{kind: rdac, name: a, sample_period: "
                          "0.001, sampling_remedy: boundary_layer}, "
                          "{kind: rdac, name: b, sample_period: 0.001}, "
                          "{kind: rdac, name: c, sample_period: 0.001, "
                          "sampling_remedy: false}]")
    scenario = load_scenario(path)
    remedies = [c.sampling_remedy for c in scenario.controllers]
    assert remedies == ["boundary_layer", True, False]
    # A run's dump (results/scenario.yaml) reads back the same.
    from pydrake.common.yaml import yaml_dump_typed
    again = tmp_path / "again.yaml"
    again.write_text(yaml_dump_typed(scenario))
    assert [c.sampling_remedy for c in load_scenario(again).controllers] \
        == remedies
    bad = _scenario_yaml(tmp_path / "bad", "[{kind: rdac, sample_period: "
                         "0.001, sampling_remedy: dead-zone}]")
    with pytest.raises(ScenarioError,
                       match=r"controllers\[0\]\.sampling_remedy.*dead_zone"):
        load_scenario(bad)


def test_remedy_flag_and_continuous_law(arm):
    nominal = arm[0]
    assert RobustAdaptiveController(nominal, PARAMS,
                                    sample_period=1e-3).sampling_remedy
    assert not RobustAdaptiveController(nominal, PARAMS, sample_period=1e-3,
                                        sampling_remedy=False).sampling_remedy
    # The continuous law never uses it, whatever the flag says.
    assert not RobustAdaptiveController(nominal, PARAMS).sampling_remedy


# ---------------------------------------------------------------------------
# Closed loop on the light arm at 1 kHz
# ---------------------------------------------------------------------------
def test_remedy_keeps_the_light_arm_bounded_for_60_s_at_1_khz(arm):
    # The bound stated in docs/sampled.md: ‖e‖ ≤ 0.06 rad after 5 s (the
    # run keeps about 0.042), and the bounds [â, b̂] settle: their largest
    # value over the last 20 s is within 0.5 of that over the first 20 s
    # (9.09 and 9.11). The default remedy, the dead zone.
    start = time.process_time()
    log = _run(arm, 60.0, 1e-3, True)
    cpu = time.process_time() - start
    assert not log.diverged
    assert log.num_steps <= 3 * 60_000
    late = log.t >= 5.0
    assert np.max(np.linalg.norm(log.e[late], axis=1)) < 0.06
    gains = log.diagnostics["adaptive_state"]
    first = np.max(gains[log.t <= 20.0])
    last = np.max(gains[log.t >= 40.0])
    assert last <= first + 0.5, (first, last)
    assert np.all(np.isfinite(gains))
    # The paper's torque (the dead zone changes only the adaptation): it
    # still chatters, but its bounds stay an order below the run-away's.
    assert np.max(gains) < 12.0
    print(f"60 s at 1 kHz: {cpu:.1f} s of CPU, max gain {first:.2f} then "
          f"{last:.2f}")


def test_papers_law_runs_away_on_the_light_arm_at_1_khz(arm):
    # The same loop with the paper's law as is: its chattering feeds the
    # bounds until the run leaves the 3 rad cap (after about 16 s), with
    # the bounds an order of magnitude above the remedied loop's.
    log = _run(arm, 25.0, 1e-3, False)
    assert log.diverged
    assert log.t[-1] < 25.0
    assert np.max(log.diagnostics["adaptive_state"]) > 50.0


FOUR_LINK_TRAJECTORY = SinusoidalTrajectory(
    q0=[0.3, 0.2, -0.4, 0.3], amplitude=[0.4, 0.5, 0.6, 0.7],
    frequency=[0.15, 0.25, 0.35, 0.5])


@pytest.fixture(scope="module")
def four_link(tmp_path_factory):
    nominal_url, true_url = write_four_link_arm(
        tmp_path_factory.mktemp("arm4"))
    return load_plant(nominal_url), true_url, load_plant(true_url)


def _run_four_link(four_link, duration, remedy):
    nominal, true_url, _ = four_link
    controller = RobustAdaptiveController(nominal, PARAMS, sample_period=1e-3,
                                          sampling_remedy=remedy)
    return simulate_closed_loop(
        true_url, controller, FOUR_LINK_TRAJECTORY, duration=duration,
        uncertainty=UnstructuredUncertainty(4, viscous=0.3, coulomb=0.5),
        initial_error=[0.05, -0.05, 0.05, -0.05], log_period=4e-3,
        error_cap=3.0)


def test_remedy_on_a_second_unseen_arm_at_1_khz(four_link):
    # Four links, the true arm 1.2 to 2 times heavier link by link (the
    # distal ones most), the same gains: here the PD part alone has the
    # discrete gain h k_a / λ_min(M₀) ≈ 1.4 in the lightest direction, so
    # the dead zone's safety net (the boundary layer there) is engaged.
    # The bound stated in docs/sampled.md: ‖e‖ ≤ 0.08 rad after 5 s (the
    # run keeps about 0.056), the largest bound over the last 10 s within
    # 2 of that over the first 10 s (9.3, then 10.7).
    log = _run_four_link(four_link, 30.0, True)
    assert not log.diverged
    late = log.t >= 5.0
    assert np.max(np.linalg.norm(log.e[late], axis=1)) < 0.08
    gains = log.diagnostics["adaptive_state"]
    first = np.max(gains[log.t <= 10.0])
    last = np.max(gains[log.t >= 20.0])
    assert last <= first + 2.0, (first, last)
    # The paper's law leaves the error cap within two seconds.
    paper = _run_four_link(four_link, 5.0, False)
    assert paper.diverged and paper.t[-1] < 3.0
    nominal, _, true = four_link
    check = check_sampling(nominal, PARAMS, 1e-3, FOUR_LINK_TRAJECTORY,
                           duration=30.0, true_plant=true)
    assert check.stable and check.pd_gain > 1.0, check.summary()
    assert not check_sampling(nominal, PARAMS, 1e-3, FOUR_LINK_TRAJECTORY,
                              duration=30.0, true_plant=true,
                              sampling_remedy=False).stable


# ---------------------------------------------------------------------------
# check_sampling and check_stiffness
# ---------------------------------------------------------------------------
def test_check_sampling_on_the_light_arm(arm):
    nominal, _, true = arm
    for kwargs in ({}, {"true_plant": true, "uncertainty": _uncertainty()}):
        def check(h, remedy):
            return check_sampling(nominal, PARAMS, h, TRAJECTORY,
                                  sampling_remedy=remedy, duration=20.0,
                                  **kwargs)
        for remedy in (True, False):
            fast, slow = check(5e-4, remedy), check(4e-3, remedy)
            assert fast.stable and fast.margin > 1.0, fast.summary()
            assert not slow.stable and slow.margin < 1.0, slow.summary()
            assert slow.warning and "Remedy" in slow.warning
            assert fast.max_sample_period < 4e-3
        # What the simulations show at 1 kHz: bounded with the remedy, a
        # run-away with the paper's law (whose warning names the remedy).
        assert check(1e-3, True).stable
        paper = check(1e-3, False)
        assert not paper.stable and paper.chatters
        assert "sampling_remedy=True" in paper.warning
        assert paper.max_sample_period < 1e-3 < check(
            1e-3, True).max_sample_period


def test_check_sampling_gains_against_an_independent_computation(arm):
    nominal = arm[0]
    h = 1e-3
    result = check_sampling(nominal, PARAMS, h, TRAJECTORY, duration=20.0,
                            num_points=101, uncertainty_bound=10.0,
                            sampling_remedy=False)
    # λ_min(M₀) along the same samples, by Drake's mass matrix directly.
    context = nominal.CreateDefaultContext()
    m = []
    for t in np.linspace(0.0, 20.0, 101):
        nominal.SetPositions(context, TRAJECTORY.eval(t)[0])
        m.append(np.linalg.eigvalsh(nominal.CalcMassMatrix(context))[0])
    assert result.inertia_min == pytest.approx(min(m), rel=1e-12)
    assert result.phi_hat == pytest.approx((5.0, 5.0))
    assert result.adaptation_loop_gain == pytest.approx(
        h * (1 / 0.01 + 1 / 0.01) / (2 * min(m)), rel=1e-12)
    assert result.paper_gain == pytest.approx(
        h * (30.0 + 50.0 / 0.05) / min(m), rel=1e-12)
    # The largest passing period is where the deciding gain hits 1.
    edge = check_sampling(nominal, PARAMS, result.max_sample_period,
                          TRAJECTORY, duration=20.0, num_points=101,
                          uncertainty_bound=10.0, sampling_remedy=False)
    assert edge.adaptation_loop_gain == pytest.approx(1.0, rel=1e-6)


def test_check_stiffness(arm, tmp_path):
    # The light arm without rotor inertia: λ_min(M₀) = 0.014 kg m², the
    # continuous law takes 2,500 steps per simulated second over 10 s
    # (docs/warnings.md); the demo 1,060. Only the first is flagged.
    nominal_url, true_url = write_light_arm(tmp_path, rotor_inertia=0.0)
    stiff = check_stiffness(load_plant(nominal_url), PARAMS, TRAJECTORY,
                            duration=10.0, true_plant=load_plant(true_url),
                            uncertainty=_uncertainty())
    assert stiff.stiff and "sample_period" in stiff.warning
    assert stiff.inertia_min < 0.02
    setup = two_link_setup()
    demo = check_stiffness(load_plant(setup.robot.nominal_url), RdacParams(),
                           setup.trajectory, duration=10.0,
                           true_plant=load_plant(setup.robot.true_url),
                           uncertainty=setup.make_uncertainty())
    assert not demo.stiff and demo.warning is None
    assert demo.stiffness < stiff.stiffness / 2
    # The stiffness is check_sampling's paper gain without h.
    same = check_sampling(load_plant(setup.robot.nominal_url), RdacParams(),
                          1e-3, setup.trajectory, duration=10.0,
                          uncertainty_bound=demo.uncertainty_bound,
                          sampling_remedy=False)
    assert same.inertia_min == demo.inertia_min
    assert same.paper_gain == pytest.approx(1e-3 * demo.stiffness,
                                            rel=1e-12)
    # The signum law (α = 0) is infinitely stiff.
    signum = check_stiffness(load_plant(setup.robot.nominal_url),
                             RdacParams(xi_alpha=0.0), setup.trajectory,
                             duration=2.0)
    assert signum.stiff and np.isinf(signum.stiffness)


@pytest.mark.parametrize("bad", [0.0, -1e-3, float("nan"), True, "1ms"])
def test_check_sampling_bad_period(arm, bad):
    with pytest.raises(ValueError, match="sample_period"):
        check_sampling(arm[0], PARAMS, bad, TRAJECTORY)


def test_check_sampling_bad_inputs(arm):
    nominal = arm[0]
    with pytest.raises(ValueError, match="params"):
        check_sampling(nominal, {"mu": 4}, 1e-3, TRAJECTORY)
    with pytest.raises(ValueError, match="joints"):
        check_sampling(nominal, PARAMS, 1e-3, SinusoidalTrajectory(
            q0=[0, 0], amplitude=[1, 1], frequency=[1, 1]))
    with pytest.raises(ValueError, match="uncertainty_bound"):
        check_sampling(nominal, PARAMS, 1e-3, TRAJECTORY,
                       uncertainty_bound=-1.0)
    with pytest.raises(ValueError, match="duration"):
        check_stiffness(nominal, PARAMS, TRAJECTORY, duration=0.0)


# ---------------------------------------------------------------------------
# The scenario runner and the CLI print the warnings before the run
# ---------------------------------------------------------------------------
def _scenario_yaml(folder, controllers):
    nominal_url, true_url = write_light_arm(folder, rotor_inertia=0.0)
    path = folder / "light_arm.yaml"
    path.write_text(f"""
description: "light three-link arm, no rotor inertia"
robot:
  nominal_model: {nominal_url}
  true_model: {true_url}
trajectory: !Sinusoids
  q0: [0.2, 0.4, -0.3]
  amplitude: [0.5, 0.6, 0.8]
  frequency: [0.2, 0.3, 0.45]
uncertainty:
  friction: {{viscous: [0.3], coulomb: [0.5]}}
gains: {{mu: 4.0, k_a: 30.0, lambda_r: 10.0, lambda_u: 10.0,
        omega_r: 0.01, omega_u: 0.01, xi_alpha: 0.05}}
controllers: {controllers}
duration: 0.02
settle_time: 0.0
""")
    return path


def test_design_warnings_of_a_scenario(tmp_path):
    from rsdac_drake.study.scenarios import design_warnings, load_scenario
    path = _scenario_yaml(tmp_path, "[{kind: rdac}, {kind: idc}, "
                          "{kind: rdac, name: rdac_1khz, sample_period: "
                          "0.001}, {kind: rdac, name: paper_1khz, "
                          "sample_period: 0.001, sampling_remedy: false}, "
                          "{kind: rdac, name: rdac_4ms, "
                          "sample_period: 0.004}]")
    scenario = load_scenario(path)
    messages = design_warnings(scenario)
    # Without rotor inertia λ_min(M₀) ≈ 0.017 kg m² over this short run:
    # the continuous law is stiff, and even with the boundary layer the PD
    # part alone is unstable at 4 ms; 1 ms passes (on the 1.6 times
    # heavier true arm), but not with the paper's law.
    labels = [m.split(":")[0] for m in messages]
    assert labels == ["rdac", "paper_1khz", "rdac_4ms"], messages
    assert "stiff" in messages[0] and "sample_period" in messages[0]
    assert "sampling_remedy=True" in messages[1]
    assert "h ≤" in messages[2]
    from rsdac_drake.study.scenarios import make_scenario_controller
    nominal = load_plant(scenario.robot.nominal_model)
    built = {c.label: make_scenario_controller(
        c, nominal, scenario.gains.to_params(), TRAJECTORY, np.zeros(3), 1.0)
        for c in scenario.controllers if c.kind == "rdac"}
    assert built["rdac_1khz"].sampling_remedy
    assert not built["paper_1khz"].sampling_remedy
    assert design_warnings(scenario, ["idc"]) == []
    got = []
    from rsdac_drake.study.scenarios import run_scenario
    run_scenario(scenario, ["idc", "rdac_4ms"], warn=got.append)
    assert [m.split(":")[0] for m in got] == ["rdac_4ms"]


def test_cli_prints_the_warning_before_the_run(tmp_path, capsys):
    from rsdac_drake.study import cli
    path = _scenario_yaml(tmp_path, "[{kind: rdac, name: rdac_4ms, "
                          "sample_period: 0.004}]")
    assert cli.main(["run", str(path), "--out", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    assert "rsdac-drake: warning: rdac_4ms:" in err
    assert "Remedy" in err


def test_check_stiffness_of_a_stiff_pd_part(tmp_path):
    # A user's arm with a 0.3 kg, 0.2 m last link (tests/user_arm.py):
    # k_a / λ_min(M₀) ≈ 1.5e4 1/s with the default gains; the continuous
    # law takes 23,700 steps per simulated second (docs/warnings.md), and
    # 1 kHz sampling is no remedy (h k_a / m ≈ 15).
    from user_arm import three_link_urdf
    nominal = load_plant(str(three_link_urdf(tmp_path)))
    result = check_stiffness(nominal, RdacParams(), TRAJECTORY,
                             duration=10.0)
    assert result.stiff and result.pd_rate > 1e4
    assert "lower k_a" in result.warning
    assert result.pd_rate == pytest.approx(20.0 / result.inertia_min)
    sampled = check_sampling(nominal, RdacParams(), 1e-3, TRAJECTORY,
                             duration=10.0)
    assert not sampled.stable and sampled.max_sample_period < 2e-4


# ---------------------------------------------------------------------------
# The shipped set-ups: the default keeps the paper's tracking where the
# paper's law is not running away (docs/sampled.md, "Choosing a remedy")
# ---------------------------------------------------------------------------
def test_default_remedy_keeps_the_tracking_of_shipped_set_ups():
    from rsdac_drake.study.demo import iiwa_params, iiwa_setup
    from rsdac_drake.analysis.metrics import rms_error
    from rsdac_drake.study.scenarios import (load_scenario, run_scenario,
                                       scenarios_path)
    # The demo set-ups at 1 kHz, 4 s, RMS over the second half (as
    # scripts/benchmark.py's closed-loop table): equal to 1 %.
    for setup, params in ((two_link_setup(), RdacParams()),
                          (iiwa_setup(), iiwa_params())):
        nominal = load_plant(setup.robot.nominal_url)
        rms = {}
        for remedy in (False, True):
            log = simulate_closed_loop(
                setup.robot.true_url,
                RobustAdaptiveController(nominal, params, sample_period=1e-3,
                                         sampling_remedy=remedy),
                setup.trajectory, duration=4.0,
                uncertainty=setup.make_uncertainty(),
                initial_error=setup.initial_error, log_period=1e-2)
            rms[remedy] = rms_error(log.t, log.e, 2.0)
        assert rms[True] == pytest.approx(rms[False], rel=0.01), rms
    # A shipped sampled scenario, as shipped: within 10 % (8.7 % measured).
    scenario = load_scenario(scenarios_path()
                             / "two_link_recipe_minimum_jerk.yaml")
    config = next(c for c in scenario.controllers if c.label == "rdac_1khz")
    runs = {}
    for remedy in (False, True):
        one = dataclasses.replace(scenario, controllers=[
            dataclasses.replace(config, sampling_remedy=remedy)])
        log = run_scenario(one, warn=lambda message: None)["rdac_1khz"]
        runs[remedy] = rms_error(log.t, log.e, scenario.settle_time)
    assert runs[True] <= 1.10 * runs[False], runs
