"""The control law's signals and its robust term, as plain numpy functions.

These are the pieces of eqs. (2), (7)-(9) that do not need a robot model; the
LeafSystem in :mod:`rsdac_drake.control.controller` composes them with the nominal
model. Notation follows docs/theory.md:

- e = q - q_d,  ė = q̇ - q̇_d,  x_e = (e, ė)
- ė_r = q̇_d - μ e,  ë_r = q̈_d - μ ė,  e_s = q̇ - ė_r = ė + μ e
- R(‖x_e‖) = [1, ‖x_e‖, ..., ‖x_e‖^d]  (R_r with d = 2, R_u with d = p)
- robust part of one bound φ̂:  -φ̂² e_s / (‖e_s‖ φ̂ + ξ), and 0 where the
  denominator is exactly 0
- adaptation:  d(ĝ)/dt = Γ (Rᵀ ‖e_s‖ - ω ĝ)  for ĝ = â or b̂
- anti-windup (a deviation from the paper, docs/theory.md): the drive
  R ‖e_s‖ is 0 while some |T_i| exceeds its effort limit in force
- sampled controller only (a deviation from the paper, docs/sampled.md):
  the sampling-aware boundary layer along each eigen-direction m_i of
  M₀(q_d,k): ξ_i = max(ξ(t_k), h (φ̂_r² + φ̂_u²) / max(ρ m_i - h k_a,
  ρ m_i / 2)); or (the default) the dead zone of the adaptation: (7), (8)
  driven by max(0, ‖e_s,k‖ - δ_k), δ_k = max(0, κ ‖e_s,k - e_s,k-1‖ -
  L* (φ̂_r + φ̂_u) / Σ_j R_j²/ω_j)
"""

from __future__ import annotations

import dataclasses
import math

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


def robust_gain(phi_r: float, phi_u: float, e_s_norm: float,
                xi: float) -> float:
    """g of eq. (9) written T^r = -g e_s, in Python floats (the hot path of
    the controller): g = φ̂_r² / (‖e_s‖ φ̂_r + ξ) + φ̂_u² / (‖e_s‖ φ̂_u + ξ),
    a term whose denominator is exactly 0 contributing 0 as in
    :func:`robust_term`."""
    gain = 0.0
    denominator = e_s_norm * phi_r + xi
    if denominator != 0.0:
        gain = phi_r * phi_r / denominator
    denominator = e_s_norm * phi_u + xi
    if denominator != 0.0:
        gain += phi_u * phi_u / denominator
    return gain


def adaptation_rate(gamma_diag: np.ndarray, R: np.ndarray, e_s_norm: float,
                    omega, g_hat: np.ndarray) -> np.ndarray:
    """Eqs. (7), (8): Γ (Rᵀ ‖e_s‖ - ω ĝ), with Γ = diag(gamma_diag) and ω a
    scalar or one leakage per component."""
    return gamma_diag * (R * e_s_norm - omega * g_hat)


def exceeds_limits(T, limits) -> bool:
    """True if some |T_i| > T̄_i: the commanded torque is beyond the limit
    in force on some joint (``limits``: n values, +inf where none).

    Anti-windup by conditional integration (a deviation from the paper,
    docs/theory.md): while this holds, eqs. (7), (8) run with the drive
    R ‖e_s‖ set to 0, i.e. dĝ/dt = −Γ ω ĝ (σ-leakage only). The error the
    saturated torque cannot remove then no longer raises the bounds; where
    no limit is reached the law is the paper's, to the bit."""
    for value, limit in zip(T, limits):
        if abs(value) > limit:
            return True
    return False


def sampled_loop_gain(computation_delay: bool = False) -> float:
    """ρ: the largest discrete gain h (k_a + κ)/m that the sampling-aware
    boundary layer lets the sampled loop reach along an inertia direction.

    Without a delay the one-joint loop e_{k+1} = (1 − g) e_k is stable for
    g < 2 and does not alternate sign for g ≤ 1: ρ = 1, which also leaves a
    factor 2 for a true inertia lighter than the nominal one. With a
    one-sample delay, e_{k+1} = e_k − g e_{k−1} (roots of z² − z + g) is
    stable for g < 1 and does not oscillate for g ≤ ¼: ρ = ½."""
    return 0.5 if computation_delay else 1.0


