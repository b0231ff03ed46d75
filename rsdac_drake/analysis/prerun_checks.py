"""The checks before a run, for every controller kind (docs/comparison.md,
docs/sampled.md, docs/warnings.md).

RDAC's own checks are :func:`~rsdac_drake.analysis.sampling_check.check_stiffness`
and :func:`~rsdac_drake.analysis.sampling_check.check_sampling`. This module gives
every other kind the same three questions, and every kind the checks of
the desired trajectory against the robot:

- :func:`check_loop`: how stiff the controller's loop is for an explicit
  integrator, whether it is stable on the *true* robot, and, sampled (by
  its own ``sample_period`` or by a discrete plant's time step), whether
  the sampled loop is stable at its rate;
- :func:`check_torque_demand`: the torque the controller asks for at the
  start (feedforward plus feedback on the initial error) against the effort
  limits;
- :func:`check_trajectory_limits`: q_d, q̇_d against the true model's joint
  position and velocity limits, and the feedforward torque
  M₀ q̈_d + C₀ q̇_d + G₀ against its effort limits, along the whole run.

Every check returns data (a dataclass with the numbers, and a ``warning``
text or None); the scenario runner turns the warnings into messages
(:func:`rsdac_drake.study.scenarios.design_warnings`).

The linearized loop
-------------------
Every controller here is, near e = 0, a torque

    T = T_ff(q_d, q̇_d, q̈_d) − K_P(q) e − K_D(q) ė + (higher order),

with torque-level gain matrices (N m/rad, N m s/rad). With T_ff cancelling
the desired motion's own dynamics up to the model error (a bounded input,
not a gain), the true arm M(q) q̈ + C q̇ + G = T gives the error dynamics

    M(q) ë = −K_P e − K_D ė,   so   ẋ = A x,
    A = [[0, I], [−M⁻¹ K_P, −M⁻¹ K_D]],   x = (e, ė).

Terms dropped: ∂(G₀ − G)/∂q and the velocity-product terms' derivatives,
O(‖q̇_d‖) and of the size of gravity's stiffness, small beside the gains
these checks care about (tests compare A's eigenvalues with a finite-
difference Jacobian of the whole Drake closed loop). The gains, kind by
kind (μ, k_a of the controller's gains, diagonal):

- ``idc`` (Drake's InverseDynamicsController, T = M₀(q)(q̈_d − k_p e −
  k_d ė) + C₀ q̇ + G₀): K_P = M₀ diag(k_p), K_D = M₀ diag(k_d), so
  M⁻¹ K_P = M⁻¹ M₀ k_p: on the nominal arm the chosen poles, on a true arm
  the poles of M⁻¹ M₀ k_p, k_d, which the model's error moves;
- ``pd_gravity`` (T = G₀ − k_p e − k_d ė): K_P = diag(k_p), K_D = diag(k_d);
- ``rdac``, ``rdac_nominal``, ``sliding_mode``, ``slotine_li`` (T^n of eq.
  (2) and its variants, T = M₀ (q̈_d − μ ė) + … − k e_s, e_s = ė + μ e):
  K_P = k μ, K_D = k + M₀ μ, where k = k_a plus the robust term's gain near
  e_s = 0 (the sliding-mode boundary layer's ρ₀/ε; 0 for ε = 0, whose
  discontinuous term is a switching, not a gain; Slotine-Li's K_D = k_a).

Stiffness is the spectral radius max |λ(A)| (1/s), the rate an explicit
integrator must resolve, along the trajectory on the true arm; the loop is
unstable where max Re λ(A) > 0 (reported above :data:`GROWTH_LIMIT`).

The sampled loop
----------------
Sampled at h with a zero-order hold, T is held over the period; over it
the error is a double integrator under a constant torque, so exactly

    e_{k+1} = e_k + h ė_k − (h²/2) M⁻¹ (K_P e_k + K_D ė_k),
    ė_{k+1} = ė_k − h M⁻¹ (K_P e_k + K_D ė_k),

x_{k+1} = F x_k with F = Φ − Γ K, Φ = [[I, h I], [0, I]],
Γ = [(h²/2) M⁻¹; h M⁻¹], K = [K_P, K_D]. With a one-sample computation
delay the torque applied over period k is u_k = −K x_{k−1}: on the stacked
(x_k, u_k), x_{k+1} = Φ x_k + Γ u_k and u_{k+1} = −K x_k. The sampled loop
is stable when the spectral radius ρ(F) < 1. For one joint with K_P = 0
the eigenvalues are 1 and 1 − h K_D/m (with the delay, the roots of
z² − z + h K_D/m): stable for h K_D/m < 2 (1), the limits of RDAC's PD
part in :func:`~rsdac_drake.analysis.sampling_check.check_sampling`. A discrete
``MultibodyPlant`` reads its actuation input once per step, so a
continuous law on it is sampled at the plant's time step: the same check
applies at that h.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..baselines.classical import baseline_gains
from ..control.dynamics import ManipulatorDynamics
from ..control.params import RdacParams
from .sampling_check import PD_RATE_LIMIT, STIFFNESS_LIMIT, _times
from ..control.joints import UNITS, joints_of
from ..control.plant_facts import effort_limits_of

TDC_KINDS = ("rdac", "rdac_nominal", "sliding_mode", "slotine_li",
             "slotine_li_desired")
"""Kinds whose feedback is T^n's: −k_a e_s and M₀ μ ė."""

