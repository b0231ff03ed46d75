"""The control law's signals and its robust term, as plain numpy functions.

These are the pieces of eqs. (2), (7)-(9) that do not need a robot model; the
LeafSystem in :mod:`rsdac_drake.controller` composes them with the nominal
model. Notation follows docs/theory.md:

- e = q - q_d,  ė = q̇ - q̇_d,  x_e = (e, ė)
- ė_r = q̇_d - μ e,  ë_r = q̈_d - μ ė,  e_s = q̇ - ė_r = ė + μ e
- R(‖x_e‖) = [1, ‖x_e‖, ..., ‖x_e‖^d]  (R_r with d = 2, R_u with d = p)
- robust part of one bound φ̂:  -φ̂² e_s / (‖e_s‖ φ̂ + ξ), and 0 where the
  denominator is exactly 0
- adaptation:  d(ĝ)/dt = Γ (Rᵀ ‖e_s‖ - ω ĝ)  for ĝ = â or b̂
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class TrackingSignals:
    """The error signals of one instant (names as in docs/theory.md)."""

    e: np.ndarray          # e = q - q_d
    e_dot: np.ndarray      # ė = q̇ - q̇_d
    e_r_dot: np.ndarray    # ė_r = q̇_d - μ e
    e_r_ddot: np.ndarray   # ë_r = q̈_d - μ ė
    e_s: np.ndarray        # e_s = ė + μ e
    x_e_norm: float        # ‖x_e‖ = ‖(e, ė)‖


def tracking_signals(q, v, q_d, v_d, a_d, mu) -> TrackingSignals:
    """Computes e, ė, ė_r, ë_r, e_s and ‖x_e‖ from the measured and desired
    states. ``mu`` is a scalar or one value per joint."""
    e = q - q_d
    e_dot = v - v_d
    return TrackingSignals(
        e=e,
        e_dot=e_dot,
        e_r_dot=v_d - mu * e,
        e_r_ddot=a_d - mu * e_dot,
        e_s=e_dot + mu * e,
        x_e_norm=float(np.sqrt(e @ e + e_dot @ e_dot)),
    )


def regressor(x_e_norm: float, degree: int) -> np.ndarray:
    """R = [1, ‖x_e‖, ..., ‖x_e‖^degree] (a row of degree + 1 values)."""
    return x_e_norm ** np.arange(degree + 1, dtype=float)


def regressor_powers(x_e_norm: float, powers: np.ndarray) -> np.ndarray:
    """‖x_e‖ ** powers: several regressors at once, e.g. [R_r, R_u] with
    powers = [0, 1, 2, 0, 1, ..., p]."""
    return np.power(x_e_norm, powers)


def robust_term(phi_hat: float, e_s: np.ndarray, e_s_norm: float,
                xi: float) -> np.ndarray:
    """One term of eq. (9): -φ̂² e_s / (‖e_s‖ φ̂ + ξ).

    A term whose denominator is exactly 0 (ξ = 0 and e_s = 0, or φ̂ = 0 and
    ξ = 0) contributes 0, the value the discontinuous law takes on e_s = 0.
    """
    denominator = e_s_norm * phi_hat + xi
    if denominator == 0.0:
        return np.zeros_like(e_s)
    return (-(phi_hat * phi_hat) / denominator) * e_s


def adaptation_rate(gamma_diag: np.ndarray, R: np.ndarray, e_s_norm: float,
                    omega, g_hat: np.ndarray) -> np.ndarray:
    """Eqs. (7), (8): Γ (Rᵀ ‖e_s‖ - ω ĝ), with Γ = diag(gamma_diag) and ω a
    scalar or one leakage per component."""
    return gamma_diag * (R * e_s_norm - omega * g_hat)