SAMPLING_REMEDIES = ("dead_zone", "boundary_layer")
"""The remedies of the sampled law (docs/sampled.md), by name:

- ``"dead_zone"`` (the default): eq. (9) as the paper has it; eqs. (7), (8)
  adapt on ‖e_s,k‖ only above the chattering the sampling itself causes,
  measured sample to sample (:func:`chatter_dead_zone`);
- ``"boundary_layer"``: ξ raised along the light inertia directions of M₀
  so that the loop does not chatter (:func:`sampled_robust_torque`),
  adaptation as the paper has it.

``sampling_remedy=True`` means :data:`DEFAULT_SAMPLING_REMEDY`,
``sampling_remedy=False`` the paper's law sampled as is."""

DEFAULT_SAMPLING_REMEDY = "dead_zone"
"""The remedy ``sampling_remedy=True`` (the default) selects."""


def sampling_remedy_mode(value, who: str = "sampling_remedy") -> str | None:
    """The remedy a ``sampling_remedy`` value names: True → the default
    (:data:`DEFAULT_SAMPLING_REMEDY`), False → None (the paper's law), or
    one of :data:`SAMPLING_REMEDIES`. Anything else raises ValueError."""
    if value is True:
        return DEFAULT_SAMPLING_REMEDY
    if value is False:
        return None
    if isinstance(value, str) and value in SAMPLING_REMEDIES:
        return value
    raise ValueError(
        f"{who}: sampling_remedy must be true (the default remedy, "
        f"{DEFAULT_SAMPLING_REMEDY!r}), false (the paper's law sampled as "
        f"is) or one of {', '.join(repr(r) for r in SAMPLING_REMEDIES)}; "
        f"got {value!r}")


def pd_loop_limit(computation_delay: bool = False) -> float:
    """The discrete gain h k/m at which the sampled one-joint loop with a
    proportional torque −k e_s becomes unstable: 2 (e_{k+1} = (1 − g) e_k),
    1 with a one-sample delay (e_{k+1} = e_k − g e_{k−1})."""
    return 1.0 if computation_delay else 2.0


def chatter_loop_gain(computation_delay: bool = False) -> float:
    """L*: the largest gain with which the dead zone lets the sampled
    chattering raise the bounds (docs/sampled.md): ¼ (a factor 4 below the
    run-away at 1), 0 with a one-sample delay (whose chattering a one-sample
    difference measures only in part)."""
    return 0.0 if computation_delay else 0.25


def chatter_scale(computation_delay: bool = False) -> float:
    """κ: the chattering amplitude per unit of sample-to-sample change of
    e_s: ½ (a period-2 cycle ±A changes by 2A), 1 with a one-sample delay
    (its cycle holds each sign about two samples, so a one-sample
    difference sees about half of it)."""
    return 1.0 if computation_delay else 0.5


def chatter_dead_zone(e_s: np.ndarray, e_s_previous: np.ndarray,
                      phi_r: float, phi_u: float, R: np.ndarray,
                      omega: np.ndarray,
                      computation_delay: bool = False) -> float:
    """δ_k: the part of ‖e_s,k‖ that the sampled chattering adds beyond what
    the σ-leakage absorbs, kept out of eqs. (7), (8) by the dead zone.

        A_k = κ ‖e_s,k − e_s,k−1‖,   S_k = Σ_j R_j² / ω_j,
        δ_k = max(0, A_k − L* (φ̂_r + φ̂_u) / S_k)

    with R = [R_r, R_u] at sample k (``R``; m values), ω = one leakage per
    component (``omega``), κ = :func:`chatter_scale` and
    L* = :func:`chatter_loop_gain`.

    Why (docs/sampled.md derives it): held over a period, the paper's
    robust term is a relay of size Φ̂ = φ̂_r + φ̂_u, and the sampled loop
    keeps a cycle e_s,k ≈ ±A whose amplitude A grows with Φ̂ (A ≈ h Φ̂/(2m)
    on one joint of inertia m): ‖e_s,k‖ never falls below it. At their
    σ-leakage level eqs. (7), (8) set ĝ_j = R_j ‖e_s‖ / ω_j, i.e.
    Φ̂ = S_k ‖e_s‖, so the chattering raises Φ̂ by S_k A = L Φ̂, a loop of
    gain L = S_k A / Φ̂; above 1 the bounds run away. A_k measures A from
    the samples themselves (with the true arm's inertia, which the model
    does not know), and removing all of it but L* Φ̂ / S_k caps that loop's
    gain at L* < 1. Slow tracking error changes e_s by O(h) per sample, so
    it passes: δ_k = O(h) away from the chattering, and → 0 as h → 0. The
    continuous law never calls this.

    In Python floats (it runs once per sample on n + m values, where
    numpy's per-call cost exceeds the arithmetic): ``e_s``,
    ``e_s_previous``, ``R`` and ``omega`` may be lists or arrays."""
    chatter = chatter_scale(computation_delay) * math.hypot(
        *[a - b for a, b in zip(e_s, e_s_previous)])
    if chatter == 0.0:
        return 0.0
    spread = 0.0
    for r, w in zip(R, omega):
        spread += r * r / w
    allowed = (chatter_loop_gain(computation_delay) * (phi_r + phi_u)
               / spread if spread > 0.0 else 0.0)
    return max(0.0, float(chatter - allowed))


