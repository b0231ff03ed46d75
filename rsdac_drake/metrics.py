"""Tracking metrics of a run, on uniformly sampled logs.

Definitions (t_s is the settling time, K samples t_k, ‖·‖ the Euclidean norm
over joints):

- ``rms_error``: sqrt(mean_k ‖e(t_k)‖²) over t_k ≥ t_s (rad)
- ``max_error``: max_k ‖e(t_k)‖ over t_k ≥ t_s (rad)
- ``peak_torque``: max over all samples and joints of |T_i| (N m)
- ``torque_energy``: ∫ ‖T‖² dt over the whole run, trapezoidal (N² m² s)
"""

from __future__ import annotations

import numpy as np


def _trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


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


def torque_energy(t, tau) -> float:
    """∫ ‖T‖² dt (trapezoidal rule on the samples)."""
    return _trapezoid(np.sum(np.asarray(tau) ** 2, axis=1), np.asarray(t))


def tracking_metrics(log, settle_time: float) -> dict:
    """The four metrics above for a :class:`~rsdac_drake.closed_loop.
    ClosedLoopLog`."""
    return {
        "rms_error": rms_error(log.t, log.e, settle_time),
        "max_error": max_error(log.t, log.e, settle_time),
        "peak_torque": peak_torque(log.tau),
        "torque_energy": torque_energy(log.t, log.tau),
    }
