"""Theorem 1 and Lemma 1 of the paper, checked along a simulated run.

The guarantees are statements about one solution of the closed loop. With
the true plant known (as in simulation), every quantity in them can be
computed from the logs of a run, and the inequalities checked sample by
sample. Notation follows the paper, "Robust Decentralized Adaptive
Controller for Trajectory Tracking Control of Uncertain Robotic
Manipulators", as docs/theory.md restates it.

1. The actual uncertainty. With M, C, G of the TRUE plant and M₀, C₀, G₀ of
   the nominal one (eq. 4),

       ΔR_r = (M(q) − M₀(q_d)) ë_r + (C(q, q̇) − C₀(q_d, q̇_d)) ė_r
              + G(q) − G₀(q_d),

   and the total unstructured torque T_u = (logged T_u) + D q̇ + (T −
   sat(T)), where D is the true plant's joint damping (a Drake force
   element, outside M, C, G, so it belongs to T_u) and T − sat(T) the
   torque a limiter removed. The error equation (3),

       M(q) ė_s + C(q, q̇) e_s + k_a e_s − T^r = −(T_u + ΔR_r),

   then holds exactly along the run (tests check it by finite differences).

2. The smallest bound gains: a ∈ R³, b ∈ R^(p+1), a, b ≥ 0 with

       ‖ΔR_r + T_u‖ ≤ R_r a + R_u b        at every logged instant,

   minimizing γ = ω_r/2 ‖a‖² + ω_u/2 ‖b‖² (:func:`fit_uncertainty_bounds`).

3. The Lyapunov function, with ã = a − â, b̃ = b − b̂ and the TRUE M(q),

       V = ½ (e_sᵀ M(q) e_s + ãᵀ Γ_r⁻¹ ã + b̃ᵀ Γ_u⁻¹ b̃),

   and the envelope obtained by integrating dV/dt ≤ −γ₀′ V + 2ξ + γ from
   the first logged instant (:func:`lyapunov_envelope`), with the
   sharpened γ₀′ = min(2 k_a / σ_max(M), λ_r ω_r, λ_u ω_u) that eq. (14)
   gives without the paper's Rayleigh step (the paper's γ₀ = min(2 k_a,
   ω_r, ω_u) / Q_max is reported beside it).

4. ‖e_s‖ ≤ sqrt(2 V / σ_min(M)), and Lemma 1 (ė = −μ e + e_s) propagated
   over the log intervals for ‖e‖ and ‖ė‖.

:func:`certify_run` does all of it and returns a :class:`RunCertificate`
with a three-valued verdict (holds, fails, not applicable);
:func:`predict_guarantee` evaluates the theorem's constants for given
bounds before any simulation (a design aid).

Layering: this module imports only params, law, dynamics, uncertainty
(lower floors); a log is any object with the attributes of
:class:`~rsdac_drake.sim.closed_loop.ClosedLoopLog` it reads (``t``, ``q``,
``v``, ``q_d``, ``v_d``, ``a_d``, ``tau``, ``tau_u`` and
``diagnostics["adaptive_state"]``; ``diagnostics["sliding_variable"]`` and
``["saturated"]`` where present).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import MathematicalProgram, Solve

from ..control.dynamics import ManipulatorDynamics
from ..control.joints import common_unit, joints_of
from ..control.law import tracking_signals
from ..control.params import RdacParams
from ..control.plant_facts import effort_limits_of
from ..control.plant_facts import joint_damping  # noqa: F401 (re-exported)

_LOG_FIELDS = ("t", "q", "v", "q_d", "v_d", "a_d", "tau", "tau_u")


# ---------------------------------------------------------------------------
# The theorem's constants: the paper's and the sharpened ones
# ---------------------------------------------------------------------------
CONSTANTS = ("sharpened", "paper")


@dataclasses.dataclass(frozen=True)
class GuaranteePrediction:
    """The constants of Theorem 1 and Lemma 1 for given bound gains.

    Two sets (docs/certificates.md, "Sharpened constants"), named by
    ``constants``:

    - ``"sharpened"``: from eq. (14) without the paper's Rayleigh step,
      γ₀ = min(2 k_a / σ_max(M), λ_r ω_r, λ_u ω_u) and
      ‖e_s‖² ≤ 2 V / σ_min(M);
    - ``"paper"``: as Theorem 1 states them, γ₀ = min(2 k_a, ω_r, ω_u) /
      Q_max and ‖e_s‖² ≤ 2 V / Q_min.

    The sharpened γ₀ is never smaller and the sharpened e_s factor never
    larger, so its envelope and balls are never wider.

    Attributes:
        constants: "sharpened" or "paper".
        gamma0: the decay rate γ₀ of the envelope (1/s).
        gamma0_set_by: the term of the min that sets γ₀, e.g. "λ_r ω_r".
        gamma: γ = ω_r/2 ‖a‖² + ω_u/2 ‖b‖², the leakage's price (the same
            in both sets).
        V_r: the ultimate value of the envelope: (2α + γ)/γ₀ for β = 0,
            γ/γ₀ for β > 0 (ξ → 0).
        e_s_ball: sqrt(2 V_r / σ_min) (sharpened) or sqrt(2 V_r / Q_min)
            (paper), the ultimate ‖e_s‖ radius.
        e_ball: e_s_ball / μ_min, the ultimate ‖e‖ radius (Lemma 1).
        e_dot_ball: e_s_ball + μ_max e_ball, the ultimate ‖ė‖ radius
            (Lemma 1; 2 e_s_ball for a scalar μ).
        sigma_min, sigma_max: the bounds of the eigenvalues of M used.
        Q_min, Q_max: the paper's Rayleigh bounds of V (eq. 11),
            min(σ_min, 1/λ_max) and max(σ_max, 1/λ_min) (reported in both
            sets; only the paper's uses them).
        e_s_factor: the denominator of the e_s bound: σ_min or Q_min.
        decay_time: 1/γ₀ (s).
    """

    constants: str
    gamma0: float
    gamma0_set_by: str
    gamma: float
    V_r: float
    e_s_ball: float
    e_ball: float
    e_dot_ball: float
    sigma_min: float
    sigma_max: float
    Q_min: float
    Q_max: float
    e_s_factor: float
    decay_time: float

    def width_reason(self, alpha: float, beta: float) -> str:
        """Which constant makes the balls as wide as they are (one
        sentence)."""
        name = "γ₀′" if self.constants == "sharpened" else "γ₀"
        xi_part = 2.0 * alpha / self.gamma0 if beta == 0.0 else 0.0
        leak_part = self.gamma / self.gamma0
        parts = [f"{name} = {self.gamma0:.3g} 1/s (set by "
                 f"{self.gamma0_set_by}) makes V_r = "
                 + (f"2α/{name} + γ/{name} = {xi_part:.3g} + "
                    f"{leak_part:.3g}" if beta == 0.0 else
                    f"γ/{name} = {leak_part:.3g}")]
        if xi_part > leak_part:
            parts.append("the 2α/γ₀ part (the boundary layer ξ = α) "
                         "dominates")
        else:
            parts.append(f"the γ/γ₀ part dominates (γ = ω_r/2 ‖a‖² + "
                         f"ω_u/2 ‖b‖² = {self.gamma:.3g}, from the bounds)")
        if self.constants == "sharpened":
            parts.append(f"the e_s ball is sqrt(2 V_r / σ_min(M)), σ_min(M) "
                         f"= {self.e_s_factor:.3g}")
        else:
            parts.append(f"the e_s ball is sqrt(2 V_r / Q_min), Q_min = "
                         f"min(σ_min(M), 1/λ_max) = {self.e_s_factor:.3g}")
        return "; ".join(parts)


def _gain_extremes(params: RdacParams, n: int):
    """(k_a min, μ min, μ max, λ_r min, λ_u min, 1/λ min, 1/λ max) with
    per-joint/-component gains reduced the way the proofs need them."""
    k_a = params.per_joint("k_a", n)
    mu = params.per_joint("mu", n)
    lambdas = np.concatenate([params.gamma_r(), params.gamma_u()])
    return (float(k_a.min()), float(mu.min()), float(mu.max()),
            float(params.gamma_r().min()), float(params.gamma_u().min()),
            float((1.0 / lambdas).min()), float((1.0 / lambdas).max()))


def _constants(params: RdacParams, n: int, sigma_min: float,
               sigma_max: float, a: np.ndarray, b: np.ndarray,
               alpha: float, constants: str = "sharpened"
               ) -> GuaranteePrediction:
    (k_a, mu_min, mu_max, lambda_r, lambda_u, inv_lambda_min,
     inv_lambda_max) = _gain_extremes(params, n)
    omega_r, omega_u = float(params.omega_r), float(params.omega_u)
    Q_max = max(sigma_max, inv_lambda_max)
    Q_min = min(sigma_min, inv_lambda_min)
    if constants == "sharpened":
        candidates = {"2 k_a / σ_max(M)": 2.0 * k_a / sigma_max,
                      "λ_r ω_r": lambda_r * omega_r,
                      "λ_u ω_u": lambda_u * omega_u}
        e_s_factor = sigma_min
    elif constants == "paper":
        candidates = {"2 k_a / Q_max": 2.0 * k_a / Q_max,
                      "ω_r / Q_max": omega_r / Q_max,
                      "ω_u / Q_max": omega_u / Q_max}
        e_s_factor = Q_min
    else:
        raise ValueError(f"constants must be one of {CONSTANTS}; got "
                         f"{constants!r}")
    set_by = min(candidates, key=candidates.get)
    gamma0 = candidates[set_by]
    gamma = 0.5 * omega_r * float(a @ a) + 0.5 * omega_u * float(b @ b)
    beta = float(params.xi_beta)
    V_r = ((2.0 * alpha + gamma) / gamma0 if beta == 0.0
           else gamma / gamma0)
    e_s_ball = float(np.sqrt(2.0 * V_r / e_s_factor))
    e_ball = e_s_ball / mu_min
    return GuaranteePrediction(
        constants=constants, gamma0=gamma0, gamma0_set_by=set_by,
        gamma=gamma, V_r=V_r, e_s_ball=e_s_ball, e_ball=e_ball,
        e_dot_ball=e_s_ball + mu_max * e_ball, sigma_min=sigma_min,
        sigma_max=sigma_max, Q_min=Q_min, Q_max=Q_max,
        e_s_factor=e_s_factor, decay_time=1.0 / gamma0)


def _check_bound_gains(params: RdacParams, a, b, who: str):
    a = np.asarray(a, dtype=float).reshape(-1)
    b = np.asarray(b, dtype=float).reshape(-1)
    if a.size != 3 or b.size != params.p + 1:
        raise ValueError(
            f"{who}: a needs 3 values and b needs p + 1 = {params.p + 1}; "
            f"got {a.size} and {b.size}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))
            and np.all(a >= 0.0) and np.all(b >= 0.0)):
        raise ValueError(f"{who}: a and b must be finite and >= 0; got "
                         f"a = {a}, b = {b}")
    return a, b


def predict_guarantee(params: RdacParams, a, b, inertia_bounds, *,
                      constants: str = "sharpened") -> GuaranteePrediction:
    """Theorem 1's constants and the ultimate balls, before simulating.

    Args:
        params: the design (k_a, μ, λ_r, λ_u, ω_r, ω_u, α, β, p).
        a, b: bound gains with ‖ΔR_r + T_u‖ ≤ R_r a + R_u b (3 and p + 1
            values, ≥ 0), e.g. from a previous run's certificate or from
            Lemma 2 / Assumption 6.
        inertia_bounds: (σ_min, σ_max), bounds on the eigenvalues of the
            true M(q) over the workspace (see :func:`inertia_bounds`).
        constants: "sharpened" (default) or "paper" (as Theorem 1 states
            them); see :class:`GuaranteePrediction`.

    Sharpened (smallest k_a per joint, smallest λ per bound):

        γ₀′ = min(2 k_a / σ_max, λ_r ω_r, λ_u ω_u)
        γ   = ω_r/2 ‖a‖² + ω_u/2 ‖b‖²
        V_r = (2α + γ)/γ₀′  (β = 0),   γ/γ₀′  (β > 0)
        ‖e_s‖ → sqrt(2 V_r / σ_min),  ‖e‖ → that / μ_min,
        ‖ė‖ → ‖e_s‖ ball + μ_max ‖e‖ ball.

    The paper's replace γ₀′ by min(2 k_a, ω_r, ω_u) / Q_max and σ_min by
    Q_min, with Q_max = max(σ_max, 1/λ_min), Q_min = min(σ_min, 1/λ_max).

    The levers (sharpened): while λ ω < 2 k_a / σ_max, γ/γ₀′ =
    (‖a‖² + ‖b‖²)/(2λ) and 2α/γ₀′ = 2α/(λω) both fall as λ grows; past
    that, γ₀′ = 2 k_a / σ_max and γ/γ₀′ falls with ω and with k_a.
    """
    if not isinstance(params, RdacParams):
        raise ValueError("predict_guarantee: params must be an RdacParams; "
                         f"got {type(params).__name__}")
    a, b = _check_bound_gains(params, a, b, "predict_guarantee")
    try:
        sigma_min, sigma_max = (float(x) for x in inertia_bounds)
    except (TypeError, ValueError):
        raise ValueError("predict_guarantee: inertia_bounds must be a pair "
                         f"(σ_min, σ_max); got {inertia_bounds!r}") from None
    if not (np.isfinite(sigma_max) and 0.0 < sigma_min <= sigma_max):
        raise ValueError("predict_guarantee: inertia_bounds must satisfy "
                         f"0 < σ_min <= σ_max < inf; got {inertia_bounds!r}")
    if constants not in CONSTANTS:
        raise ValueError(f"predict_guarantee: constants must be one of "
                         f"{CONSTANTS}; got {constants!r}")
    mu = np.atleast_1d(np.asarray(params.mu, dtype=float))
    k_a = np.atleast_1d(np.asarray(params.k_a, dtype=float))
    n = max(mu.size, k_a.size)
    return _constants(params, n, sigma_min, sigma_max, a, b,
                      float(params.xi_alpha), constants)


def _scaled(params: RdacParams, **factors) -> RdacParams:
    changes = {name: (np.asarray(getattr(params, name), dtype=float)
                      * factor).tolist()
               for name, factor in factors.items()}
    return dataclasses.replace(params, **changes)


def _suggestion(params: RdacParams, a, b, inertia, n: int,
                current: float) -> str:
    """What predict_guarantee (sharpened, with these bounds) gives for a
    few one-knob changes of the design; the best one, as a sentence."""
    candidates = [("λ_r = λ_u × 10", dict(lambda_r=10.0, lambda_u=10.0)),
                  ("ω_r = ω_u ÷ 10", dict(omega_r=0.1, omega_u=0.1)),
                  ("k_a × 2", dict(k_a=2.0))]
    if params.xi_alpha > 0.0 and params.xi_beta == 0.0:
        candidates.append(("α ÷ 10", dict(xi_alpha=0.1)))
    best = None
    for label, factors in candidates:
        trial = _scaled(params, **factors)
        g = _constants(trial, n, *inertia, a, b, float(trial.xi_alpha))
        if best is None or g.e_ball < best[1].e_ball:
            best = (label, g)
    label, g = best
    if g.e_ball >= 0.9 * current:
        return ("predict_guarantee finds no single change of λ, ω (10×), "
                "k_a (2×) or α (÷10) that shrinks the ‖e‖ ball by 10% with "
                "these bounds")
    return (f"predict_guarantee with these bounds suggests {label}: ‖e‖ "
            f"ball {g.e_ball:.3g} rad (γ₀′ = {g.gamma0:.3g} 1/s); the "
            "bounds a, b change with the gains, so re-run and re-certify")


def inertia_bounds(plant: MultibodyPlant, q_samples) -> tuple:
    """(min σ_min(M(q)), max σ_max(M(q))) over the rows of ``q_samples``
    (configurations of ``plant``), for :func:`predict_guarantee`."""
    dyn = ManipulatorDynamics(plant)
    q_samples = np.atleast_2d(np.asarray(q_samples, dtype=float))
    if q_samples.shape[1] != dyn.num_joints:
        raise ValueError(f"inertia_bounds: q_samples has {q_samples.shape[1]}"
                         f" columns, the plant {dyn.num_joints} positions")
    eig = np.array([np.linalg.eigvalsh(dyn.mass_matrix(q))[[0, -1]]
                    for q in q_samples])
    return float(eig[:, 0].min()), float(eig[:, 1].max())


# ---------------------------------------------------------------------------
# The envelope of V (integral of eq. 15)
# ---------------------------------------------------------------------------
def _one_minus_exp_over(x: np.ndarray) -> np.ndarray:
    """φ(x) = (1 − e^(−x)) / x for x ≥ 0, with φ(0) = 1 (no cancellation)."""
    x = np.asarray(x, dtype=float)
    safe = np.where(x == 0.0, 1.0, x)
    return np.where(x == 0.0, 1.0, -np.expm1(-safe) / safe)


def lyapunov_envelope(t, V0: float, gamma0: float, gamma: float,
                      alpha: float, beta: float) -> np.ndarray:
    """The solution of dW/dt = −γ₀ W + 2ξ(t) + γ, W(0) = V0, ξ = α e^(−βt):

        W(t) = e^(−γ₀t) V0 + 2α (e^(−βt) − e^(−γ₀t)) / (γ₀ − β)
               + (γ/γ₀)(1 − e^(−γ₀t))                       (γ₀ ≠ β)

    with the middle term 2α t e^(−γ₀t) when γ₀ = β. By comparison, V ≤ W
    whenever dV/dt ≤ −γ₀ V + 2ξ + γ (eq. 15) and V(0) ≤ V0. For β = 0 it is
    eq. (16): W = e^(−γ₀t)(V0 − V_r) + V_r, V_r = (2α + γ)/γ₀.

    The middle term is evaluated as 2α t e^(−min(β, γ₀) t) φ(|γ₀ − β| t),
    φ(x) = (1 − e^(−x))/x = −expm1(−x)/x, which is exact for γ₀ = β and
    loses no digits for γ₀ ≈ β (nor overflows for large |γ₀ − β| t).

    Args:
        t: times since the instant where V = V0 (≥ 0), scalar or array.
        V0: the initial value (≥ 0).
        gamma0: γ₀ > 0; gamma: γ ≥ 0; alpha: α ≥ 0 (ξ's amplitude at t = 0
            of this clock); beta: β ≥ 0.
    """
    t = np.asarray(t, dtype=float)
    for name, value, positive in (("V0", V0, False), ("gamma0", gamma0, True),
                                  ("gamma", gamma, False),
                                  ("alpha", alpha, False),
                                  ("beta", beta, False)):
        if not np.isfinite(value) or value < 0.0 or (positive and
                                                     value == 0.0):
            rule = "> 0" if positive else ">= 0"
            raise ValueError(f"lyapunov_envelope: {name} must be finite and "
                             f"{rule}; got {value!r}")
    if not np.all(np.isfinite(t)) or np.any(t < 0.0):
        raise ValueError("lyapunov_envelope: t must be finite and >= 0 (time "
                         "since the initial value)")
    decay = np.exp(-gamma0 * t)
    middle = (2.0 * alpha * t * np.exp(-min(beta, gamma0) * t)
              * _one_minus_exp_over(abs(gamma0 - beta) * t))
    steady = gamma * t * _one_minus_exp_over(gamma0 * t)  # (γ/γ₀)(1 − e^…)
    return decay * V0 + middle + steady


# ---------------------------------------------------------------------------
# The smallest bound gains
# ---------------------------------------------------------------------------
def _regressors(x: np.ndarray, p: int) -> np.ndarray:
    """Rows [R_r(x_k), R_u(x_k)] = [1, x, x², 1, x, …, x^p]."""
    return np.hstack([x[:, None] ** np.arange(3),
                      x[:, None] ** np.arange(p + 1)])


def _polish(weights: np.ndarray, A: np.ndarray, d: np.ndarray,
            w0: np.ndarray, max_iterations: int = 20) -> np.ndarray:
    """Refines an approximate solution of min ½ wᵀ diag(weights) w s.t.
    A w ≥ d, w ≥ 0 to the exact one by a primal-dual active-set iteration
    started at the solver's active set; returns ``w0`` unchanged if that does
    not reach a point satisfying the KKT conditions.

    On an active set S (A_S w = d_S) with fixed zeros Z (w_Z = 0) and free
    F, stationarity W w = Aᵀλ + ν gives w_F = W_F⁻¹ A_SFᵀ λ with
    (A_SF W_F⁻¹ A_SFᵀ) λ = d_S; the point is optimal when w ≥ 0, A w ≥ d,
    λ ≥ 0 and ν_Z = −(A_SZᵀ λ) ≥ 0.
    """
    m = weights.size
    scale = max(float(np.max(w0)), 1e-300)
    slack = (A @ w0 - d) / np.maximum(d, 1e-300)
    S = set(np.nonzero(slack <= 1e-4)[0].tolist())
    Z = set(np.nonzero(w0 <= 1e-9 * scale)[0].tolist())
    for _ in range(max_iterations):
        F = [i for i in range(m) if i not in Z]
        rows = sorted(S)
        w = np.zeros(m)
        lam = np.zeros(0)
        if rows and F:
            A_SF = A[np.ix_(rows, F)]
            K = (A_SF / weights[F]) @ A_SF.T
            lam = np.linalg.lstsq(K, d[rows], rcond=None)[0]
            w[F] = (A_SF.T @ lam) / weights[F]
        elif rows:
            return w0
        if np.any(w[F] < -1e-12 * scale):
            Z.add(F[int(np.argmin(w[F]))])
            continue
        if lam.size and np.min(lam) < -1e-12 * float(np.max(np.abs(lam))):
            S.discard(rows[int(np.argmin(lam))])
            continue
        violation = d - A @ w
        if np.max(violation) > 1e-12 * max(float(np.max(d)), 1.0):
            S.add(int(np.argmax(violation)))
            continue
        zeros = sorted(Z)
        if zeros and rows:
            nu = -(A[np.ix_(rows, zeros)].T @ lam)
            if np.min(nu) < -1e-12 * max(float(np.max(np.abs(lam))), 1.0):
                Z.discard(zeros[int(np.argmin(nu))])
                continue
        return np.maximum(w, 0.0)
    return w0


def fit_uncertainty_bounds(x_e_norm, uncertainty_norm, params: RdacParams):
    """The smallest bound gains (a, b) that cover the samples.

    Solves the quadratic program

        minimize   γ = ω_r/2 ‖a‖² + ω_u/2 ‖b‖²
        subject to R_r(x_k) a + R_u(x_k) b ≥ d_k   for every sample k,
                   a ≥ 0,  b ≥ 0,

    with x_k = ‖x_e(t_k)‖ and d_k = ‖ΔR_r + T_u‖(t_k) (Drake's
    MathematicalProgram; Clarabel where available), and the solver's
    answer is refined to the exact optimum by an active-set step on the
    Karush-Kuhn-Tucker conditions (kept only if it satisfies them). γ is the
    quantity the envelope of Theorem 1 grows with, so these are the gains
    that make the certificate tightest.

    The program is solved on normalized data (each regressor column and the
    norms divided by their largest value, the cost weights by theirs) and
    the solution scaled back: the same optimum, solvable for norms from
    1e-6 to 1e9 and beyond.

    Samples that cannot be active are dropped first, exactly: with a, b ≥ 0
    the bound is non-decreasing in x, so a sample is covered whenever some
    sample with x_j ≤ x_k and d_j ≥ d_k is. Solvers have tolerances, so the
    solution (clipped at 0) is finally scaled by max_k d_k / (R_r a + R_u b)_k:
    the bound then holds at every sample and is tight at one (to rounding),
    and γ is within the solver tolerance of the optimum.

    Returns:
        (a, b): arrays of 3 and p + 1 non-negative values.
    """
    if not isinstance(params, RdacParams):
        raise ValueError("fit_uncertainty_bounds: params must be an "
                         f"RdacParams; got {type(params).__name__}")
    x = np.asarray(x_e_norm, dtype=float)
    d = np.asarray(uncertainty_norm, dtype=float)
    if x.ndim != 1 or x.shape != d.shape or x.size == 0:
        raise ValueError("fit_uncertainty_bounds: x_e_norm and "
                         "uncertainty_norm must be flat arrays of the same "
                         f"non-zero length; got shapes {x.shape} and "
                         f"{d.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(d))
            and np.all(x >= 0.0) and np.all(d >= 0.0)):
        raise ValueError("fit_uncertainty_bounds: the norms must be finite "
                         "and >= 0")
    p = int(params.p)
    m = 3 + p + 1
    if d.max() == 0.0:
        return np.zeros(3), np.zeros(p + 1)

    # Keep the samples not dominated by one with smaller x and larger d.
    order = np.lexsort((-d, x))
    d_sorted = d[order]
    previous_max = np.concatenate([[-np.inf],
                                   np.maximum.accumulate(d_sorted)[:-1]])
    keep = order[d_sorted > previous_max]
    A = _regressors(x[keep], p)
    weights = np.concatenate([np.full(3, float(params.omega_r)),
                              np.full(p + 1, float(params.omega_u))])

    # Solved on normalized data, then scaled back (the same program: with
    # w = s z / c, A w ≥ d reads (A / c) z ≥ d / s and the cost is
    # s² ½ zᵀ diag(ω / c²) z, whose minimizer does not depend on s² nor on
    # dividing ω / c² by its largest value). c_j = max_k A_kj, s = max_k d_k:
    # every column and the right-hand side are of size 1, whatever the units
    # of the norms (they reach 1e7 N m on a saturated arm).
    c = np.max(A, axis=0)
    c[~(c > 0.0)] = 1.0
    s = float(d[keep].max())
    A_z, d_z = A / c, d[keep] / s
    weights_z = weights / (c * c)
    weights_z = weights_z / weights_z.max()
    prog = MathematicalProgram()
    z = prog.NewContinuousVariables(m, "z")
    prog.AddQuadraticCost(np.diag(weights_z), np.zeros(m), z, is_convex=True)
    prog.AddLinearConstraint(A_z, d_z, np.full(keep.size, np.inf), z)
    prog.AddBoundingBoxConstraint(0.0, np.inf, z)
    result = Solve(prog)
    if not result.is_success():
        raise RuntimeError(
            "fit_uncertainty_bounds: the quadratic program failed ("
            f"{result.get_solver_id().name()}: "
            f"{result.get_solution_result()}) on the normalized data "
            f"(norms up to {s:.3g}, ‖x_e‖ up to {float(x.max()):.3g})")
    z = _polish(weights_z, A_z, d_z, np.maximum(result.GetSolution(z), 0.0))
    w = s * z / c

    # Exactly feasible and tight: scale by the worst ratio over all samples.
    A_all = _regressors(x, p)
    positive = d > 0.0
    for _ in range(4):
        bound = A_all[positive] @ w
        if np.any(bound <= 0.0):
            raise RuntimeError("fit_uncertainty_bounds: the solver returned "
                               "a bound of 0 where the uncertainty is not")
        ratio = float(np.max(d[positive] / bound))
        w = w * ratio
        if np.all(A_all[positive] @ w >= d[positive]):
            break
    return w[:3].copy(), w[3:].copy()


# ---------------------------------------------------------------------------
# The certificate of one run
# ---------------------------------------------------------------------------
VERDICTS = ("holds", "fails", "not applicable")


def _constants_line(label: str, gamma0_name: str,
                    constants: GuaranteePrediction, ranges: str) -> str:
    """One line of :meth:`RunCertificate.summary`: a set of constants."""
    c = constants
    return (f"{label}: {gamma0_name} = {c.gamma0:.4g} 1/s (set by "
            f"{c.gamma0_set_by}), V_r = {c.V_r:.4g}, balls |e_s| <= "
            f"{c.e_s_ball:.4g}, |e| <= {c.e_ball:.4g}, |e_dot| <= "
            f"{c.e_dot_ball:.4g} ({ranges})")


@dataclasses.dataclass
class RunCertificate:
    """Theorem 1 and Lemma 1 evaluated along one run (K samples, n joints).

    Signals (arrays of K unless noted):
        t: sample times (s).
        V: ½(e_sᵀ M(q) e_s + ãᵀΓ_r⁻¹ã + b̃ᵀΓ_u⁻¹b̃), true M, ã = a − â.
        V_envelope: :func:`lyapunov_envelope` from V(t₀) with the sharpened
            γ₀′ (the one the verdict uses); V_envelope_paper: the same with
            the paper's γ₀ (never below V_envelope).
        e_s_norm, e_s_envelope: ‖e_s‖ and sqrt(2 V_envelope / σ_min).
        e_norm, e_envelope: ‖e‖ and Lemma 1 propagated over the samples.
        e_dot_norm, e_dot_envelope: ‖ė‖ and e_s_envelope + μ_max e_envelope.
        x_e_norm: ‖x_e‖ = ‖(e, ė)‖.
        delta_R_r, T_u: (K, n) ΔR_r (eq. 4) and the total T_u = logged T_u
            + D q̇ + (T − sat(T)).
        saturation: (K, n) T − sat(T), the torque the limiter removed (0
            where it did not clip, or without a limiter); part of T_u.
        uncertainty_norm: ‖ΔR_r + T_u‖.
        bound: R_r a + R_u b.

    Constants:
        a, b: the bound gains used (fitted unless given).
        sharpened, paper: :class:`GuaranteePrediction` of the two sets of
            constants, with σ and Q from the run's M(q(t)).
        gamma, gamma0, Q_min, Q_max, V_r, e_s_ball, e_ball, e_dot_ball: the
            sharpened set's values (Q_min, Q_max: the paper's Rayleigh
            bounds); the paper's are in ``paper``.
        alpha, beta: ξ = alpha e^(−beta (t − t₀)) on the log's clock.
        damping: (n,) the true plant's joint damping D.
        rtol, atol: the tolerance of the verdict.

    Verdict (three-valued):
        verdict: "holds", "fails" or "not applicable".
        cause: a few words for a table ("" for "holds"): "V above its
            envelope", "bounds exceeded", "sampled controller", "sensor
            noise", "discrete plant", "controller did not see the true
            state".
        reason: why, with the numbers.
        where: the time the verdict points at: the first sample where V
            exceeds its envelope ("fails"); the time from which the theorem
            does not apply ("not applicable"); None ("holds").
        holds: verdict == "holds".
        informative: the ultimate ‖e‖ ball (sharpened) is smaller than
            ``joint_range``; note: when it is not, which constant makes it
            wide and what :func:`predict_guarantee` suggests instead.
        joint_range: ‖upper − lower‖ of the true plant's position limits
            (2π for an unlimited joint): no two configurations in range are
            further apart, so a ‖e‖ ball that wide says nothing.

    Details of the check:
        envelope_holds: V ≤ V_envelope (1 + rtol) + atol at every sample
            (whatever the verdict). first_violation_time: the first sample
            where not (None if none).
        margin: min of V_envelope − V over the samples after the first (at
            t₀ both are V(t₀) by construction).
        max_ratio: max of V / V_envelope over the samples after the first;
            > 1 is a violation. max_ratio_time: where it occurs.
            max_ratio_paper: the same against V_envelope_paper.
        bound_ratio: max of uncertainty_norm / bound (1 for fitted gains).
            Theorem 1 needs ≤ 1: where it is exceeded the hypothesis fails
            and from there the verdict is "not applicable".
        hypothesis_end: the first sample where the bound is exceeded (None).
        state_mismatch: max ‖logged e_s − e_s of the logged true state‖ (0
            when the controller saw the true state, continuously).
        signal_bounds_hold: ‖e_s‖, ‖e‖, ‖ė‖ all under their envelopes (same
            tolerance).
        time_to_ball: the first sample time after which V ≤ V_r for good
            (None if the run ends outside).
        max_log_interval: the longest interval between samples (s). The
            check is made at the samples only (docs/certificates.md).
    """

    t: np.ndarray
    V: np.ndarray
    V_envelope: np.ndarray
    V_envelope_paper: np.ndarray
    e_s_norm: np.ndarray
    e_s_envelope: np.ndarray
    e_norm: np.ndarray
    e_envelope: np.ndarray
    e_dot_norm: np.ndarray
    e_dot_envelope: np.ndarray
    x_e_norm: np.ndarray
    delta_R_r: np.ndarray
    T_u: np.ndarray
    saturation: np.ndarray
    uncertainty_norm: np.ndarray
    bound: np.ndarray
    a: np.ndarray
    b: np.ndarray
    sharpened: GuaranteePrediction
    paper: GuaranteePrediction
    gamma: float
    gamma0: float
    Q_min: float
    Q_max: float
    V_r: float
    e_s_ball: float
    e_ball: float
    e_dot_ball: float
    alpha: float
    beta: float
    damping: np.ndarray
    rtol: float
    atol: float
    verdict: str
    cause: str
    reason: str
    where: float | None
    informative: bool
    note: str
    joint_range: float
    envelope_holds: bool
    first_violation_time: float | None
    margin: float
    max_ratio: float
    max_ratio_time: float
    max_ratio_paper: float
    bound_ratio: float
    hypothesis_end: float | None
    state_mismatch: float
    signal_bounds_hold: bool
    time_to_ball: float | None
    max_log_interval: float
    position_unit: str = "rad"   # of ‖e‖ and joint_range (joint_units)
    effort_unit: str = "N m"     # of the torque

    @property
    def holds(self) -> bool:
        """The verdict is "holds" (V under the envelope, the hypotheses
        met, at every sample)."""
        return self.verdict == "holds"

    @property
    def verdict_text(self) -> str:
        """One line: the verdict, where, and whether it says anything (on a
        saturated run, what its bound means)."""
        return self._verdict_line() + self.saturation_text()

    def saturation_text(self) -> str:
        """"" on a run that never saturated; else what the certificate
        means there: Theorem 1 is checked with T − sat(T) inside T_u, so its
        bounds must cover the torque the limiter removed, and the ball they
        give is as wide as that torque makes it."""
        if not np.any(self.saturation):
            return ""
        removed = float(np.max(np.linalg.norm(self.saturation, axis=1)))
        return (f"; saturated run: checked with T − sat(T) (up to "
                f"{removed:.3g} {self.effort_unit}) inside T_u, so its bound covers error "
                "the saturated torque could not remove: a ball that wide "
                "says little about tracking")

    def _verdict_line(self) -> str:
        if self.verdict == "holds":
            unit = self.position_unit
            if self.informative:
                return (f"holds (ultimate ‖e‖ bound {self.e_ball:.3g} {unit}"
                        f", joint range {self.joint_range:.3g} {unit})")
            return (f"holds, but the bound ({self.e_ball:.3g} {unit}) is "
                    f"wider than the joint range ({self.joint_range:.3g} "
                    f"{unit}): not informative")
        if self.verdict == "fails":
            return f"fails at t = {self.where:.4g} s ({self.cause})"
        return (f"not applicable from t = {self.where:.4g} s "
                f"({self.cause})")

    def summary(self) -> str:
        """A few lines: the verdict, its reason and the constants (both
        sets, labelled)."""
        ball = ("never" if self.time_to_ball is None
                else f"{self.time_to_ball:.3f} s")
        s, p = self.sharpened, self.paper
        lines = [
            f"Theorem 1 {self.verdict_text}: {self.reason}",
            f"max V/V_env = {self.max_ratio:.4g} at t = "
            f"{self.max_ratio_time:.3f} s (paper's envelope: "
            f"{self.max_ratio_paper:.4g}), min (V_env - V) = "
            f"{self.margin:.4g}; max |dR_r + T_u| / bound = "
            f"{self.bound_ratio:.4g}; checked at {self.t.size} samples "
            f"(<= {self.max_log_interval:.3g} s apart), not between them",
            _constants_line("sharpened constants", "gamma0'", s,
                            f"sigma(M) in [{s.sigma_min:.4g}, "
                            f"{s.sigma_max:.4g}]"),
            _constants_line("paper's constants", "gamma0", p,
                            f"Q in [{p.Q_min:.4g}, {p.Q_max:.4g}]"),
            f"gamma = {self.gamma:.4g}, V(t0) = {self.V[0]:.4g}; in "
            f"V <= V_r for good from: {ball}; signal envelopes "
            f"{'hold' if self.signal_bounds_hold else 'VIOLATED'}",
            f"bounds: a = {np.array2string(self.a, precision=4)}, b = "
            f"{np.array2string(self.b, precision=4)}",
        ]
        if self.note:
            lines.append(self.note)
        return "\n".join(lines)


def _check_plant(plant, name: str) -> None:
    if not isinstance(plant, MultibodyPlant):
        raise ValueError(f"certify_run: {name} must be a MultibodyPlant "
                         f"(float); got {type(plant).__name__}")
    if not plant.is_finalized():
        raise ValueError(f"certify_run: {name} is not finalized; call "
                         "Finalize() first")
    if plant.num_positions() != plant.num_velocities():
        raise ValueError(f"certify_run: {name} has nq = "
                         f"{plant.num_positions()} != nv = "
                         f"{plant.num_velocities()}; the error equation is "
                         "written in joint coordinates")


def _read_log(log, n: int, p: int):
    missing = [f for f in _LOG_FIELDS if not hasattr(log, f)]
    if missing or not hasattr(log, "diagnostics"):
        raise ValueError(
            "certify_run: log must have the attributes of a ClosedLoopLog "
            f"(t, q, v, q_d, v_d, a_d, tau, tau_u, diagnostics); missing "
            f"{missing or ['diagnostics']}")
    data = {f: np.asarray(getattr(log, f), dtype=float) for f in _LOG_FIELDS}
    t = data["t"]
    K = t.size
    if t.ndim != 1 or K < 2 or not np.all(np.diff(t) > 0.0):
        raise ValueError("certify_run: log.t must be a flat, strictly "
                         f"increasing array of at least 2 times; got shape "
                         f"{t.shape}")
    for f in _LOG_FIELDS[1:]:
        if data[f].shape != (K, n):
            raise ValueError(f"certify_run: log.{f} has shape "
                             f"{data[f].shape}, expected ({K}, {n}) (K "
                             "samples of n joints, n from the plants)")
    diagnostics = log.diagnostics
    if not isinstance(diagnostics, Mapping) or "adaptive_state" not in (
            diagnostics):
        raise ValueError(
            "certify_run: the log has no diagnostics['adaptive_state'] (the "
            "logged [â, b̂] of an RDAC controller); V needs them. Log an "
            "RDAC run (a RobustAdaptiveController, not IDC) with "
            "simulate_closed_loop")
    state = np.asarray(diagnostics["adaptive_state"], dtype=float)
    if state.shape != (K, 3 + p + 1):
        raise ValueError(
            f"certify_run: diagnostics['adaptive_state'] has shape "
            f"{state.shape}, expected ({K}, {3 + p + 1}) = (K, 3 + p + 1) "
            f"for params.p = {p}; certify with the params the controller "
            "ran with")
    for f, value in list(data.items()) + [("adaptive_state", state)]:
        if not np.all(np.isfinite(value)):
            raise ValueError(f"certify_run: log.{f} has non-finite values")
    return data, state


def joint_range(plant: MultibodyPlant) -> float:
    """‖upper − lower‖ over the position limits of ``plant``, in
    :func:`joint_units` (a revolute position without finite limits spans
    2π; a prismatic one has no range, so the norm is ∞): two
    configurations within the limits are never further apart, so an ‖e‖
    bound at least this wide says nothing about the run."""
    lower = np.asarray(plant.GetPositionLowerLimits(), dtype=float)
    upper = np.asarray(plant.GetPositionUpperLimits(), dtype=float)
    width = upper - lower
    unlimited = np.array([np.inf if joint.type == "prismatic" else
                          2.0 * np.pi for joint in joints_of(plant)])
    width = np.where(np.isfinite(width), width, unlimited)
    return float(np.linalg.norm(width))


def joint_units(plant: MultibodyPlant) -> tuple[str, str]:
    """(unit of ‖e‖, unit of the torque) over the joints of ``plant``: rad
    and N m, m and N, or "mixed: rad, m" and "mixed: N m, N"
    (:func:`~rsdac_drake.control.joints.common_unit`)."""
    joints = joints_of(plant)
    return (common_unit(j.position_unit for j in joints),
            common_unit(j.effort_unit for j in joints))


def _saturation(data, diagnostics, torque_limits, true_plant, n: int):
    """T − sat(T) per sample ((K, n); zeros without a limiter)."""
    flags = diagnostics.get("saturated")
    if torque_limits is None and flags is None:
        return np.zeros_like(data["tau"])
    if torque_limits is None:
        limits = effort_limits_of(true_plant)
    else:
        try:
            limits = np.broadcast_to(np.asarray(torque_limits, dtype=float),
                                     (n,))
        except ValueError:
            raise ValueError(
                f"certify_run: torque_limits must be one limit or {n} (one "
                f"per joint); got {torque_limits!r}") from None
        if np.any(np.isnan(limits)) or np.any(limits <= 0.0):
            raise ValueError("certify_run: torque_limits must be > 0 (inf "
                             f"for none); got {torque_limits!r}")
    tau = data["tau"]
    removed = tau - np.clip(tau, -limits, limits)
    if flags is not None:
        flags = np.asarray(flags, dtype=float)
        clipped = np.abs(tau) > limits
        if flags.shape != tau.shape or np.any((flags > 0.5) != clipped):
            raise ValueError(
                "certify_run: the log's diagnostics['saturated'] does not "
                "match the torque limits "
                f"{np.array2string(limits, precision=4)} (N m): pass the "
                "limits the run clipped to as torque_limits")
    return removed


def _state_mismatch(log, e_s: np.ndarray, t: np.ndarray):
    """(max ‖logged e_s − true e_s‖, first time above the tolerance or
    None): whether the controller saw the logged (true) state."""
    logged = log.diagnostics.get("sliding_variable")
    if logged is None:
        return 0.0, None
    logged = np.asarray(logged, dtype=float)
    if logged.shape != e_s.shape:
        return 0.0, None
    gap = np.linalg.norm(logged - e_s, axis=1)
    tolerance = 1e-9 * (1.0 + float(np.max(np.linalg.norm(e_s, axis=1))))
    above = np.nonzero(gap > tolerance)[0]
    return float(gap.max()), (None if above.size == 0 else float(t[above[0]]))


def _check_arguments(true_plant, nominal_plant, params, rtol, atol,
                     sample_period, plant_time_step) -> int:
    """certify_run's arguments checked (ValueError says which and why);
    returns n, the number of joints."""
    if not isinstance(params, RdacParams):
        raise ValueError("certify_run: params must be an RdacParams; got "
                         f"{type(params).__name__}")
    params.validate()
    _check_plant(true_plant, "true_plant")
    _check_plant(nominal_plant, "nominal_plant")
    n = true_plant.num_velocities()
    if nominal_plant.num_velocities() != n:
        raise ValueError(
            f"certify_run: true_plant has {n} joints and nominal_plant "
            f"{nominal_plant.num_velocities()}; they must model the same "
            "robot")
    if not (rtol >= 0.0 and atol >= 0.0):
        raise ValueError(f"certify_run: rtol and atol must be >= 0; got "
                         f"{rtol!r}, {atol!r}")
    if sample_period is not None and not (np.isfinite(sample_period)
                                          and sample_period >= 0.0):
        raise ValueError("certify_run: sample_period must be None or a "
                         f"finite number >= 0; got {sample_period!r}")
    if not (np.isfinite(plant_time_step) and plant_time_step >= 0.0):
        raise ValueError("certify_run: plant_time_step must be finite and "
                         f">= 0; got {plant_time_step!r}")
    return n


def _error_signals(data, true_plant, nominal_plant, true_context, mu):
    """At each sample of the log: (ΔR_r (eq. 4), e_s, e, ė, ‖x_e‖, the
    true M(q)), with ΔR_r = (M − M₀) ë_r + C ė_r − C₀ ė_r + G − G₀, the
    true model at q and the nominal one at q_d."""
    K, n = data["q"].shape
    true_dyn = ManipulatorDynamics(true_plant, true_context)
    nom_dyn = ManipulatorDynamics(nominal_plant)
    delta_R_r = np.empty((K, n))
    e_s = np.empty((K, n))
    e = np.empty((K, n))
    e_dot = np.empty((K, n))
    x_e_norm = np.empty(K)
    M_all = np.empty((K, n, n))
    for k in range(K):
        q, v = data["q"][k], data["v"][k]
        q_d, v_d = data["q_d"][k], data["v_d"][k]
        s = tracking_signals(q, v, q_d, v_d, data["a_d"][k], mu)
        M = true_dyn.mass_matrix(q)
        M0 = nom_dyn.mass_matrix(q_d)
        delta_R_r[k] = ((M - M0) @ s.e_r_ddot
                        + true_dyn.coriolis_product(q, v, s.e_r_dot)
                        - nom_dyn.coriolis_product(q_d, v_d, s.e_r_dot)
                        + true_dyn.gravity(q) - nom_dyn.gravity(q_d))
        M_all[k] = M
        e_s[k], e[k], e_dot[k] = s.e_s, s.e, s.e_dot
        x_e_norm[k] = s.x_e_norm
    return delta_R_r, e_s, e, e_dot, x_e_norm, M_all


def _bound_gains(bounds, x_e_norm, uncertainty_norm, params):
    """(a, b): the given ``bounds`` checked, or the smallest gains fitted
    to the run (:func:`fit_uncertainty_bounds`)."""
    if bounds is None:
        return fit_uncertainty_bounds(x_e_norm, uncertainty_norm, params)
    try:
        a, b = bounds
    except (TypeError, ValueError):
        raise ValueError("certify_run: bounds must be a pair (a, b); got "
                         f"{bounds!r}") from None
    return _check_bound_gains(params, a, b, "certify_run")


def _bound_ratios(uncertainty_norm, bound) -> np.ndarray:
    """‖ΔR_r + T_u‖ / (R_r a + R_u b) per sample: 0 where the uncertainty
    is 0, inf where only the bound is."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = np.where(uncertainty_norm > 0.0,
                          uncertainty_norm / np.where(bound > 0.0, bound, 1.0),
                          0.0)
        ratios = np.where((bound <= 0.0) & (uncertainty_norm > 0.0), np.inf,
                          ratios)
    return ratios