BASELINE_KINDS = ("idc", "pd_gravity", "sliding_mode", "slotine_li",
                  "slotine_li_desired", "rdac_nominal")
"""Kinds :func:`check_loop` covers (RDAC itself has check_stiffness and
check_sampling, which see its adaptive bounds)."""

GROWTH_LIMIT = 1.0
"""(1/s) :func:`check_loop` calls the loop unstable on the true arm when
an eigenvalue of A has a real part above this: a mode growing by e or more
per second. Slower growth is the size of the terms the linearization drops
(gravity's stiffness over the inertia, the desired motion's velocity
products; the tests find the Drake closed loop's Jacobian within 0.1 1/s
of A's slowest decay) and of a trajectory that does not stay at one pose."""

LOOP_POINTS = 41
"""Samples of the trajectory at which :func:`check_loop` looks (each a
2n × 2n eigenvalue problem)."""


# ---- the linearized loop -----------------------------------------------------
def feedback_gains(kind: str, M0: np.ndarray, params: RdacParams, *,
                   kp=None, kd=None, layer_gain: float = 0.0):
    """(K_P, K_D), the torque-level gain matrices of ``kind``'s feedback
    near e = 0 at a configuration whose nominal inertia is ``M0`` (module
    doc). ``kp``, ``kd``: the idc / pd_gravity gains (per joint);
    ``layer_gain``: the robust term's gain near e_s = 0 added to k_a."""
    n = M0.shape[0]
    if kind == "idc":
        return M0 * np.asarray(kp)[None, :], M0 * np.asarray(kd)[None, :]
    if kind == "pd_gravity":
        return np.diag(np.asarray(kp, float)), np.diag(np.asarray(kd, float))
    if kind not in TDC_KINDS:
        raise ValueError(f"feedback_gains: unknown controller kind {kind!r}")
    mu = params.per_joint("mu", n)
    k = params.per_joint("k_a", n) + float(layer_gain)
    return np.diag(k * mu), np.diag(k) + M0 * mu[None, :]


def loop_matrix(M: np.ndarray, K_P: np.ndarray, K_D: np.ndarray):
    """A = [[0, I], [−M⁻¹ K_P, −M⁻¹ K_D]], the linearized error dynamics of
    x = (e, ė) on an arm of inertia M (n × n, or stacks of them:
    (..., n, n) gives (..., 2n, 2n))."""
    n = M.shape[-1]
    A = np.zeros(M.shape[:-2] + (2 * n, 2 * n))
    A[..., :n, n:] = np.eye(n)
    A[..., n:, :n] = -np.linalg.solve(M, K_P)
    A[..., n:, n:] = -np.linalg.solve(M, K_D)
    return A


