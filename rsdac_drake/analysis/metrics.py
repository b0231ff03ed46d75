"""Tracking metrics of a run, on sampled logs.

Definitions (t_s is the settling time, K samples t_k, ‖·‖ the Euclidean norm
over joints); docs/metrics.md has one line per metric with its unit:

- ``rms_error``: sqrt(mean_k ‖e(t_k)‖²) over t_k ≥ t_s (rad)
- ``max_error``: max_k ‖e(t_k)‖ over t_k ≥ t_s (rad)
- ``peak_torque``: max over all samples and joints of |T_i| (N m)
- ``torque_energy``: ∫ ‖T‖² dt over the whole run, trapezoidal (N² m² s)
- ``settling_time``: the first t_k from which ‖e‖ ≤ r up to the end, if
  that stay lasts at least a fifth of the run; else None, "never" (s)
- ``torque_total_variation``: Σ_k Σ_i |T_i(t_{k+1}) - T_i(t_k)| (N m), and
  its rate per second of the run (N m/s): chattering
- ``saturation_fraction``: the fraction of the run's time during which some
  |T_i| ≥ T̄_i (trapezoidal time weights)
- ``peak_torque_ratio``: max_i max_k |T_i| / T̄_i
- ``diverged``: a NaN or inf anywhere, or max_k ‖e‖ > a cap

:func:`all_metrics` computes all of them; :func:`tracking_metrics` the first
four for a :class:`~rsdac_drake.sim.closed_loop.ClosedLoopLog`.

Arrays are (K, n) (one row per sample) or (K,) for one joint; ``t`` is (K,)
and increasing.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

DEFAULT_ERROR_CAP = 3.0
"""‖e‖ (rad) above which :func:`diverged` calls a run diverged (the
scenario's ``error_cap`` default too): about half a turn away from the
desired trajectory, far beyond a poor tracking error (in the README's demo
table the worst controller stays within 0.3 rad after settling)."""


def _trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def _integral(y: np.ndarray, t: np.ndarray, hold_end: float | None) -> float:
    """∫ y dt from samples: the trapezoidal rule, or, with ``hold_end``, the
    exact integral of holds (y_k over [t_k, t_{k+1}), the last one up to
    ``hold_end``)."""
    if hold_end is None:
        return _trapezoid(y, t)
    return float(np.sum(y * np.diff(np.append(t, hold_end))))


def _check_hold_end(t: np.ndarray, hold_end, who: str):
    if hold_end is None:
        return None
    hold_end = float(hold_end)
    if not (math.isfinite(hold_end) and hold_end >= t[-1]):
        raise ValueError(f"{who}: hold_end must be finite and >= the last "
                         f"hold's start {t[-1]}; got {hold_end!r}")
    return hold_end


class TorqueSamples(NamedTuple):
    """The torque the metrics of a run are computed from: ``tau`` (K, n) at
    times ``t`` (K,). With ``hold_end`` None they are samples of a signal
    (integrals by the trapezoidal rule); with ``hold_end`` they are the
    holds of a sampled controller, each exactly once: ``tau[k]`` is applied
    over [t_k, t_{k+1}), the last one up to ``hold_end`` (integrals exact).
    """

    t: np.ndarray
    tau: np.ndarray
    hold_end: float | None = None


def rms_error(t, e, settle_time: float = 0.0) -> float:
    """sqrt(mean ‖e‖²) over samples with t ≥ settle_time."""
    norms = np.linalg.norm(np.asarray(e), axis=1)[np.asarray(t) >= settle_time]
    if norms.size == 0:
        raise ValueError(f"no samples at or after settle_time = {settle_time}")
    return float(np.sqrt(np.mean(norms ** 2)))


def max_error(t, e, settle_time: float = 0.0) -> float:
    """max ‖e‖ over samples with t ≥ settle_time."""
    norms = np.linalg.norm(np.asarray(e), axis=1)[np.asarray(t) >= settle_time]
    if norms.size == 0:
        raise ValueError(f"no samples at or after settle_time = {settle_time}")
    return float(norms.max())


def peak_torque(tau) -> float:
    """max |T_i| over all samples and joints."""
    return float(np.max(np.abs(tau)))


def torque_energy(t, tau, hold_end: float | None = None) -> float:
    """∫ ‖T‖² dt: the trapezoidal rule on the samples, or, with
    ``hold_end``, exact on holds (:class:`TorqueSamples`)."""
    t = np.asarray(t, dtype=float)
    hold_end = _check_hold_end(t, hold_end, "torque_energy")
    return _integral(np.sum(np.asarray(tau) ** 2, axis=1), t, hold_end)


def tracking_metrics(log, settle_time: float) -> dict:
    """The four metrics above for a :class:`~rsdac_drake.sim.closed_loop.
    ClosedLoopLog`."""
    return {
        "rms_error": rms_error(log.t, log.e, settle_time),
        "max_error": max_error(log.t, log.e, settle_time),
        "peak_torque": peak_torque(log.tau),
        "torque_energy": torque_energy(log.t, log.tau),
    }


# ---------------------------------------------------------------------------
# Input checks
# ---------------------------------------------------------------------------
def _times(t, who: str) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"{who}: t must be a non-empty flat array of sample "
                         f"times; got shape {t.shape}")
    if t.size > 1 and np.any(np.diff(t) < 0.0):
        raise ValueError(f"{who}: t must be non-decreasing")
    return t


def _samples(name: str, x, who: str, num_samples: int | None = None
             ) -> np.ndarray:
    """x as (K, n): a flat (K,) array is one joint."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x.reshape(-1, 1)
    if x.ndim != 2 or x.shape[0] == 0:
        raise ValueError(f"{who}: {name} must be (K, n) or (K,) with K >= 1 "
                         f"samples; got shape {x.shape}")
    if num_samples is not None and x.shape[0] != num_samples:
        raise ValueError(f"{who}: {name} has {x.shape[0]} samples, t has "
                         f"{num_samples}")
    return x


def _limits(limits, n: int, who: str, num_samples: int | None = None
            ) -> np.ndarray:
    """T̄ as (n,), or (K, n) for the limits in force at each of K samples
    (events such as a derating change them)."""
    array = np.asarray(limits, dtype=float)
    per_sample = (array.ndim == 2 and num_samples is not None
                  and array.shape == (num_samples, n))
    if not per_sample and (array.ndim > 1
                           or (array.ndim == 1 and array.size != n)):
        raise ValueError(f"{who}: limits must be a number, {n} values (one "
                         f"per joint) or ({num_samples}, {n}) (the limits in "
                         f"force at each sample); got shape {array.shape}")
    if np.any(np.isnan(array)) or np.any(array <= 0.0):
        raise ValueError(f"{who}: limits must be > 0 (+inf for no limit); "
                         f"got {limits!r}")
    return array if per_sample else np.broadcast_to(array, (n,))


def _norms(e) -> np.ndarray:
    return np.linalg.norm(e, axis=1)


# ---------------------------------------------------------------------------
# Error metrics
# ---------------------------------------------------------------------------
SETTLING_MIN_STAY_FRACTION = 0.2
"""By default a run has settled only if it then stays in the ball for at
least this fraction of its duration (the last fifth): a chance dip into the
ball near the end of a run that is not tracking is not settling."""


def settling_time(t, e, radius: float, min_stay: float | None = None
                  ) -> float | None:
    """The time the run entered the ball ‖e‖ ≤ radius for good, or None
    ("never").

    It is the first sample time t_k from which ‖e‖ ≤ radius at every sample
    up to the end, provided the run stays in that long: t_{K-1} - t_k ≥
    ``min_stay`` (default :data:`SETTLING_MIN_STAY_FRACTION` of the run's
    duration t_{K-1} - t_0). t_0 if the error is always inside (0 for a log
    that starts at 0); None if the last sample is outside or the final stay
    is shorter than ``min_stay``. A NaN counts as outside.

    Sample-based: the true entry into the ball lies in (t_{k-1}, t_k], so the
    answer is at most one sample period late.
    """
    who = "settling_time"
    t = _times(t, who)
    e = _samples("e", e, who, t.size)
    if not (math.isfinite(radius) and radius >= 0.0):
        raise ValueError(f"{who}: radius must be finite and >= 0; got "
                         f"{radius!r}")
    if min_stay is None:
        min_stay = SETTLING_MIN_STAY_FRACTION * float(t[-1] - t[0])
    if not (math.isfinite(min_stay) and min_stay >= 0.0):
        raise ValueError(f"{who}: min_stay must be finite and >= 0 (s); got "
                         f"{min_stay!r}")
    outside = ~(_norms(e) <= radius)
    if outside[-1]:
        return None
    last_outside = np.flatnonzero(outside)
    k = int(last_outside[-1]) + 1 if last_outside.size else 0
    if float(t[-1] - t[k]) < min_stay * (1.0 - 1e-12):
        return None
    return float(t[k])


def final_error(e) -> float:
    """‖e‖ at the last sample."""
    e = _samples("e", e, "final_error")
    return float(np.linalg.norm(e[-1]))


def diverged(e, *arrays, cap: float = DEFAULT_ERROR_CAP) -> bool:
    """True if ``e`` or any of ``arrays`` (torques, states, ...) holds a NaN
    or inf, or if max_k ‖e(t_k)‖ > cap."""
    if not (cap > 0.0):
        raise ValueError(f"diverged: cap must be > 0; got {cap!r}")
    e = _samples("e", e, "diverged")
    for x in (e,) + arrays:
        if not np.all(np.isfinite(np.asarray(x, dtype=float))):
            return True
    return bool(np.max(_norms(e)) > cap)


# ---------------------------------------------------------------------------
# Torque metrics
# ---------------------------------------------------------------------------
def torque_total_variation(tau) -> float:
    """Σ_k Σ_i |T_i(t_{k+1}) - T_i(t_k)| (N m): how much the torque moves,
    up and down; a chattering torque has a large one. Depends on the
    sampling: it sees only the changes between samples."""
    tau = _samples("tau", tau, "torque_total_variation")
    return float(np.sum(np.abs(np.diff(tau, axis=0))))


def torque_total_variation_rate(t, tau, hold_end: float | None = None
                                ) -> float:
    """:func:`torque_total_variation` divided by the duration t_K - t_0
    (N m/s), to compare runs of different lengths; with ``hold_end`` (holds,
    :class:`TorqueSamples`) the duration is ``hold_end`` - t_0."""
    who = "torque_total_variation_rate"
    t = _times(t, who)
    tau = _samples("tau", tau, who, t.size)
    hold_end = _check_hold_end(t, hold_end, who)
    duration = float((t[-1] if hold_end is None else hold_end) - t[0])
    if not duration > 0.0:
        raise ValueError(f"{who}: the run must last > 0 s; got t from "
                         f"{t[0]} to {t[-1]}")
    return torque_total_variation(tau) / duration


def saturation_fraction(t, tau, limits, hold_end: float | None = None
                        ) -> float:
    """The fraction of the run's time during which some joint is at or over
    its limit, |T_i| ≥ T̄_i (so a torque clipped to exactly T̄_i counts).
    ``limits`` is one number, one per joint (n,) or the limit in force at
    each sample (K, n).

    Time-weighted by the trapezoidal rule: the indicator s_k (1 if any joint
    is saturated at sample k) is integrated as ∫ s dt / (t_K - t_0), which
    on a uniform log is (s_0/2 + s_1 + ... + s_{K-2} + s_{K-1}/2) / (K - 1).
    A single sample gives s_0. With ``hold_end`` (holds,
    :class:`TorqueSamples`) the integral is exact: Σ s_k (t_{k+1} - t_k) /
    (hold_end - t_0).
    """
    who = "saturation_fraction"
    t = _times(t, who)
    tau = _samples("tau", tau, who, t.size)
    hold_end = _check_hold_end(t, hold_end, who)
    limit = _limits(limits, tau.shape[1], who, t.size)
    s = np.any(np.abs(tau) >= limit, axis=1).astype(float)
    duration = float((t[-1] if hold_end is None else hold_end) - t[0])
    if duration == 0.0:
        return float(s.mean())
    return _integral(s, t, hold_end) / duration


def peak_torque_ratio(tau, limits) -> float:
    """max over joints i and samples k of |T_i(t_k)| / T̄_i: 1 means a joint
    reached its limit, above 1 that the controller asked for more.
    ``limits`` as for :func:`saturation_fraction` ((K, n): the limit in
    force at each sample)."""
    tau = _samples("tau", tau, "peak_torque_ratio")
    limit = _limits(limits, tau.shape[1], "peak_torque_ratio", tau.shape[0])
    return float(np.max(np.abs(tau) / limit))


# ---------------------------------------------------------------------------
# Everything at once
# ---------------------------------------------------------------------------
METRIC_KEYS = (
    "rms_error", "max_error", "rms_error_whole_run", "max_error_whole_run",
    "final_error", "settling_time", "peak_torque", "torque_energy",
    "torque_total_variation", "torque_total_variation_rate",
    "saturation_fraction", "peak_torque_ratio", "diverged")
"""The keys of :func:`all_metrics`, in order (docs/metrics.md)."""


def all_metrics(t, e, tau, settle_time: float, ball_radius: float,
                effort_limits=None, error_cap: float = DEFAULT_ERROR_CAP,
                torque: TorqueSamples | None = None) -> dict:
    """Every metric of this module for one run (keys :data:`METRIC_KEYS`,
    defined in docs/metrics.md).

    Args:
        t: (K,) sample times (s).
        e: (K, n) tracking error e = q - q_d (rad).
        tau: (K, n) torque T (N m) at the times ``t``.
        settle_time: t_s, where ``rms_error`` and ``max_error`` start (s);
            a run that ended before it gets None for both ("n/a").
        ball_radius: r of ``settling_time`` (rad).
        effort_limits: T̄ per joint (or one number, or the limits in force
            at each torque sample, (K_T, n)); None leaves
            ``saturation_fraction`` and ``peak_torque_ratio`` None.
        error_cap: the ‖e‖ above which the run counts as ``diverged``.
        torque: where the torque metrics come from, if not from ``t`` and
            ``tau`` (a sampled controller's holds, :class:`TorqueSamples`).

    A diverged run still gets every key; its error and torque metrics may be
    NaN or inf.
    """
    who = "all_metrics"
    t = _times(t, who)
    e = _samples("e", e, who, t.size)
    tau = _samples("tau", tau, who, t.size)
    if torque is None:
        torque = TorqueSamples(t, tau)
    t_T = _times(torque.t, who)
    tau_T = _samples("torque.tau", torque.tau, who, t_T.size)
    hold_end = _check_hold_end(t_T, torque.hold_end, who)
    duration = float((t_T[-1] if hold_end is None else hold_end) - t_T[0])
    saturated = ratio = None
    if effort_limits is not None:
        saturated = saturation_fraction(t_T, tau_T, effort_limits, hold_end)
        ratio = peak_torque_ratio(tau_T, effort_limits)
    settled = settle_time <= t[-1]
    return {
        "rms_error": rms_error(t, e, settle_time) if settled else None,
        "max_error": max_error(t, e, settle_time) if settled else None,
        "rms_error_whole_run": rms_error(t, e, float(t[0])),
        "max_error_whole_run": max_error(t, e, float(t[0])),
        "final_error": final_error(e),
        "settling_time": settling_time(t, e, ball_radius),
        "peak_torque": peak_torque(tau_T),
        "torque_energy": torque_energy(t_T, tau_T, hold_end),
        "torque_total_variation": torque_total_variation(tau_T),
        "torque_total_variation_rate": (
            torque_total_variation_rate(t_T, tau_T, hold_end)
            if duration > 0.0 else float("nan")),
        "saturation_fraction": saturated,
        "peak_torque_ratio": ratio,
        "diverged": diverged(e, tau, tau_T, cap=error_cap),
    }
