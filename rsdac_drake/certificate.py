"""Theorem 1 and Lemma 1 of the paper, checked along a simulated run.

The guarantees are statements about one solution of the closed loop. With
the true plant known (as in simulation), every quantity in them can be
computed from the logs of a run, and the inequalities checked sample by
sample. Notation follows docs/theory.md.

1. The actual uncertainty. With M, C, G of the TRUE plant and M₀, C₀, G₀ of
   the nominal one (eq. 4),

       ΔR_r = (M(q) − M₀(q_d)) ë_r + (C(q, q̇) − C₀(q_d, q̇_d)) ė_r
              + G(q) − G₀(q_d),

   and the total unstructured torque T_u = (logged T_u) + D q̇, where D is
   the true plant's joint damping (a Drake force element, outside M, C, G,
   so it belongs to T_u). The error equation (3),

       M(q) ė_s + C(q, q̇) e_s + k_a e_s − T^r = −(T_u + ΔR_r),

   then holds exactly along the run (tests check it by finite differences).

2. The smallest bound gains: a ∈ R³, b ∈ R^(p+1), a, b ≥ 0 with

       ‖ΔR_r + T_u‖ ≤ R_r a + R_u b        at every logged instant,

   minimizing γ = ω_r/2 ‖a‖² + ω_u/2 ‖b‖² (:func:`fit_uncertainty_bounds`).

3. The Lyapunov function, with ã = a − â, b̃ = b − b̂ and the TRUE M(q),

       V = ½ (e_sᵀ M(q) e_s + ãᵀ Γ_r⁻¹ ã + b̃ᵀ Γ_u⁻¹ b̃),

   and the envelope obtained by integrating dV/dt ≤ −γ₀ V + 2ξ + γ (eq. 15)
   from the first logged instant (:func:`lyapunov_envelope`), with
   γ₀ = min(2 k_a, ω_r, ω_u) / Q_max.

4. ‖e_s‖ ≤ sqrt(2 V / Q_min), and Lemma 1 (ė = −μ e + e_s) propagated over
   the log intervals for ‖e‖ and ‖ė‖.

:func:`certify_run` does all of it and returns a :class:`RunCertificate`
with a verdict; :func:`predict_guarantee` evaluates the theorem's constants
for given bounds before any simulation (a design aid).

Layering: this module imports only params, law, dynamics (lower floors); a
log is any object with the attributes of
:class:`~rsdac_drake.closed_loop.ClosedLoopLog` it reads (``t``, ``q``,
``v``, ``q_d``, ``v_d``, ``a_d``, ``tau_u`` and
``diagnostics["adaptive_state"]``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointIndex
from pydrake.solvers import MathematicalProgram, Solve

from .dynamics import ManipulatorDynamics
from .law import tracking_signals
from .params import RdacParams

_LOG_FIELDS = ("t", "q", "v", "q_d", "v_d", "a_d", "tau_u")


# ---------------------------------------------------------------------------
# The theorem's constants
# ---------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class GuaranteePrediction:
    """The constants of Theorem 1 and Lemma 1 for given bound gains.

    Attributes:
        gamma0: γ₀ = min(2 k_a, ω_r, ω_u) / Q_max (1/s), the decay rate of
            the envelope.
        gamma: γ = ω_r/2 ‖a‖² + ω_u/2 ‖b‖², the leakage's price.
        V_r: the ultimate value of the envelope: (2α + γ)/γ₀ for β = 0,
            γ/γ₀ for β > 0 (ξ → 0).
        e_s_ball: sqrt(2 V_r / Q_min), the ultimate ‖e_s‖ radius.
        e_ball: e_s_ball / μ, the ultimate ‖e‖ radius (Lemma 1).
        e_dot_ball: e_s_ball + μ e_ball, the ultimate ‖ė‖ radius (Lemma 1;
            2 e_s_ball for a scalar μ).
        Q_min, Q_max: the Rayleigh bounds of V (eq. 11).
        decay_time: 1/γ₀ (s).
    """

    gamma0: float
    gamma: float
    V_r: float
    e_s_ball: float
    e_ball: float
    e_dot_ball: float
    Q_min: float
    Q_max: float
    decay_time: float


def _gain_extremes(params: RdacParams, n: int):
    """(k_a min, μ min, μ max, 1/λ extremes) with per-joint/-component
    gains reduced the way the proofs need them."""
    k_a = params.per_joint("k_a", n)
    mu = params.per_joint("mu", n)
    inv_lambda = 1.0 / np.concatenate([params.gamma_r(), params.gamma_u()])
    return (float(k_a.min()), float(mu.min()), float(mu.max()),
            float(inv_lambda.min()), float(inv_lambda.max()))


def _constants(params: RdacParams, n: int, sigma_min: float,
               sigma_max: float, a: np.ndarray, b: np.ndarray,
               alpha: float) -> GuaranteePrediction:
    k_a, mu_min, mu_max, inv_lambda_min, inv_lambda_max = _gain_extremes(
        params, n)
    omega_r, omega_u = float(params.omega_r), float(params.omega_u)
    Q_max = max(sigma_max, inv_lambda_max)
    Q_min = min(sigma_min, inv_lambda_min)
    gamma0 = min(2.0 * k_a, omega_r, omega_u) / Q_max
    gamma = 0.5 * omega_r * float(a @ a) + 0.5 * omega_u * float(b @ b)
    beta = float(params.xi_beta)
    V_r = ((2.0 * alpha + gamma) / gamma0 if beta == 0.0
           else gamma / gamma0)
    e_s_ball = float(np.sqrt(2.0 * V_r / Q_min))
    e_ball = e_s_ball / mu_min
    return GuaranteePrediction(
        gamma0=gamma0, gamma=gamma, V_r=V_r, e_s_ball=e_s_ball,
        e_ball=e_ball, e_dot_ball=e_s_ball + mu_max * e_ball, Q_min=Q_min,
        Q_max=Q_max, decay_time=1.0 / gamma0)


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


def predict_guarantee(params: RdacParams, a, b, inertia_bounds
                      ) -> GuaranteePrediction:
    """Theorem 1's constants and the ultimate balls, before simulating.

    Args:
        params: the design (k_a, μ, λ_r, λ_u, ω_r, ω_u, α, β, p).
        a, b: bound gains with ‖ΔR_r + T_u‖ ≤ R_r a + R_u b (3 and p + 1
            values, ≥ 0), e.g. from a previous run's certificate or from
            Lemma 2 / Assumption 6.
        inertia_bounds: (σ_min, σ_max), bounds on the eigenvalues of the
            true M(q) over the workspace (see :func:`inertia_bounds`).

    With Q_max = max(σ_max, 1/λ_min), Q_min = min(σ_min, 1/λ_max):

        γ₀  = min(2 k_a, ω_r, ω_u) / Q_max        (smallest k_a per joint)
        γ   = ω_r/2 ‖a‖² + ω_u/2 ‖b‖²
        V_r = (2α + γ)/γ₀  (β = 0),   γ/γ₀  (β > 0)
        ‖e_s‖ → sqrt(2 V_r / Q_min),  ‖e‖ → that / μ_min,
        ‖ė‖ → ‖e_s‖ ball + μ_max ‖e‖ ball.

    It shows the levers: γ₀ is usually set by the leakage ω (small ω, slow
    envelope), γ grows with ω and the bounds, and V_r with α (β = 0).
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
    mu = np.atleast_1d(np.asarray(params.mu, dtype=float))
    k_a = np.atleast_1d(np.asarray(params.k_a, dtype=float))
    n = max(mu.size, k_a.size)
    return _constants(params, n, sigma_min, sigma_max, a, b,
                      float(params.xi_alpha))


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

    prog = MathematicalProgram()
    w = prog.NewContinuousVariables(m, "w")
    weights = np.concatenate([np.full(3, float(params.omega_r)),
                              np.full(p + 1, float(params.omega_u))])
    prog.AddQuadraticCost(np.diag(weights), np.zeros(m), w, is_convex=True)
    prog.AddLinearConstraint(A, d[keep], np.full(keep.size, np.inf), w)
    prog.AddBoundingBoxConstraint(0.0, np.inf, w)
    result = Solve(prog)
    if not result.is_success():
        raise RuntimeError(
            "fit_uncertainty_bounds: the quadratic program failed ("
            f"{result.get_solver_id().name()}: "
            f"{result.get_solution_result()})")
    w = _polish(weights, A, d[keep], np.maximum(result.GetSolution(w), 0.0))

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
@dataclasses.dataclass
class RunCertificate:
    """Theorem 1 and Lemma 1 evaluated along one run (K samples, n joints).

    Signals (arrays of K unless noted):
        t: sample times (s).
        V: ½(e_sᵀ M(q) e_s + ãᵀΓ_r⁻¹ã + b̃ᵀΓ_u⁻¹b̃), true M, ã = a − â.
        V_envelope: :func:`lyapunov_envelope` from V(t₀).
        e_s_norm, e_s_envelope: ‖e_s‖ and sqrt(2 V_envelope / Q_min).
        e_norm, e_envelope: ‖e‖ and Lemma 1 propagated over the samples.
        e_dot_norm, e_dot_envelope: ‖ė‖ and e_s_envelope + μ_max e_envelope.
        x_e_norm: ‖x_e‖ = ‖(e, ė)‖.
        delta_R_r, T_u: (K, n) ΔR_r (eq. 4) and the total T_u (logged T_u +
            D q̇).
        uncertainty_norm: ‖ΔR_r + T_u‖.
        bound: R_r a + R_u b.

    Constants:
        a, b: the bound gains used (fitted unless given).
        gamma, gamma0, Q_min, Q_max, V_r, e_s_ball, e_ball, e_dot_ball: as in
            :class:`GuaranteePrediction`, with Q from the run's M(q(t)).
        alpha, beta: ξ = alpha e^(−beta (t − t₀)) on the log's clock.
        damping: (n,) the true plant's joint damping D.
        rtol, atol: the tolerance of the verdict.

    Verdict:
        holds: V ≤ V_envelope (1 + rtol) + atol at every sample.
        margin: min of V_envelope − V over the samples after the first (at
            t₀ both are V(t₀) by construction).
        max_ratio: max of V / V_envelope over the samples after the first;
            > 1 is a violation. max_ratio_time: where it occurs.
        bound_ratio: max of uncertainty_norm / bound (1 for fitted gains;
            > 1 means given gains do not cover the run, and the theorem's
            hypothesis fails).
        signal_bounds_hold: ‖e_s‖, ‖e‖, ‖ė‖ all under their envelopes (same
            tolerance).
        time_to_ball: the first sample time after which V ≤ V_r for good
            (None if the run ends outside).
    """

    t: np.ndarray
    V: np.ndarray
    V_envelope: np.ndarray
    e_s_norm: np.ndarray
    e_s_envelope: np.ndarray
    e_norm: np.ndarray
    e_envelope: np.ndarray
    e_dot_norm: np.ndarray
    e_dot_envelope: np.ndarray
    x_e_norm: np.ndarray
    delta_R_r: np.ndarray
    T_u: np.ndarray
    uncertainty_norm: np.ndarray
    bound: np.ndarray
    a: np.ndarray
    b: np.ndarray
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
    holds: bool
    margin: float
    max_ratio: float
    max_ratio_time: float
    bound_ratio: float
    signal_bounds_hold: bool
    time_to_ball: float | None

    def summary(self) -> str:
        """A few lines: the verdict and the constants."""
        ball = ("never" if self.time_to_ball is None
                else f"{self.time_to_ball:.3f} s")
        return "\n".join([
            f"Theorem 1 {'holds' if self.holds else 'VIOLATED'}: "
            f"max V/V_env = {self.max_ratio:.4g} at t = "
            f"{self.max_ratio_time:.3f} s, min (V_env - V) = "
            f"{self.margin:.4g}",
            f"gamma0 = {self.gamma0:.4g} 1/s, gamma = {self.gamma:.4g}, "
            f"Q in [{self.Q_min:.4g}, {self.Q_max:.4g}], V_r = "
            f"{self.V_r:.4g}, V(t0) = {self.V[0]:.4g}",
            f"ultimate balls: |e_s| <= {self.e_s_ball:.4g}, |e| <= "
            f"{self.e_ball:.4g}, |e_dot| <= {self.e_dot_ball:.4g}; "
            f"in V <= V_r for good from: {ball}",
            f"bounds: a = {np.array2string(self.a, precision=4)}, b = "
            f"{np.array2string(self.b, precision=4)}, max |dR_r + T_u| / "
            f"bound = {self.bound_ratio:.4g}; signal envelopes "
            f"{'hold' if self.signal_bounds_hold else 'VIOLATED'}",
        ])