def sampled_loop_matrix(M: np.ndarray, K_P: np.ndarray, K_D: np.ndarray,
                        h: float, delay: bool = False):
    """The one-period map of the loop sampled at h with a zero-order hold
    (exact for the linearized loop, module doc): F = Φ − Γ K on
    x_k = (e_k, ė_k), or with a one-sample delay [[Φ, Γ], [−K, 0]] on
    (x_k, u_k), u_k = −K x_{k−1} the torque applied over period k. Stacks
    of matrices as :func:`loop_matrix`."""
    n = M.shape[-1]
    stack = M.shape[:-2]
    Minv = np.linalg.inv(M)
    eye = np.eye(n)
    size = 3 * n if delay else 2 * n
    F = np.zeros(stack + (size, size))
    F[..., :n, :n] = eye
    F[..., :n, n:2 * n] = h * eye
    F[..., n:2 * n, n:2 * n] = eye
    Gamma = np.concatenate([0.5 * h * h * Minv, h * Minv], axis=-2)
    K = np.concatenate([K_P, K_D], axis=-1)
    if not delay:
        F[...] -= Gamma @ K
        return F
    F[..., :2 * n, 2 * n:] = Gamma
    F[..., 2 * n:, :2 * n] = -K
    return F


def spectral_radius(matrix: np.ndarray):
    """max |λ| of a matrix (or of each of a stack)."""
    return np.max(np.abs(np.linalg.eigvals(matrix)), axis=-1)


@dataclasses.dataclass
class LoopCheck:
    """The linearized loop of one controller along the trajectory, on the
    true arm (module doc).

    - ``stiffness``: max |λ(A)| (1/s), the largest along the trajectory,
      ``everywhere_rate`` the same without the robust term's gain near
      e_s = 0 (the part that acts at every error); ``stiff`` above
      :data:`~rsdac_drake.analysis.sampling_check.STIFFNESS_LIMIT`, or
      ``everywhere_rate`` above
      :data:`~rsdac_drake.analysis.sampling_check.PD_RATE_LIMIT`;
    - ``max_real``: the largest Re λ(A) (1/s): > 0 is a loop unstable on the
      true arm (``stable_on_true`` False) when above
      :data:`GROWTH_LIMIT`, at ``time``;
    - ``sample_period``: h when sampled (its own sample_period or a discrete
      plant's step), else None; ``sampled_radius`` ρ(F) at the worst sample
      (stable, ``sampled_stable``, when ρ(F) ≤ e^(h GROWTH_LIMIT), the
      continuous check's tolerance per period), ``max_sample_period`` the
      largest h that passes;
    - ``gain_scale_limit``: the largest factor on the controller's k_a (the
      gain rule's input) that passes every check (None when all pass as
      they are and no factor is needed);
    - ``warning``: None, or what is wrong and the remedy.
    """

    kind: str
    stiffness: float
    everywhere_rate: float
    stiff: bool
    max_real: float
    stable_on_true: bool
    time: float
    sample_period: float | None
    computation_delay: bool
    sampled_radius: float | None
    sampled_stable: bool | None
    max_sample_period: float | None
    gain_scale_limit: float | None
    warning: str | None

    @property
    def failure(self) -> str | None:
        """Which check failed: "unstable on the true arm", "sampled loop
        unstable", "stiff", or None."""
        if not self.stable_on_true:
            return "unstable on the true arm"
        if self.sampled_stable is False:
            return "sampled loop unstable"
        if self.stiff and self.sample_period is None:
            return "stiff"
        return None

    def summary(self) -> str:
        text = (f"{self.kind}: stiffness {self.stiffness:.3g} 1/s, max Re λ "
                f"{self.max_real:.3g} 1/s on the true arm")
        if self.sample_period is not None:
            text += (f"; sampled at {self.sample_period * 1e3:g} ms: "
                     f"ρ(F) = {self.sampled_radius:.3g}")
        return text


def _poses(trajectory, duration, num_points):
    times = _times(trajectory, duration, num_points)
    return times, [np.asarray(trajectory.eval(float(t))[0], dtype=float)
                   for t in times]