def _lyapunov(params, e_s, M_all, a_tilde, b_tilde) -> np.ndarray:
    """V = ½(e_sᵀ M(q) e_s + ãᵀΓ_r⁻¹ã + b̃ᵀΓ_u⁻¹b̃) per sample."""
    return 0.5 * (np.einsum("ki,kij,kj->k", e_s, M_all, e_s)
                  + np.sum(a_tilde ** 2 / params.gamma_r(), axis=1)
                  + np.sum(b_tilde ** 2 / params.gamma_u(), axis=1))


def _lemma1_envelope(t, e_norm_0: float, e_s_env, mu_min: float):
    """Lemma 1 over each log interval of length h, from ‖e‖(t₀):
    ‖e‖_{k+1} ≤ e^(−μ h) ‖e‖_k + (1 − e^(−μ h))/μ · γ_s,k, γ_s,k the
    larger e_s envelope of the interval's two ends."""
    K = t.size
    decay = np.exp(-mu_min * np.diff(t))
    gamma_s = np.maximum(e_s_env[:-1], e_s_env[1:])
    e_env = np.empty(K)
    e_env[0] = e_norm_0
    for k in range(K - 1):
        e_env[k + 1] = (decay[k] * e_env[k]
                        + (1.0 - decay[k]) / mu_min * gamma_s[k])
    return e_env