def dead_zone_drive(e_s_norm: float, dead_zone: float) -> float:
    """max(0, ‖e_s,k‖ − δ_k): what drives eqs. (7), (8) in place of
    ‖e_s,k‖ with the dead zone (R max(0, ‖e_s,k‖ − δ_k) for ĝ = â, b̂)."""
    return max(0.0, e_s_norm - dead_zone)


def smallest_inertia(M0: np.ndarray) -> float:
    """λ_min(M₀): the smallest eigenvalue of a (symmetric positive definite)
    inertia matrix, the inertia of the joint-space direction that a sampled
    torque loop moves fastest (kg m²)."""
    return float(np.linalg.eigvalsh(M0)[0])


def safety_net_can_act(sample_period: float, k_a_max: float,
                       inertia_floor: float, loop_gain: float = 1.0) -> bool:
    """False when the dead zone's safety net cannot act at any sample:
    it acts along the directions m_i of M₀(q_d,k) with h k_a > ρ m_i, and
    ``inertia_floor`` is a lower bound of λ_min(M₀) at every sample (0
    when none is known), so ρ floor ≥ h k_a rules it out everywhere.

    The floor is compared with a relative margin of 1e-9, far above the
    rounding of a computed λ_min, so a sample at which the per-sample
    test would find h k_a > ρ λ_min is never ruled out."""
    return sample_period * k_a_max > loop_gain * inertia_floor * (1.0 - 1e-9)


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
    h κ/m_i ≤ ρ/2; :func:`rsdac_drake.analysis.sampling_check.check_sampling` flags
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
                          eigen: tuple | None = None,
                          pd_gain_threshold: float | None = None
                          ) -> np.ndarray:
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

    With ``pd_gain_threshold`` = g*, only the directions whose PD part alone
    has the discrete gain h k_a / m_i > g* get the wider layer (the dead
    zone's safety net, :func:`chatter_dead_zone`); the others keep ξ.
    """
    paper = (robust_term(phi_r, e_s, e_s_norm, xi)
             + robust_term(phi_u, e_s, e_s_norm, xi))
    m, V = np.linalg.eigh(M0) if eigen is None else eigen
    xi_i = sampling_boundary_layer(xi, phi_r, phi_u, sample_period, k_a_max,
                                   m, loop_gain)
    if pd_gain_threshold is not None:
        xi_i = np.where(sample_period * k_a_max > pd_gain_threshold * m,
                        xi_i, xi)
    if not xi_i.max() > xi or e_s_norm == 0.0:
        return paper
    # Eq. (9) plus the correction per direction (exactly 0 where ξ_i = ξ:
    # the same operations on the same numbers); a term whose denominator
    # is 0 contributes 0, as in eq. (9).
    g_i = np.zeros_like(m)
    for phi in (phi_r, phi_u):
        denominator = e_s_norm * phi + xi_i
        g_i += np.divide(phi * phi, denominator,
                         out=np.zeros_like(m), where=denominator != 0.0)
    g = 0.0
    for phi in (phi_r, phi_u):
        denominator = e_s_norm * phi + xi
        if denominator != 0.0:
            g += phi * phi / denominator
    return paper - V @ ((g_i - g) * (V.T @ e_s))
