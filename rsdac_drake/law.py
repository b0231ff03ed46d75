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
- sampled controller only (a deviation from the paper, docs/sampled.md):
  the sampling-aware boundary layer along each eigen-direction m_i of
  M₀(q_d,k): ξ_i = max(ξ(t_k), h (φ̂_r² + φ̂_u²) / max(ρ m_i - h k_a,
  ρ m_i / 2))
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



def sampled_loop_gain(computation_delay: bool = False) -> float:
    """ρ: the largest discrete gain h (k_a + κ)/m that the sampling-aware
    boundary layer lets the sampled loop reach along an inertia direction.

    Without a delay the one-joint loop e_{k+1} = (1 − g) e_k is stable for
    g < 2 and does not alternate sign for g ≤ 1: ρ = 1, which also leaves a
    factor 2 for a true inertia lighter than the nominal one. With a
    one-sample delay, e_{k+1} = e_k − g e_{k−1} (roots of z² − z + g) is
    stable for g < 1 and does not oscillate for g ≤ ¼: ρ = ½."""
    return 0.5 if computation_delay else 1.0


def smallest_inertia(M0: np.ndarray) -> float:
    """λ_min(M₀): the smallest eigenvalue of a (symmetric positive definite)
    inertia matrix, the inertia of the joint-space direction that a sampled
    torque loop moves fastest (kg m²)."""
    return float(np.linalg.eigvalsh(M0)[0])


def sampling_boundary_layer(xi: float, phi_r: float, phi_u: float,
                            sample_period: float, k_a_max: float,
                            inertia, loop_gain: float = 1.0) -> np.ndarray:
    """The boundary layer of the sampled law along an inertia direction: the
    paper's ξ(t_k), raised to the smallest value with which one sample period
    cannot overshoot on that inertia.

        ξ_i = max(ξ(t_k), h (φ̂_r² + φ̂_u²) / max(ρ m_i − h k_a, ρ m_i / 2))

    with h = ``sample_period``, k_a = ``k_a_max`` (the largest per-joint
    k_a), m_i = ``inertia`` (a number or an array: the eigenvalues of
    M₀(q_d,k)) and ρ = ``loop_gain`` (:func:`sampled_loop_gain`: 1, or ½
    with a one-sample delay). Returns an array shaped like ``inertia``.

    Why (docs/sampled.md derives it): near e_s = 0 the two terms of eq. (9)
    act as a gain κ = (φ̂_r² + φ̂_u²)/ξ, and k_a e_s adds k_a. Held over one
    period h on an inertia m, the sampled sliding variable obeys
    e_s,k+1 = (1 − h (k_a + κ)/m) e_s,k + h d_k / m, with d_k the
    uncertainty. With ξ_i as above, h (k_a + κ_i)/m_i ≤ ρ whenever
    h k_a ≤ ρ m_i/2: the loop no longer alternates sign at the sample rate
    (no chattering), the residual e_s ≈ h d / (ρ m) no longer grows with φ̂,
    and the adaptation, driven by ‖e_s‖, can no longer feed on its own
    chattering. (When h k_a > ρ m_i/2 the robust part's share is capped at
    h κ/m_i ≤ ρ/2; :func:`rsdac_drake.sampling_check.check_sampling` flags
    such a rate.)

    The raise is O(h): as h → 0 it vanishes and ξ_i = ξ(t_k), the paper's
    value. A deviation from the paper made for sampling; the continuous law
    never calls this.
    """
    m = loop_gain * np.asarray(inertia, dtype=float)
    denominator = np.maximum(m - sample_period * k_a_max, 0.5 * m)
    return np.maximum(xi, sample_period * (phi_r * phi_r + phi_u * phi_u)
                      / denominator)


def sampled_robust_torque(phi_r: float, phi_u: float, e_s: np.ndarray,
                          e_s_norm: float, xi: float, sample_period: float,
                          k_a_max: float, M0: np.ndarray | None,
                          loop_gain: float = 1.0,
                          eigen: tuple | None = None) -> np.ndarray:
    """T^r of the sampled law with the sampling-aware boundary layer.

    In the eigenbasis M₀(q_d,k) = V diag(m_i) Vᵀ, the component z_i of
    z = Vᵀ e_s gets the terms of eq. (9) with its own boundary layer ξ_i
    (:func:`sampling_boundary_layer`):

        T^r = −V diag(g_i) Vᵀ e_s,
        g_i = φ̂_r² / (‖e_s‖ φ̂_r + ξ_i) + φ̂_u² / (‖e_s‖ φ̂_u + ξ_i).

    Where ξ_i = ξ for every direction (the heavy directions, and all of them
    as h → 0) this is eq. (9) exactly: the function then returns the sum of
    :func:`robust_term` itself. Only a direction whose inertia is too small
    for the sample period gets a wider layer, so the heavy joints keep the
    paper's gain. ‖T^r‖ ≤ φ̂_r + φ̂_u as in eq. (9), since each g_i ≤ the
    paper's φ̂_r²/(‖e_s‖ φ̂_r + ξ) + … and ≤ (φ̂_r + φ̂_u)/‖e_s‖.

    ``eigen`` = (m, V), ``np.linalg.eigh(M0)`` computed already (e.g.
    tabulated along a known trajectory), saves the decomposition; ``M0``
    may then be None.
    """
    paper = (robust_term(phi_r, e_s, e_s_norm, xi)
             + robust_term(phi_u, e_s, e_s_norm, xi))
    m, V = np.linalg.eigh(M0) if eigen is None else eigen
    xi_i = sampling_boundary_layer(xi, phi_r, phi_u, sample_period, k_a_max,
                                   m, loop_gain)
    if not xi_i.max() > xi:
        return paper
    # Raised somewhere, so ξ_i > 0 everywhere (φ̂_r² + φ̂_u² > 0): no
    # denominator below is 0. Eq. (9) plus the correction per direction
    # (exactly 0 where ξ_i = ξ: the same operations on the same numbers).
    g_i = (phi_r * phi_r / (e_s_norm * phi_r + xi_i)
           + phi_u * phi_u / (e_s_norm * phi_u + xi_i))
    g = 0.0
    for phi in (phi_r, phi_u):
        denominator = e_s_norm * phi + xi
        if denominator != 0.0:
            g += phi * phi / denominator
    return paper - V @ ((g_i - g) * (V.T @ e_s))