def _time_to_ball(t, V, V_r: float) -> float | None:
    """The first sample time after which V ≤ V_r for good (None if the run
    ends outside)."""
    outside = np.nonzero(~(V <= V_r))[0]
    if outside.size == 0:
        return float(t[0])
    if outside[-1] == t.size - 1:
        return None
    return float(t[outside[-1] + 1])


def _verdict(t, V, V_env, ratios, first_violation, k_worst, hypothesis_end,
             mismatch, mismatch_time, saturation, *, plant_time_step,
             sample_period, sensor_noise) -> tuple:
    """(verdict, where, cause, reason), in certify_run's order."""
    K = t.size
    t0 = float(t[0])
    bound_ratio = float(ratios.max())
    if plant_time_step > 0.0:
        verdict, where, cause = "not applicable", t0, "discrete plant"
        reason = (f"the plant is discrete (time step {plant_time_step:g} s);"
                  " Theorem 1 is about the continuous-time closed loop")
    elif sample_period:
        verdict, where, cause = "not applicable", t0, "sampled controller"
        reason = (f"the controller is sampled every {sample_period:g} s "
                  "(zero-order hold): between samples the torque is not the "
                  "law (9) of the current state, and Theorem 1 is about the "
                  "continuous-time law (docs/sampled.md)")
    elif sensor_noise:
        verdict, where, cause = "not applicable", t0, "sensor noise"
        reason = ("the controller saw a noisy state: its e_s, ‖x_e‖ and "
                  "adaptation are those of the measured state, not of the "
                  "true one, so the error equation (3) and the steps of the "
                  "proof do not hold as written")
    elif mismatch_time is not None:
        verdict, where = "not applicable", mismatch_time
        cause = "controller did not see the true state"
        reason = (f"the controller's e_s (diagnostics['sliding_variable']) "
                  f"differs from the true state's by up to {mismatch:.3g} "
                  f"rad/s, first at t = {mismatch_time:.4g} s: it did not "
                  "see the true state (sensor noise, sampling or a delay)")
    elif hypothesis_end is not None and (
            first_violation is None or t[first_violation] >= hypothesis_end):
        verdict, where = "not applicable", hypothesis_end
        cause = "bounds exceeded"
        reason = (f"the hypothesis ‖ΔR_r + T_u‖ ≤ R_r a + R_u b fails from t "
                  f"= {hypothesis_end:.4g} s (max ratio {bound_ratio:.3g} at "
                  f"t = {float(t[int(np.argmax(ratios))]):.4g} s): the "
                  "bounds do not cover the run; before that V stays under "
                  "its envelope")
    elif first_violation is not None:
        ratio = V[1:] / V_env[1:]
        verdict, where = "fails", float(t[first_violation])
        cause = "V above its envelope"
        reason = (f"V exceeds its envelope first at t = {where:.4g} s "
                  f"(V/V_env = {V[first_violation] / V_env[first_violation]:.6g};"
                  f" max {ratio[k_worst - 1]:.6g} at t = "
                  f"{float(t[k_worst]):.4g} s)"
                  + ("" if hypothesis_end is None else
                     f", before the bounds stop covering the run at t = "
                     f"{hypothesis_end:.4g} s"))
    else:
        verdict, where, cause = "holds", None, ""
        reason = (f"V ≤ V_env at all {K} samples, with the bounds covering "
                  f"the run (max ‖ΔR_r + T_u‖ / bound = {bound_ratio:.3g})")
        if saturation.any():
            reason += "; the torque the limiter removed is inside T_u"
    return verdict, where, cause, reason