class _Loop:
    """The loop's matrices along the trajectory (stacked over its samples)
    for a factor on k_a."""

    def __init__(self, kind, nominal_plant, true, params, poses, q_ref,
                 layer_gain, kp=None, kd=None):
        nominal = ManipulatorDynamics(nominal_plant)
        self.kind = kind
        self.own = (kp, kd)
        self.params = params
        self.q_ref = q_ref
        self.layer_gain = layer_gain
        self.M0 = np.array([nominal.mass_matrix(q) for q in poses])
        self.M = np.array([true.mass_matrix(q) for q in poses])
        self.nominal_plant = nominal_plant
        self._cache = {}

    def gains(self, scale: float, layer: bool = True):
        """Stacked (K_P, K_D) at ``scale`` × k_a (or × kp and kd, for
        idc / pd_gravity with gains of their own)."""
        key = (scale, layer)
        if key not in self._cache:
            params = dataclasses.replace(
                self.params, k_a=np.asarray(self.params.k_a, float) * scale)
            kp = kd = None
            if self.kind in ("idc", "pd_gravity"):
                own = [None if g is None else scale * np.asarray(g, float)
                       for g in self.own]
                kp, kd = baseline_gains(self.kind, self.nominal_plant,
                                        params, self.q_ref, *own)
            pairs = [feedback_gains(self.kind, M0, params, kp=kp, kd=kd,
                                    layer_gain=self.layer_gain * scale
                                    if layer else 0.0) for M0 in self.M0]
            self._cache[key] = (np.array([p[0] for p in pairs]),
                                np.array([p[1] for p in pairs]))
        return self._cache[key]

    def _eigenvalues(self, scale, layer=True):
        return np.linalg.eigvals(loop_matrix(self.M, *self.gains(scale,
                                                                 layer)))

    def continuous(self, scale):
        """(stiffness, everywhere rate, max Re λ), each per sample."""
        eig = self._eigenvalues(scale)
        rate = (np.max(np.abs(self._eigenvalues(scale, layer=False)),
                       axis=1) if self.layer_gain else None)
        radius = np.max(np.abs(eig), axis=1)
        return radius, radius if rate is None else rate, np.max(
            eig.real, axis=1)

    def sampled(self, scale, h, delay):
        """ρ(F) per sample."""
        return spectral_radius(sampled_loop_matrix(
            self.M, *self.gains(scale), h, delay))


def _largest_passing(passes, start: float, grow: float = 2.0,
                     cap: float = 1e6) -> float:
    """The largest x in (0, cap] with passes(x) (assumed monotone: passes
    below a threshold), by doubling then bisection from ``start``."""
    low, high = 0.0, start
    while passes(high) and high < cap:
        low, high = high, grow * high
    if low >= cap:
        return cap
    for _ in range(30):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if passes(middle) else (low, middle)
    return low


def check_loop(kind: str, nominal_plant, params: RdacParams, trajectory, *,
               true_plant, true_context=None, q_ref=None,
               sample_period: float | None = None,
               computation_delay: bool = False,
               sliding_bound=None, boundary_layer: float = 0.0,
               duration: float | None = None,
               num_points: int = LOOP_POINTS,
               plant_time_step: float = 0.0, kp=None,
               kd=None) -> LoopCheck:
    """The linearized loop of a controller of ``kind`` (module doc) built
    as the scenario runner builds it (idc and pd_gravity with their own
    ``kp``, ``kd``, else the matched-pole gains at ``q_ref``, default
    q_d(0)), on ``true_plant``,
    along ``trajectory``: stiffness, stability on the true arm, and the
    sampled loop's stability at ``sample_period`` (or, for a continuous
    controller, at a discrete plant's ``plant_time_step``).
    ``sliding_bound``, ``boundary_layer``: the sliding-mode term's ρ
    coefficients and ε (its gain near e_s = 0 is ρ₀/ε)."""
    if kind not in BASELINE_KINDS:
        raise ValueError(f"check_loop: kind must be one of "
                         f"{', '.join(BASELINE_KINDS)}; got {kind!r}")
    true = ManipulatorDynamics(true_plant, true_context)
    times, poses = _poses(trajectory, duration, num_points)
    if q_ref is None:
        q_ref = poses[0]
    layer_gain = 0.0
    if kind == "sliding_mode" and boundary_layer > 0.0:
        rho = np.atleast_1d(np.asarray(
            [30.0] if sliding_bound is None else sliding_bound, float))
        layer_gain = float(rho[0]) / float(boundary_layer)
    loop = _Loop(kind, nominal_plant, true, params, poses, q_ref, layer_gain,
                 kp, kd)
    radius, rate, real = loop.continuous(1.0)
    h = sample_period if sample_period else (plant_time_step or None)
    worst = int(np.argmax(real)) if np.max(real) > GROWTH_LIMIT else int(
        np.argmax(radius))
    stable_true = bool(np.max(real) <= GROWTH_LIMIT)
    stiff = bool(np.max(radius) > STIFFNESS_LIMIT
                 or np.max(rate) > PD_RATE_LIMIT)
    sampled_radius = sampled_stable = max_h = None
    delay = bool(computation_delay) and bool(sample_period)
    def sampled_passes(period, scale=1.0):
        # A mode growing slower than GROWTH_LIMIT (the continuous check's
        # tolerance) grows by less than e^(GROWTH_LIMIT h) per period.
        return float(np.max(loop.sampled(scale, period, delay))) <= np.exp(
            GROWTH_LIMIT * period)

    if h:
        rho_f = loop.sampled(1.0, h, delay)
        sampled_radius = float(np.max(rho_f))
        sampled_stable = sampled_passes(h)
        max_h = _largest_passing(sampled_passes, h, cap=1.0)

    def passes(scale):
        r, e, re = loop.continuous(scale)
        ok = np.max(re) <= GROWTH_LIMIT
        if h:
            ok = ok and sampled_passes(h, scale)
        elif not sample_period:
            ok = ok and np.max(r) <= STIFFNESS_LIMIT and \
                np.max(e) <= PD_RATE_LIMIT
        return bool(ok)
    fails = (not stable_true) or (h and not sampled_stable) or (
        not h and stiff)
    # IDC's instability on the true arm comes from the spread of its
    # per-joint gains, which a factor on k_a keeps (module doc, and
    # docs/comparison.md): no factor is offered for it.
    scale_limit = (_largest_passing(passes, 0.5, grow=1.25) if fails and not
                   (kind == "idc" and not stable_true) else None)
    warning = _loop_warning(kind, times[worst], radius, rate, real, stiff,
                            stable_true, h, sample_period, sampled_radius,
                            sampled_stable, max_h, scale_limit, params,
                            delay, own=kp is not None or kd is not None)
    if warning is None and kind == "sliding_mode" and not h and not (
            boundary_layer > 0.0):
        warning = SWITCHING_WARNING
    return LoopCheck(
        kind=kind, stiffness=float(np.max(radius)),
        everywhere_rate=float(np.max(rate)), stiff=stiff,
        max_real=float(np.max(real)), stable_on_true=stable_true,
        time=float(times[worst]), sample_period=h,
        computation_delay=delay, sampled_radius=sampled_radius,
        sampled_stable=sampled_stable, max_sample_period=max_h,
        gain_scale_limit=scale_limit, warning=warning)


