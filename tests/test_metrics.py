"""Metrics on synthetic signals whose answers are known in closed form: a
step, a ramp, a sinusoid (total variation 4 A f T over whole periods, RMS
A/√2), an exponential decay (settling time ln(e0/r)/λ)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from rsdac_drake.analysis.metrics import (DEFAULT_ERROR_CAP, METRIC_KEYS, all_metrics,
                                 diverged, final_error, max_error,
                                 peak_torque, peak_torque_ratio, rms_error,
                                 saturation_fraction, settling_time,
                                 torque_energy, torque_total_variation,
                                 torque_total_variation_rate,
                                 tracking_metrics)

DOC = Path(__file__).resolve().parent.parent / "docs" / "metrics.md"


# ---- settling_time ----------------------------------------------------------
@pytest.mark.parametrize("dt", [1e-3, 1e-2])
@pytest.mark.parametrize("e0, lam, r", [(1.0, 2.0, 0.01), (0.3, 7.0, 1e-3)])
def test_settling_time_of_an_exponential_decay(dt, e0, lam, r):
    t = np.arange(0.0, 5.0 + dt / 2, dt)
    # Two joints sharing the decay: ‖e‖ = e0 exp(-λ t).
    e = np.column_stack([0.6, 0.8]) * e0 * np.exp(-lam * t)[:, None]
    exact = math.log(e0 / r) / lam
    got = settling_time(t, e, r)
    assert exact <= got < exact + dt + 1e-12


def test_settling_time_step_and_re_entry():
    t = np.linspace(0.0, 4.0, 401)                      # dt = 0.01
    e = np.where(t < 2.0, 1.0, 0.0)
    assert settling_time(t, e, 0.5) == pytest.approx(2.0)
    # An excursion at t = 3 moves the settling time to after it.
    e2 = e.copy()
    e2[(t > 2.995) & (t < 3.105)] = 0.7
    assert settling_time(t, e2, 0.5) == pytest.approx(3.11)
    # Inside the ball from the start: t_0.
    assert settling_time(t, 0.1 * np.ones_like(t), 0.5) == 0.0
    assert settling_time(t + 1.0, 0.1 * np.ones_like(t), 0.5) == 1.0
    # Radius exactly reached counts as inside.
    assert settling_time(t, e * 0.5, 0.5) == 0.0


def test_settling_time_never():
    t = np.linspace(0.0, 1.0, 11)
    assert settling_time(t, np.ones(11), 0.5) is None
    e = np.zeros(11)
    e[-1] = 1.0                                          # leaves at the end
    assert settling_time(t, e, 0.5) is None
    e[-1] = np.nan
    assert settling_time(t, e, 0.5) is None


def test_settling_time_bad_inputs():
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match="radius"):
        settling_time(t, np.zeros(11), -1.0)
    with pytest.raises(ValueError, match="11"):
        settling_time(t, np.zeros(10), 0.1)
    with pytest.raises(ValueError, match="non-decreasing"):
        settling_time(t[::-1], np.zeros(11), 0.1)


# ---- errors over the run ----------------------------------------------------
def test_rms_and_max_error_of_a_sinusoid_over_the_whole_run():
    A, f, N = 0.2, 2.0, 1000                             # 2 periods, N steps
    t = np.linspace(0.0, 1.0, N + 1)
    e = np.column_stack([A * np.sin(2 * math.pi * f * t), np.zeros(N + 1)])
    # Σ_{k=0}^{N} sin²(2π f t_k) = N/2 (the grid covers whole periods).
    assert rms_error(t, e, 0.0) == pytest.approx(
        A * math.sqrt(N / 2 / (N + 1)), rel=1e-12)
    assert max_error(t, e, 0.0) == pytest.approx(A, rel=1e-12)
    assert final_error(e) == pytest.approx(0.0, abs=1e-15)


def test_final_error():
    assert final_error([[3.0, 4.0], [0.6, 0.8]]) == pytest.approx(1.0)
    assert final_error([1.0, -2.0]) == 2.0               # one joint


# ---- torque total variation -------------------------------------------------
@pytest.mark.parametrize("A, f, periods", [(1.0, 1.0, 1), (2.5, 3.0, 4),
                                           (0.3, 0.5, 2)])
def test_total_variation_of_a_sinusoid(A, f, periods):
    """TV of A sin(2π f t) over T = periods / f is 4 A f T; the grid holds
    every extremum (a multiple of 4 samples per period), so the sampled TV
    is exact."""
    T = periods / f
    t = np.linspace(0.0, T, 40 * periods + 1)
    tau = A * np.sin(2 * math.pi * f * t)
    assert torque_total_variation(tau) == pytest.approx(4 * A * f * T,
                                                        rel=1e-12)
    assert torque_total_variation_rate(t, tau) == pytest.approx(4 * A * f,
                                                                rel=1e-12)


def test_total_variation_ramp_step_and_joints_add():
    t = np.linspace(0.0, 2.0, 201)
    ramp = 3.0 * t                                      # monotone: 3 * 2
    step = np.where(t < 1.0, -1.0, 4.0)                 # one jump of 5
    tau = np.column_stack([ramp, step])
    assert torque_total_variation(ramp) == pytest.approx(6.0, rel=1e-12)
    assert torque_total_variation(step) == pytest.approx(5.0, rel=1e-12)
    assert torque_total_variation(tau) == pytest.approx(11.0, rel=1e-12)
    assert torque_total_variation_rate(t, tau) == pytest.approx(5.5,
                                                                rel=1e-12)
    assert torque_total_variation(np.ones((5, 3))) == 0.0


def test_total_variation_rate_needs_a_duration():
    with pytest.raises(ValueError, match="> 0 s"):
        torque_total_variation_rate([1.0], [[2.0]])


# ---- saturation -------------------------------------------------------------
def test_saturation_fraction_of_a_ramp():
    """T = t on [0, 10] with a limit of 7.5 is saturated a quarter of the
    time (within one sample)."""
    dt = 0.01
    t = np.arange(0.0, 10.0 + dt / 2, dt)
    tau = np.column_stack([t, np.zeros_like(t)])
    frac = saturation_fraction(t, tau, [7.5, 1.0])
    assert abs(frac - 0.25) <= dt / 10.0
    # Trapezoidal weights on the uniform grid, exactly.
    s = (t >= 7.5 - 1e-12).astype(float)
    assert frac == pytest.approx((s.sum() - 0.5 * (s[0] + s[-1]))
                                 / (len(t) - 1), rel=1e-12)
    # Either joint counts; joint 2 saturated throughout.
    tau[:, 1] = -1.0
    assert saturation_fraction(t, tau, [7.5, 1.0]) == pytest.approx(1.0)
    assert saturation_fraction(t, tau, [100.0, 2.0]) == 0.0


def test_saturation_fraction_is_time_weighted():
    # Saturated at t = 0, 1; free at t = 2, 10. Half the samples, but
    # ∫ s dt = 1 (on [0, 1]) + 0.5 (on [1, 2], s falls 1 → 0) of 10 s.
    t = np.array([0.0, 1.0, 2.0, 10.0])
    tau = np.array([[5.0], [-5.0], [4.9], [0.0]])
    assert saturation_fraction(t, tau, 5.0) == pytest.approx(1.5 / 10.0)
    assert saturation_fraction([0.0], [[5.0]], 5.0) == 1.0


def test_peak_torque_ratio():
    tau = np.array([[10.0, -3.0], [-40.0, 1.0], [5.0, 2.5]])
    assert peak_torque_ratio(tau, [200.0, 2.0]) == pytest.approx(1.5)
    assert peak_torque_ratio(tau, [50.0, 4.0]) == pytest.approx(0.8)
    assert peak_torque_ratio(tau, [20.0, 100.0]) == pytest.approx(2.0)
    assert peak_torque_ratio(tau, [np.inf, 5.0]) == pytest.approx(0.6)


@pytest.mark.parametrize("limits", [[1.0], [1.0, 0.0], [1.0, -1.0],
                                    [np.nan, 1.0]], ids=repr)
def test_bad_limits_raise(limits):
    tau = np.ones((3, 2))
    with pytest.raises(ValueError, match="limits"):
        peak_torque_ratio(tau, limits)
    with pytest.raises(ValueError, match="limits"):
        saturation_fraction([0.0, 1.0, 2.0], tau, limits)


# ---- diverged ---------------------------------------------------------------
def test_diverged():
    e = np.full((4, 2), 0.1)
    tau = np.ones((4, 2))
    assert not diverged(e, tau)
    assert not diverged(e, tau, cap=0.2)
    assert diverged(e, tau, cap=0.1)                    # ‖e‖ = 0.141 > 0.1
    assert diverged(e, np.array([[1.0, np.nan]]))
    assert diverged(e, tau, np.array([np.inf]))
    e_bad = e.copy()
    e_bad[2, 0] = np.nan
    assert diverged(e_bad)
    big = np.zeros((3, 1))
    big[1] = DEFAULT_ERROR_CAP * 1.01
    assert diverged(big)
    with pytest.raises(ValueError, match="cap"):
        diverged(e, cap=0.0)


# ---- all_metrics ------------------------------------------------------------
def _run():
    t = np.linspace(0.0, 3.0, 301)
    e = np.column_stack([0.5 * np.exp(-2.0 * t), 0.01 * np.sin(4 * t)])
    tau = np.column_stack([20.0 * np.sin(2 * math.pi * t), 5.0 + t])
    return t, e, tau


def test_all_metrics_keys_and_values():
    t, e, tau = _run()
    m = all_metrics(t, e, tau, settle_time=1.0, ball_radius=0.05,
                    effort_limits=[15.0, 100.0])
    assert tuple(m) == METRIC_KEYS
    assert m["rms_error"] == rms_error(t, e, 1.0)
    assert m["max_error"] == max_error(t, e, 1.0)
    assert m["rms_error_whole_run"] == rms_error(t, e, 0.0)
    assert m["max_error_whole_run"] == pytest.approx(math.hypot(0.5, 0.0))
    assert m["final_error"] == final_error(e)
    assert m["settling_time"] == settling_time(t, e, 0.05)
    # ‖e‖ ≤ 0.05 once 0.5 exp(-2t) ≤ ~0.05: ln(10)/2 = 1.15 s
    assert 1.1 < m["settling_time"] < 1.2
    assert m["peak_torque"] == peak_torque(tau)
    assert m["torque_energy"] == torque_energy(t, tau)
    # 3 whole periods of 20 sin(2πt) (TV 240) plus a ramp of 3
    assert m["torque_total_variation"] == pytest.approx(243.0, rel=1e-3)
    assert m["torque_total_variation_rate"] == pytest.approx(81.0, rel=1e-3)
    assert m["saturation_fraction"] == saturation_fraction(t, tau,
                                                           [15.0, 100.0])
    assert m["peak_torque_ratio"] == pytest.approx(20.0 / 15.0, rel=1e-3)
    assert m["diverged"] is False


def test_all_metrics_without_limits_and_diverged():
    t, e, tau = _run()
    m = all_metrics(t, e, tau, 1.0, 0.05)
    assert m["saturation_fraction"] is None
    assert m["peak_torque_ratio"] is None
    assert all_metrics(t, e, tau, 1.0, 0.05, error_cap=0.1)["diverged"]
    tau[-1, 0] = np.nan
    m = all_metrics(t, e, tau, 1.0, 0.05)
    assert m["diverged"] is True
    assert set(m) == set(METRIC_KEYS)


def test_all_metrics_agrees_with_tracking_metrics():
    class Log:
        pass
    log = Log()
    log.t, log.e, log.tau = _run()
    old = tracking_metrics(log, 1.0)
    new = all_metrics(log.t, log.e, log.tau, 1.0, 0.05)
    for key, value in old.items():
        assert new[key] == value


def test_all_metrics_checks_shapes():
    t, e, tau = _run()
    with pytest.raises(ValueError, match="tau has 300 samples"):
        all_metrics(t, e, tau[1:], 1.0, 0.05)


def test_docs_define_every_key():
    text = DOC.read_text()
    for key in METRIC_KEYS:
        assert re.search(rf"`{key}`", text), key


def test_settling_time_needs_a_stay_of_a_fifth_of_the_run():
    t = np.linspace(0.0, 10.0, 1001)                    # dt = 0.01
    # Outside until 9.95 s, then a chance dip: not settled.
    e = np.where(t < 9.95, 0.1, 0.005)
    assert settling_time(t, e, 0.01) is None
    assert settling_time(t, e, 0.01, min_stay=0.0) == pytest.approx(9.95)
    # In for exactly the last fifth (2 s): settled at 8 s; a sample less: not.
    e = np.where(t < 8.0 - 1e-9, 0.1, 0.005)
    assert settling_time(t, e, 0.01) == pytest.approx(8.0)
    e = np.where(t < 8.01 - 1e-9, 0.1, 0.005)
    assert settling_time(t, e, 0.01) is None
    assert settling_time(t, e, 0.01, min_stay=1.0) == pytest.approx(8.01)
    m = all_metrics(t, np.where(t < 9.95, 0.1, 0.005), np.zeros_like(t),
                    2.0, 0.01)
    assert m["settling_time"] is None
    with pytest.raises(ValueError, match="min_stay"):
        settling_time(t, e, 0.01, min_stay=-1.0)