def _width_note(params, a, b, n: int, sharp, paper, inertia, alpha: float,
                beta: float, scale: float) -> str:
    """Why an ‖e‖ ball as wide as the joint range ``scale`` (sharpened or
    paper's constants) says nothing, and what would narrow it ("" when
    both are narrower)."""
    note = ""
    if not sharp.e_ball < scale:
        note = (f"The ultimate ‖e‖ bound ({sharp.e_ball:.3g} rad, sharpened "
                f"constants) is wider than the joint range ({scale:.3g} "
                f"rad): not informative. "
                + sharp.width_reason(alpha, beta) + ". "
                + _suggestion(params, a, b, inertia, n,
                              sharp.e_ball) + ".")
    if paper.e_ball >= scale:
        note += ((" " if note else "")
                 + f"With the paper's constants, as Theorem 1 states them, "
                 f"the ‖e‖ bound is {paper.e_ball:.3g} rad, wider than the "
                 f"joint range (not informative): "
                 + paper.width_reason(alpha, beta) + ".")
    return note


def certify_run(log, true_plant: MultibodyPlant,
                nominal_plant: MultibodyPlant, params: RdacParams, *,
                bounds=None, rtol: float = 1e-6, atol: float = 1e-12,
                true_context=None, torque_limits=None,
                sensor_noise: bool = False, sample_period: float | None = None,
                plant_time_step: float = 0.0) -> RunCertificate:
    """Checks Theorem 1 (V under its envelope) and Lemma 1 along a run, and
    says whether the theorem applies to it.

    Args:
        log: the run, a :class:`~rsdac_drake.sim.closed_loop.ClosedLoopLog` of a
            :class:`~rsdac_drake.control.controller.RobustAdaptiveController` (any
            object with its attributes t, q, v, q_d, v_d, a_d, tau, tau_u
            and diagnostics["adaptive_state"]).
        true_plant: the simulated robot (M, C, G, joint damping D, position
            and effort limits).
        nominal_plant: the controller's model (M₀, C₀, G₀).
        params: the parameters the controller ran with.
        bounds: optional (a, b) to certify with instead of the fitted
            smallest gains (e.g. a-priori bounds, or gains fitted on another
            run); where the run exceeds them the verdict is "not
            applicable" (``bound_ratio``, ``hypothesis_end``).
        true_context: a context of ``true_plant`` whose parameters (masses,
            inertias) differ from its defaults, e.g. after
            :meth:`~rsdac_drake.sim.robots.Mismatch.apply`; default: the
            plant's default parameters.
        rtol, atol: the verdict's tolerance, V ≤ V_env (1 + rtol) + atol, for
            the integrator's error in the logged states (the simulator's
            default accuracy is 1e-4 on a loose envelope; 1e-6 relative is
            far below any real violation and far above rounding).
        torque_limits: the effort limits the run clipped T to (N m, one or
            one per joint). Default: none, unless the log has
            ``diagnostics["saturated"]`` (a TorqueLimiter ran), then the
            true plant's effort limits. T − sat(T) goes into T_u.
        sensor_noise: the controller saw a noisy state: "not applicable".
        sample_period: the controller was sampled at this period: "not
            applicable" (Theorem 1 is for the continuous-time law).
        plant_time_step: > 0 for a discrete plant: "not applicable".

    The steps (docs/certificates.md): ΔR_r (eq. 4) from the true and nominal
    models and T_u = logged T_u + D q̇ + (T − sat(T)) at each sample; (a, b)
    from :func:`fit_uncertainty_bounds`; V with the true M(q); both sets of
    constants over the run's M(q(t)) (:class:`GuaranteePrediction`); the
    envelope :func:`lyapunov_envelope` from V(t₀) with the sharpened γ₀′ and
    ξ = α e^(−β t) on the simulator's clock; ‖e_s‖ ≤ sqrt(2 V_env / σ_min);
    and Lemma 1 over each log interval [t_k, t_k+1] of length h:

        ‖e‖_{k+1} ≤ e^(−μ h) ‖e‖_k + (1 − e^(−μ h))/μ · γ_s,k,
        ‖ė‖ ≤ E_s + μ_max ‖e‖_env,

    with γ_s,k the larger e_s envelope of the interval's two ends and μ the
    smallest μ_i (ė = −μ e + e_s).

    The verdict, in this order: "not applicable" from t₀ for a discrete
    plant, a sampled controller or sensor noise, and from the first sample
    where the logged e_s differs from the true state's (the controller did
    not see the true state); else "not applicable" from the first sample
    where ‖ΔR_r + T_u‖ > (R_r a + R_u b)(1 + rtol), unless V already left
    its envelope before it ("fails"); else "fails" at the first sample where
    V > V_env (1 + rtol) + atol; else "holds", and ``informative`` says
    whether the ‖e‖ ball is narrower than the joint range. Samples are
    instants: what happens between them is not seen (docs/certificates.md says
    what that misses).

    Raises:
        ValueError: plants of different sizes, a log of the wrong shape or
            without diagnostics["adaptive_state"], bad bounds or limits.
    """
    n = _check_arguments(true_plant, nominal_plant, params, rtol, atol,
                         sample_period, plant_time_step)
    p = int(params.p)
    data, adaptive_state = _read_log(log, n, p)
    t = data["t"]
    mu = params.per_joint("mu", n)
    D = joint_damping(true_plant)
    delta_R_r, e_s, e, e_dot, x_e_norm, M_all = _error_signals(
        data, true_plant, nominal_plant, true_context, mu)
    saturation = _saturation(data, log.diagnostics, torque_limits,
                             true_plant, n)
    T_u = data["tau_u"] + D * data["v"] + saturation
    uncertainty_norm = np.linalg.norm(delta_R_r + T_u, axis=1)

    a, b = _bound_gains(bounds, x_e_norm, uncertainty_norm, params)
    bound = _regressors(x_e_norm, p) @ np.concatenate([a, b])
    ratios = _bound_ratios(uncertainty_norm, bound)
    bound_ratio = float(ratios.max())

    eig = np.linalg.eigvalsh(M_all)
    sigma_min, sigma_max = float(eig[:, 0].min()), float(eig[:, -1].max())
    beta = float(params.xi_beta)
    alpha = float(params.xi_alpha) * float(np.exp(-beta * t[0]))
    sharp = _constants(params, n, sigma_min, sigma_max, a, b, alpha,
                       "sharpened")
    paper = _constants(params, n, sigma_min, sigma_max, a, b, alpha,
                       "paper")
    V_r = sharp.V_r

    V = _lyapunov(params, e_s, M_all, a - adaptive_state[:, :3],
                  b - adaptive_state[:, 3:])
    V_env = lyapunov_envelope(t - t[0], float(V[0]), sharp.gamma0,
                              sharp.gamma, alpha, beta)
    V_env_paper = lyapunov_envelope(t - t[0], float(V[0]), paper.gamma0,
                                    paper.gamma, alpha, beta)

    # ‖e_s‖ and Lemma 1.
    e_s_norm = np.linalg.norm(e_s, axis=1)
    e_norm = np.linalg.norm(e, axis=1)
    e_dot_norm = np.linalg.norm(e_dot, axis=1)
    e_s_env = np.sqrt(2.0 * V_env / sigma_min)
    e_env = _lemma1_envelope(t, e_norm[0], e_s_env, float(mu.min()))
    e_dot_env = e_s_env + float(mu.max()) * e_env

    def above(x, envelope):
        return x > envelope * (1.0 + rtol) + atol

    def under(x, envelope):
        return bool(not np.any(above(x, envelope)))

    violations = np.nonzero(above(V, V_env))[0]
    first_violation = None if violations.size == 0 else int(violations[0])
    ratio = V[1:] / V_env[1:]
    k_worst = int(np.argmax(ratio)) + 1

    mismatch, mismatch_time = _state_mismatch(log, e_s, t)
    exceeded = np.nonzero(ratios > 1.0 + rtol)[0]
    hypothesis_end = None if exceeded.size == 0 else float(t[exceeded[0]])
    verdict, where, cause, reason = _verdict(
        t, V, V_env, ratios, first_violation, k_worst, hypothesis_end,
        mismatch, mismatch_time, saturation, plant_time_step=plant_time_step,
        sample_period=sample_period, sensor_noise=sensor_noise)

    scale = joint_range(true_plant)
    informative = bool(sharp.e_ball < scale)
    note = _width_note(params, a, b, n, sharp, paper, (sigma_min, sigma_max),
                       alpha, beta, scale)

    position_unit, effort_unit = joint_units(true_plant)
    return RunCertificate(
        t=t.copy(), V=V, V_envelope=V_env, V_envelope_paper=V_env_paper,
        e_s_norm=e_s_norm, e_s_envelope=e_s_env, e_norm=e_norm,
        e_envelope=e_env, e_dot_norm=e_dot_norm, e_dot_envelope=e_dot_env,
        x_e_norm=x_e_norm, delta_R_r=delta_R_r, T_u=T_u,
        saturation=saturation, uncertainty_norm=uncertainty_norm,
        bound=bound, a=a, b=b, sharpened=sharp, paper=paper,
        gamma=sharp.gamma, gamma0=sharp.gamma0, Q_min=sharp.Q_min,
        Q_max=sharp.Q_max, V_r=V_r, e_s_ball=sharp.e_s_ball,
        e_ball=sharp.e_ball, e_dot_ball=sharp.e_dot_ball, alpha=alpha,
        beta=beta, damping=D, rtol=float(rtol), atol=float(atol),
        verdict=verdict, cause=cause, reason=reason, where=where,
        informative=informative, note=note, joint_range=scale,
        envelope_holds=first_violation is None,
        first_violation_time=(None if first_violation is None
                              else float(t[first_violation])),
        margin=float(np.min(V_env[1:] - V[1:])),
        max_ratio=float(ratio[k_worst - 1]),
        max_ratio_time=float(t[k_worst]),
        max_ratio_paper=float(np.max(V[1:] / V_env_paper[1:])),
        bound_ratio=bound_ratio, hypothesis_end=hypothesis_end,
        state_mismatch=mismatch,
        signal_bounds_hold=(under(e_s_norm, e_s_env)
                            and under(e_norm, e_env)
                            and under(e_dot_norm, e_dot_env)),
        time_to_ball=_time_to_ball(t, V, V_r),
        max_log_interval=float(np.max(np.diff(t))),
        position_unit=position_unit, effort_unit=effort_unit)