SWITCHING_WARNING = (
    "the continuous sliding_mode loop switches at e_s = 0 "
    "(sliding_boundary_layer 0): on the continuous plant it chatters, and "
    "the integrator's steps shrink to the chattering (hundreds of thousands "
    "per simulated second, minutes of CPU each), with no bound on the "
    "cost. Remedy: run it sampled (sample_period: 0.001, as the default "
    "controller list does), or give it a boundary layer "
    "(sliding_boundary_layer > 0)")
"""The warning of :func:`check_loop` for the discontinuous sliding-mode law
in continuous time (measured on the two-link comparison arm: 160,000 RK3
steps in its first 0.4 s, docs/warnings.md)."""


def _loop_warning(kind, t, radius, rate, real, stiff, stable_true, h,
                  own_period, sampled_radius, sampled_stable, max_h,
                  scale_limit, params, delay, own=False):
    k_a = float(np.max(np.asarray(params.k_a, float)))
    remedy = ("" if not scale_limit else
              f" Remedy: give this controller its own gains with k_a ≤ "
              f"{scale_limit * k_a:.3g} (its gains follow k_a: "
              "docs/comparison.md)")
    if own and scale_limit:
        remedy = (f" Remedy: scale its kp and kd by at most "
                  f"{scale_limit:.3g}")
    if not stable_true:
        if kind == "idc" and own:
            remedy = (" Gains that differ from joint to joint, acting "
                      "through M⁻¹M₀, can destabilize; equal kp and kd on "
                      "every joint are stable for any inertia error "
                      "(docs/comparison.md)")
        elif kind == "idc":
            remedy = (
                " No k_a or μ fixes it: the matched-pole gains follow each "
                "joint's nominal inertia, and gains that differ from joint "
                "to joint, acting through M⁻¹M₀, can destabilize; equal "
                "gains on every joint are stable for any inertia error "
                "(from Python: per-joint k_a,i = k_a m_i / max m, "
                "docs/comparison.md). A comparison with idc on this arm "
                "reflects its gain rule")
        return (f"the {kind} loop is unstable on the true robot: its "
                f"linearized error dynamics have an eigenvalue with real "
                f"part {np.max(real):.3g} 1/s (t = {t:g} s); " +
                ("its gains place poles on the nominal model" if own else
                 "the gain rule matches poles on the nominal model") +
                ", and the true arm's inertia moves them." + remedy)
    if h and not sampled_stable:
        how = (f"sampled at h = {h * 1e3:g} ms" if own_period else
               f"on the discrete plant (time_step {h:g} s), which holds "
               "the continuous law's torque over each step")
        fix = (f"sample faster (h < {max_h * 1e3:.3g} ms) or lower k_a"
               if own_period else
               f"a smaller time_step (< {max_h:.3g} s), or lower k_a")
        return (f"the {kind} loop {how} is unstable: the one-period map's "
                f"spectral radius is {sampled_radius:.3g} > 1"
                f"{' (with the one-sample delay)' if delay else ''}. "
                f"Remedy: {fix}." + remedy.replace(" Remedy:", " Or:"))
    if stiff and not h:
        return (f"the continuous {kind} loop will be stiff: its fastest "
                f"rate is {np.max(radius):.3g} 1/s (at every error "
                f"{np.max(rate):.3g} 1/s; warnings above "
                f"{STIFFNESS_LIMIT:.3g} and {PD_RATE_LIMIT:.3g}); an "
                "explicit integrator will take tiny steps. Remedy: run it "
                f"sampled (sample_period), or lower k_a." +
                remedy.replace(" Remedy:", ""))
    return None