def joint_damping(plant: MultibodyPlant) -> np.ndarray:
    """The default joint damping of ``plant`` per generalized velocity (a
    diagonal D; the damping torque is −D q̇). Reads
    ``default_damping_vector()`` where the joint has it, else
    ``default_damping()``."""
    D = np.zeros(plant.num_velocities())
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        nv = joint.num_velocities()
        if nv == 0:
            continue
        if hasattr(joint, "default_damping_vector"):
            value = np.asarray(joint.default_damping_vector(), dtype=float)
        elif hasattr(joint, "default_damping"):
            value = np.full(nv, float(joint.default_damping()))
        else:
            continue
        start = joint.velocity_start()
        D[start:start + nv] = value.reshape(-1)[:nv]
    return D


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
            f"(t, q, v, q_d, v_d, a_d, tau_u, diagnostics); missing "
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


def certify_run(log, true_plant: MultibodyPlant,
                nominal_plant: MultibodyPlant, params: RdacParams, *,
                bounds=None, rtol: float = 1e-6, atol: float = 1e-12,
                true_context=None) -> RunCertificate:
    """Checks Theorem 1 (V under its envelope) and Lemma 1 along a run.

    Args:
        log: the run, a :class:`~rsdac_drake.closed_loop.ClosedLoopLog` of a
            :class:`~rsdac_drake.controller.RobustAdaptiveController` (any
            object with its attributes t, q, v, q_d, v_d, a_d, tau_u and
            diagnostics["adaptive_state"]).
        true_plant: the simulated robot (M, C, G and joint damping D).
        nominal_plant: the controller's model (M₀, C₀, G₀).
        params: the parameters the controller ran with.
        bounds: optional (a, b) to certify with instead of the fitted
            smallest gains (e.g. a-priori bounds); ``bound_ratio`` then says
            whether they cover the run.
        true_context: a context of ``true_plant`` whose parameters (masses,
            inertias) differ from its defaults, e.g. after
            :meth:`~rsdac_drake.robots.Mismatch.apply`; default: the
            plant's default parameters.
        rtol, atol: the verdict's tolerance, V ≤ V_env (1 + rtol) + atol, for
            the integrator's error in the logged states (the simulator's
            default accuracy is 1e-4 on a loose envelope; 1e-6 relative is
            far below any real violation and far above rounding).

    The steps (docs/theory.md): ΔR_r (eq. 4) from the true and nominal models and
    T_u = logged T_u + D q̇ at each sample; (a, b) from
    :func:`fit_uncertainty_bounds`; V with the true M(q); γ₀, Q_min, Q_max
    over the run's M(q(t)) (smallest k_a, extreme λ); the envelope
    :func:`lyapunov_envelope` from V(t₀) with ξ = α e^(−β t) on the
    simulator's clock; ‖e_s‖ ≤ sqrt(2 V_env / Q_min); and Lemma 1 over each
    log interval [t_k, t_k+1] of length h:

        ‖e‖_{k+1} ≤ e^(−μ h) ‖e‖_k + (1 − e^(−μ h))/μ · γ_s,k,
        ‖ė‖ ≤ E_s + μ_max ‖e‖_env,

    with γ_s,k the larger e_s envelope of the interval's two ends and μ the
    smallest μ_i (ė = −μ e + e_s). Samples are instants: what happens between
    them (a peak of M, of the uncertainty, or of the envelope inside an
    interval) is not seen; use a fine log period.

    Raises:
        ValueError: plants of different sizes, a log of the wrong shape or
            without diagnostics["adaptive_state"], bad bounds.
    """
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
    p = int(params.p)
    data, adaptive_state = _read_log(log, n, p)
    t = data["t"]
    K = t.size
    mu = params.per_joint("mu", n)
    D = joint_damping(true_plant)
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
    T_u = data["tau_u"] + D * data["v"]
    uncertainty_norm = np.linalg.norm(delta_R_r + T_u, axis=1)

    if bounds is None:
        a, b = fit_uncertainty_bounds(x_e_norm, uncertainty_norm, params)
    else:
        try:
            a, b = bounds
        except (TypeError, ValueError):
            raise ValueError("certify_run: bounds must be a pair (a, b); got "
                             f"{bounds!r}") from None
        a, b = _check_bound_gains(params, a, b, "certify_run")
    bound = _regressors(x_e_norm, p) @ np.concatenate([a, b])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = np.where(uncertainty_norm > 0.0,
                          uncertainty_norm / np.where(bound > 0.0, bound, 1.0),
                          0.0)
        ratios = np.where((bound <= 0.0) & (uncertainty_norm > 0.0), np.inf,
                          ratios)
    bound_ratio = float(ratios.max())

    eig = np.linalg.eigvalsh(M_all)
    sigma_min, sigma_max = float(eig[:, 0].min()), float(eig[:, -1].max())
    beta = float(params.xi_beta)
    alpha = float(params.xi_alpha) * float(np.exp(-beta * t[0]))
    const = _constants(params, n, sigma_min, sigma_max, a, b, alpha)
    V_r = const.V_r

    a_tilde = a - adaptive_state[:, :3]
    b_tilde = b - adaptive_state[:, 3:]
    V = 0.5 * (np.einsum("ki,kij,kj->k", e_s, M_all, e_s)
               + np.sum(a_tilde ** 2 / params.gamma_r(), axis=1)
               + np.sum(b_tilde ** 2 / params.gamma_u(), axis=1))
    V_env = lyapunov_envelope(t - t[0], float(V[0]), const.gamma0,
                              const.gamma, alpha, beta)

    # ‖e_s‖ and Lemma 1.
    e_s_norm = np.linalg.norm(e_s, axis=1)
    e_norm = np.linalg.norm(e, axis=1)
    e_dot_norm = np.linalg.norm(e_dot, axis=1)
    e_s_env = np.sqrt(2.0 * V_env / const.Q_min)
    mu_min, mu_max = float(mu.min()), float(mu.max())
    decay = np.exp(-mu_min * np.diff(t))
    gamma_s = np.maximum(e_s_env[:-1], e_s_env[1:])
    e_env = np.empty(K)
    e_env[0] = e_norm[0]
    for k in range(K - 1):
        e_env[k + 1] = (decay[k] * e_env[k]
                        + (1.0 - decay[k]) / mu_min * gamma_s[k])
    e_dot_env = e_s_env + mu_max * e_env

    def under(x, envelope):
        return bool(np.all(x <= envelope * (1.0 + rtol) + atol))

    holds = under(V, V_env)
    ratio = V[1:] / V_env[1:]
    k_worst = int(np.argmax(ratio)) + 1
    inside = V <= V_r
    outside = np.nonzero(~inside)[0]
    if outside.size == 0:
        time_to_ball = float(t[0])
    elif outside[-1] == K - 1:
        time_to_ball = None
    else:
        time_to_ball = float(t[outside[-1] + 1])
    e_s_ball = float(np.sqrt(2.0 * V_r / const.Q_min))

    return RunCertificate(
        t=t.copy(), V=V, V_envelope=V_env, e_s_norm=e_s_norm,
        e_s_envelope=e_s_env, e_norm=e_norm, e_envelope=e_env,
        e_dot_norm=e_dot_norm, e_dot_envelope=e_dot_env, x_e_norm=x_e_norm,
        delta_R_r=delta_R_r, T_u=T_u, uncertainty_norm=uncertainty_norm,
        bound=bound, a=a, b=b, gamma=const.gamma, gamma0=const.gamma0,
        Q_min=const.Q_min, Q_max=const.Q_max, V_r=V_r, e_s_ball=e_s_ball,
        e_ball=e_s_ball / mu_min,
        e_dot_ball=e_s_ball + mu_max * e_s_ball / mu_min, alpha=alpha,
        beta=beta, damping=D, rtol=float(rtol), atol=float(atol),
        holds=holds, margin=float(np.min(V_env[1:] - V[1:])),
        max_ratio=float(ratio[k_worst - 1]),
        max_ratio_time=float(t[k_worst]), bound_ratio=bound_ratio,
        signal_bounds_hold=(under(e_s_norm, e_s_env)
                            and under(e_norm, e_env)
                            and under(e_dot_norm, e_dot_env)),
        time_to_ball=time_to_ball)