# ---- the torque the controller asks for ----------------------------------------
@dataclasses.dataclass
class TorqueDemand:
    """The torque a controller asks for at t = 0, per joint: the
    feedforward M₀ q̈_d + C₀ q̇_d + G₀ plus its feedback K_P e(0) on the
    initial error (ė(0) = 0) plus, for the sliding-mode term, its bound
    ρ(‖x_e(0)‖) on every joint (the term's components reach it); against
    the true model's effort limits."""

    torque: np.ndarray
    limits: np.ndarray
    joint: str | None
    warning: str | None


def check_torque_demand(kind: str, nominal_plant, params: RdacParams,
                        trajectory, *, true_plant, initial_error=None,
                        q_ref=None, sliding_bound=None, kp=None,
                        kd=None, torque_limits=False) -> TorqueDemand:
    """:class:`TorqueDemand` of a controller of ``kind`` at t = 0 (idc and
    pd_gravity with their own ``kp``, ``kd``, else the matched ones).
    ``torque_limits``: the run already clips the torque at the effort limits
    (the remedy then suggests what is left)."""
    n = nominal_plant.num_velocities()
    nominal = ManipulatorDynamics(nominal_plant)
    q_d, v_d, a_d = (np.asarray(x, float) for x in trajectory.eval(0.0))
    e0 = np.zeros(n) if initial_error is None else np.asarray(
        initial_error, float)
    tau = np.abs(nominal.manipulator_torque(q_d, v_d, v_d, a_d))
    if kind != "rdac" and np.any(e0):
        q_ref = q_d if q_ref is None else q_ref
        if kind in ("idc", "pd_gravity"):
            kp, kd = baseline_gains(kind, nominal_plant, params, q_ref, kp,
                                    kd)
        K_P, _ = feedback_gains(kind, nominal.mass_matrix(q_d + e0), params,
                                kp=kp, kd=kd)
        tau = tau + np.abs(K_P @ e0)
    elif kind == "rdac" and np.any(e0):
        K_P, _ = feedback_gains(kind, nominal.mass_matrix(q_d), params)
        tau = tau + np.abs(K_P @ e0)
    if kind == "sliding_mode":
        rho = np.atleast_1d(np.asarray(
            [30.0] if sliding_bound is None else sliding_bound, float))
        x_e = float(np.linalg.norm(e0))
        tau = tau + float(rho @ x_e ** np.arange(rho.size, dtype=float))
    limits = effort_limits_of(true_plant)
    over = tau > limits
    joint = warning = None
    if np.any(over):
        i = int(np.argmax(np.where(over, tau / limits, 0.0)))
        joint = joints_of(true_plant)[i]
        unit = joint.effort_unit
        joint = joint.name
        warning = (f"the controller asks for {tau[i]:.3g} {unit} on joint '{joint}' at "
                   f"t = 0 (feedforward plus feedback on the initial error"
                   f"{' plus the sliding bound' if kind == 'sliding_mode' else ''}"
                   f"), above its effort limit {limits[i]:.3g} {unit}. " +
                   ("The run clips it at the limit (uncertainty.torque_"
                    "limits: true), so the arm starts saturated. Remedy: a "
                    "smaller initial_error or lower gains"
                    if torque_limits else
                    "Remedy: a smaller initial_error, lower gains, or "
                    "uncertainty.torque_limits: true to clip as a drive does"))
    return TorqueDemand(torque=tau, limits=limits, joint=joint,
                        warning=warning)


# ---- the desired trajectory against the robot's limits -------------------------
@dataclasses.dataclass
class LimitViolation:
    """The first instant a desired quantity leaves a joint's limit, and its
    worst value. ``quantity``: "position" (q_d), "velocity" (q̇_d) or
    "feedforward torque" (M₀ q̈_d + C₀ q̇_d + G₀)."""

    quantity: str
    joint: str
    time: float
    value: float
    limit: float
    worst_time: float
    worst_value: float
    joint_type: str = "revolute"

    @property
    def message(self) -> str:
        unit = UNITS[self.joint_type][("position", "velocity",
                                       "feedforward torque").index(
                                           self.quantity)]
        desired = {"position": "q_d", "velocity": "q̇_d",
                   "feedforward torque": "the feedforward torque "
                   "M₀q̈_d + C₀q̇_d + G₀"}[self.quantity]
        return (f"{desired} of joint '{self.joint}' leaves its "
                f"{self.quantity} limit {self.limit:.4g} {unit} at t = "
                f"{self.time:.4g} s ({self.value:.4g} {unit}; worst "
                f"{self.worst_value:.4g} {unit} at t = "
                f"{self.worst_time:.4g} s)")


TRAJECTORY_STEP = 1e-3
"""(s) The spacing of the samples :func:`check_trajectory_limits` takes
(at least 1001 and at most 5001 over the run: 2 ms over 10 s, where a
2.5 Hz sinusoid's peak is missed by at most 1 − cos(π/200) ≈ 1e-4 of its
amplitude)."""


def trajectory_samples(duration: float) -> np.ndarray:
    count = int(np.clip(np.ceil(duration / TRAJECTORY_STEP) + 1, 1001,
                        5001))
    return np.linspace(0.0, float(duration), count)


def check_trajectory_limits(trajectory, true_plant, nominal_plant,
                            duration: float) -> list[LimitViolation]:
    """q_d and q̇_d against ``true_plant``'s joint position and velocity
    limits, and M₀ q̈_d + C₀ q̇_d + G₀ (``nominal_plant``) against its
    effort limits, at :func:`trajectory_samples` over [0, duration]. One
    :class:`LimitViolation` per (quantity, joint) that leaves its limit."""
    times = trajectory_samples(duration)
    n = true_plant.num_velocities()
    nominal = ManipulatorDynamics(nominal_plant)
    q = np.empty((times.size, n))
    v = np.empty((times.size, n))
    tau = np.empty((times.size, n))
    for k, t in enumerate(times):
        q_d, v_d, a_d = (np.asarray(x, float) for x in trajectory.eval(t))
        q[k], v[k] = q_d, v_d
        tau[k] = nominal.manipulator_torque(q_d, v_d, v_d, a_d)
    joints = joints_of(true_plant)
    checks = (
        ("position", q, true_plant.GetPositionLowerLimits(),
         true_plant.GetPositionUpperLimits()),
        ("velocity", v, true_plant.GetVelocityLowerLimits(),
         true_plant.GetVelocityUpperLimits()),
        ("feedforward torque", tau, -effort_limits_of(true_plant),
         effort_limits_of(true_plant)))
    found = []
    for quantity, values, lower, upper in checks:
        for j in range(n):
            excess = np.maximum(lower[j] - values[:, j],
                                values[:, j] - upper[j])
            if not np.any(excess > 0.0):
                continue
            first = int(np.argmax(excess > 0.0))
            worst = int(np.argmax(excess))
            above = values[first, j] > upper[j]
            found.append(LimitViolation(
                quantity, joints[j].name, float(times[first]),
                float(values[first, j]),
                float(upper[j] if above else lower[j]),
                float(times[worst]), float(values[worst, j]),
                joints[j].type))
    return found
