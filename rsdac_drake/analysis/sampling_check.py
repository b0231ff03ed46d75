"""Design rules before a run: is a sampled RDAC loop inside its stable
region, and is a continuous one stiff? (docs/sampled.md, docs/warnings.md)

Both checks look at the same numbers along the desired trajectory, before
any simulation:

- m(t) = λ_min(M₀(q_d(t))), the smallest inertia of the nominal model (the
  joint-space direction the torque moves fastest);
- Φ̂ = (φ̂_r, φ̂_u) at the largest gains the bounds may reach: where they
  cover the uncertainty d = max ‖ΔR_r + T_u‖ they estimate, φ̂_r + φ̂_u = d,
  split as the σ-leakage levels of eqs. (7), (8) (ĝ = Rᵀ ‖e_s‖ / ω, so in
  proportion to 1/ω_r, 1/ω_u). On the demo and on a light three-link arm
  the adapted bounds settle within a factor 1.5 of that level;
- ξ_min, the smallest ξ(t) = α e^(−βt) of the run.

:func:`check_sampling` computes, for a sample period h, the sampled loop's
discrete gain h (k_a + Φ̂²/ξ) / m (the paper's law chatters above 2), the
gain of the chattering-adaptation loop h (1/ω_r + 1/ω_u) / (2 m) (the bounds
run away above 1), and what the sampled controller's remedy leaves of
them: the dead zone (the default) caps the adaptation loop's gain at
L* < 1, so the PD part's gain h k_a / m decides (and where that alone
overshoots, the gain its safety net, the boundary layer, leaves); the
sampling-aware boundary layer caps the torque loop's gain.
:func:`check_stiffness` computes the continuous law's stiffness (k_a + Φ̂²/ξ) / m, the rate an explicit
integrator must resolve. Each returns a verdict and, outside the safe
region, a warning that names the remedy. The other controller kinds get the
same questions from :mod:`rsdac_drake.analysis.prerun_checks`, which also checks the
desired trajectory against the robot's limits.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from ..control.plant_facts import joint_damping
from ..control.controller import check_nominal_plant
from ..control.dynamics import ManipulatorDynamics
from ..control.law import pd_loop_limit, sampled_loop_gain, sampling_remedy_mode
from ..control.params import RdacParams

DEFAULT_MODEL_ERROR = 0.5
"""Without a true plant or an ``uncertainty_bound``, the uncertainty is
taken as this fraction of the nominal model's torque along the trajectory:
eq. (4) at e = 0 is Y(q_d, q̇_d, q̈_d)(θ − θ₀), linear in the parameters, so
a true arm whose every inertial parameter is off by 50 % has exactly
‖ΔR_r‖ = 0.5 ‖M₀ q̈_d + C₀ q̇_d + G₀‖ (the paper's Remark 1 puts θ₀ in the
middle of each parameter's range)."""

STIFFNESS_LIMIT = 1.5e5
"""(1/s) The stiffness (k_a + Φ̂²/ξ)/λ_min(M₀) above which
:func:`check_stiffness` warns. Measured with the default integrator (RK3,
accuracy 1e-4): the two-link demo (7.8e4 1/s by this estimate) takes 1,100
steps per simulated second, about what the sampled controller at 1 kHz
takes (1,000 to 3,000), and two_link_large_disturbance (1.5e5) 1,260;
two_link_fast (4.6e5) takes 8,200, and a light three-link arm without
rotor inertia (3.1e5) 2,540 over 10 s, growing as its bounds grow. The
robust term's part is the rate at e_s = 0, which a loop whose e_s stays
outside its boundary layer does not see: a warning, not a step count."""

PD_RATE_LIMIT = 5.0e3
"""(1/s) The PD part's rate k_a/λ_min(M₀) above which :func:`check_stiffness`
warns whatever the bounds: unlike the robust term it acts everywhere. A
user's three-link arm with a 0.3 kg, 0.2 m last link (λ_min(M₀) = 1.4e-3
kg m², k_a = 20: 1.5e4 1/s) takes 23,700 steps per simulated second."""


@dataclasses.dataclass
class _Along:
    """The trajectory's numbers: times, m(t), d(t)."""

    times: np.ndarray
    inertia_min: np.ndarray       # λ_min(M₀(q_d))
    true_inertia_min: np.ndarray  # λ_min(M(q_d)) of the true arm, or M₀'s
    uncertainty: np.ndarray


def _times(trajectory, duration, num_points):
    """[0, duration] (a run starts at t = 0), by default up to the
    trajectory's end or 10 s."""
    if duration is None:
        end = getattr(trajectory, "end_time", None)
        duration = float(end) if end is not None and end > 0.0 else 10.0
    if not (np.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration must be finite and > 0; got {duration!r}")
    if int(num_points) < 2:
        raise ValueError(f"num_points must be >= 2; got {num_points!r}")
    return np.linspace(0.0, float(duration), int(num_points))


def _along(who, nominal_plant, trajectory, duration, num_points,
           uncertainty_bound, true_plant, true_context, uncertainty,
           model_error) -> _Along:
    check_nominal_plant(nominal_plant, who)
    n = nominal_plant.num_velocities()
    if getattr(trajectory, "num_joints", n) != n:
        raise ValueError(f"{who}: the trajectory has "
                         f"{trajectory.num_joints} joints, the plant {n}")
    times = _times(trajectory, duration, num_points)
    nominal = ManipulatorDynamics(nominal_plant)
    true = None
    if true_plant is not None:
        if (not isinstance(true_plant, MultibodyPlant)
                or true_plant.num_velocities() != n):
            raise ValueError(f"{who}: true_plant must be a finalized "
                             f"MultibodyPlant with {n} velocities")
        true = ManipulatorDynamics(true_plant, true_context)
        damping = joint_damping(true_plant)
    m = np.empty(times.size)
    m_true = np.empty(times.size)
    d = np.empty(times.size)
    for k, t in enumerate(times):
        q_d, v_d, a_d = (np.asarray(x, dtype=float)
                         for x in trajectory.eval(float(t)))
        m[k] = np.linalg.eigvalsh(nominal.mass_matrix(q_d))[0]
        m_true[k] = (m[k] if true is None else
                     np.linalg.eigvalsh(true.mass_matrix(q_d))[0])
        if uncertainty_bound is not None:
            continue
        tau0 = nominal.manipulator_torque(q_d, v_d, v_d, a_d)
        if true is None:
            d[k] = model_error * np.linalg.norm(tau0)
            continue
        # Eq. (4) at e = 0 plus T_u at the desired motion.
        delta = true.manipulator_torque(q_d, v_d, v_d, a_d) - tau0
        delta = delta + damping * v_d
        if uncertainty is not None:
            delta = delta + uncertainty.T_u(float(t), v_d)
        d[k] = np.linalg.norm(delta)
    if uncertainty_bound is not None:
        value = float(uncertainty_bound)
        if not (np.isfinite(value) and value >= 0.0):
            raise ValueError(f"{who}: uncertainty_bound must be finite and "
                             f">= 0 (N m); got {uncertainty_bound!r}")
        d[:] = value
    return _Along(times, m, m_true, d)


def _largest_bounds(params: RdacParams, d_max: float):
    """(φ̂_r, φ̂_u) when the bounds cover the uncertainty they estimate,
    φ̂_r + φ̂_u = d_max, split as their σ-leakage levels (ĝ = R ‖e_s‖/ω:
    in proportion to 1/ω_r and 1/ω_u), and at least their initial values
    (at x_e = 0)."""
    w_r, w_u = 1.0 / float(params.omega_r), 1.0 / float(params.omega_u)
    phi_r = max(float(params.a_hat_initial[0]), d_max * w_r / (w_r + w_u))
    phi_u = max(float(params.b_hat_initial[0]), d_max * w_u / (w_r + w_u))
    return phi_r, phi_u


def _smallest_xi(params: RdacParams, times: np.ndarray) -> float:
    return params.xi(float(times[-1]))


@dataclasses.dataclass
class SamplingCheck:
    """Whether a sampled RDAC loop is inside its stable region.

    Gains are along the trajectory at the largest bounds (``phi_hat``),
    reported at the worst sample (``time``), where the nominal model's
    smallest inertia is ``inertia_min`` = λ_min(M₀(q_d)) and the true arm's
    ``true_inertia_min`` (the nominal one when no true plant was given):
    the loop's physical gains are set by the true inertia m.

    - ``pd_gain`` = h k_a / m: the PD part's discrete gain.
    - ``paper_gain`` = h (k_a + (φ̂_r² + φ̂_u²)/ξ_min) / m: the paper's
      sampled law near e_s = 0. Above the limit (2; 1 with a one-sample
      delay) it chatters at the sample rate.
    - ``adaptation_loop_gain`` = h (1/ω_r + 1/ω_u) / (2 m) (twice that with
      a delay), the largest along the trajectory: how much a chattering
      loop raises its own bounds (a sampled signum term of size Φ̂ leaves
      ‖e_s‖ ≈ h Φ̂ / (2 m), which eqs. (7), (8) turn into
      Φ̂ ≈ (1/ω_r + 1/ω_u) ‖e_s‖). Above 1 the bounds run away.
    - ``discrete_gain``: the gain that decides. With the boundary layer
      (``"boundary_layer"``) the loop is capped at
      min(paper_gain, max(ρ, h k_a/m₀ + ρ/2) m₀/m) (ρ = 1, ½ with a delay),
      stable below the limit. With the dead zone (``sampling_remedy`` True
      or ``"dead_zone"``) the chattering can raise the bounds by a loop
      gain of at most L* < 1 (:func:`~rsdac_drake.control.law.chatter_loop_gain`),
      so the deciding gain is the PD part's, pd_gain, stable below the
      limit; where the PD part alone overshoots (h k_a/m₀ > ρ) the dead
      zone's safety net, the boundary layer, caps it as above. Without a remedy, the paper's law is stable
      where it does not chatter, and where it chatters only if the
      chattering does not feed the bounds (then the deciding gain is
      adaptation_loop_gain, limit 1).
    - ``margin``: the limit over the deciding gain (> 1 inside the region).
    - ``max_sample_period``: the largest h that passes the same check.
    - ``warning``: None inside the region, else what is wrong and the remedy.
    """

    sample_period: float
    sampling_remedy: str | None
    computation_delay: bool
    inertia_min: float
    true_inertia_min: float
    time: float
    uncertainty_bound: float
    phi_hat: tuple
    xi_min: float
    pd_gain: float
    paper_gain: float
    adaptation_loop_gain: float
    discrete_gain: float
    chatters: bool
    stable: bool
    margin: float
    max_sample_period: float
    warning: str | None

    def summary(self) -> str:
        verdict = "stable" if self.stable else "UNSTABLE"
        law = {None: "paper's law", "dead_zone": "dead zone",
               "boundary_layer": "sampling-aware boundary layer"}[
                   self.sampling_remedy]
        return (f"sampled at h = {self.sample_period * 1e3:g} ms ({law}): "
                f"{verdict}, margin {self.margin:.2f}; discrete gain "
                f"{self.discrete_gain:.3g} (PD {self.pd_gain:.3g}, paper "
                f"{self.paper_gain:.3g}), adaptation loop gain "
                f"{self.adaptation_loop_gain:.3g}; λ_min(M₀) = "
                f"{self.inertia_min:.3g} kg m² at t = {self.time:g} s; "
                f"largest h that passes {self.max_sample_period * 1e3:.3g} "
                "ms")


def _check_params(who: str, params) -> None:
    if not isinstance(params, RdacParams):
        raise ValueError(f"{who}: params must be an RdacParams; got "
                         f"{type(params).__name__}")


def _loop_constants(who, nominal_plant, params, trajectory, duration,
                    num_points, uncertainty_bound, true_plant, true_context,
                    uncertainty, model_error):
    """What both checks read along the trajectory: (along, d_max,
    (φ̂_r, φ̂_u) at the largest bounds, ξ_min, the largest k_a)."""
    along = _along(who, nominal_plant, trajectory, duration, num_points,
                   uncertainty_bound, true_plant, true_context, uncertainty,
                   model_error)
    d_max = float(np.max(along.uncertainty))
    k_a = float(np.max(params.per_joint("k_a",
                                        nominal_plant.num_velocities())))
    return (along, d_max, _largest_bounds(params, d_max),
            _smallest_xi(params, along.times), k_a)


def _sampled_gains(h, k_a, m0, mt, phi2_over_xi, inv_omega_sum, remedy,
                   delay):
    """The gains along the trajectory (arrays over its samples) for period
    h: m0 the nominal smallest inertia, mt the true one."""
    limit = pd_loop_limit(delay)
    pd = h * k_a / mt
    with np.errstate(invalid="ignore"):
        paper = h * (k_a + phi2_over_xi) / mt
    # A chattering sampled signum term of size Φ̂ leaves ‖e_s‖ ≈ h Φ̂/(2m)
    # (about twice that with a one-sample delay).
    loop = (2.0 if delay else 1.0) * h * inv_omega_sum / (2.0 * mt)
    if remedy is not None:
        rho = sampled_loop_gain(delay)
        capped = np.maximum(rho, h * k_a / m0 + 0.5 * rho) * m0 / mt
        deciding = np.minimum(paper, capped)
        if remedy == "dead_zone":
            # The adaptation loop is capped at L* < 1: the PD part decides,
            # and where it alone overshoots (h k_a/m₀ > ρ) the boundary
            # layer takes over (the safety net).
            deciding = np.where(h * k_a / m0 > rho, deciding, pd)
        return pd, paper, loop, deciding, limit
    return pd, paper, loop, None, limit


def _verdict(gains, remedy):
    """(index, deciding gain, limit, chatters, stable) of the worst sample."""
    pd, paper, loop, deciding, limit = gains
    if remedy is not None:
        k = int(np.argmax(deciding))
        g = float(deciding[k])
        # The dead zone leaves the paper's torque: it chatters as that does.
        chatters = bool(paper[k] >= limit) if remedy == "dead_zone" else (
            g >= limit)
        return k, g, limit, chatters, g < limit
    chatter = paper >= limit
    # Where it does not chatter the loop is linear and stable; where it
    # does, the bounds run away if the chattering feeds them (loop ≥ 1).
    score = np.where(chatter, loop / 1.0, paper / limit)
    k = int(np.argmax(score))
    if chatter[k]:
        return k, float(loop[k]), 1.0, True, bool(loop[k] < 1.0)
    return k, float(paper[k]), limit, False, True


def check_sampling(nominal_plant: MultibodyPlant, params: RdacParams,
                   sample_period: float, trajectory, *,
                   sampling_remedy: bool | str = True,
                   computation_delay: bool = False,
                   duration: float | None = None, num_points: int = 200,
                   uncertainty_bound: float | None = None,
                   true_plant: MultibodyPlant | None = None,
                   true_context=None, uncertainty=None,
                   model_error: float = DEFAULT_MODEL_ERROR
                   ) -> SamplingCheck:
    """Whether ``RobustAdaptiveController(nominal_plant, params,
    sample_period=h, sampling_remedy=...)`` is inside its stable region on
    ``trajectory``, and with what margin (:class:`SamplingCheck`).

    Args:
        nominal_plant: the controller's model (M₀).
        params: the design parameters.
        sample_period: h (s).
        trajectory: the desired trajectory (``eval(t) -> (q_d, q̇_d, q̈_d)``).
        sampling_remedy: check the controller with this remedy (as
            ``RobustAdaptiveController`` takes it: True, the default, for
            the dead zone, ``"dead_zone"``, ``"boundary_layer"``, or False
            for the paper's law as is).
        computation_delay: check the loop with a one-sample delay (its
            stability limit is 1 instead of 2).
        duration: the span checked (s); default the trajectory's own span,
            or 10 s.
        num_points: samples of the trajectory.
        uncertainty_bound: d, a bound on ‖ΔR_r + T_u‖ (N m), if known.
        true_plant, true_context, uncertainty: the true robot (and its
            :class:`~rsdac_drake.sim.uncertainty.UnstructuredUncertainty`), if
            known (a simulation): then d is eq. (4) at e = 0 plus its joint
            damping and T_u, along the trajectory.
        model_error: else d = this fraction of ‖M₀ q̈_d + C₀ q̇_d + G₀‖
            (:data:`DEFAULT_MODEL_ERROR`).

    The numbers are estimates from a one-joint model of the sampled loop
    (docs/sampled.md): trust the verdict far from a limit, and confirm a
    margin near 1 by simulating.
    """
    who = "check_sampling"
    _check_params(who, params)
    h = sample_period
    if (isinstance(h, bool) or not isinstance(h, (int, float))
            or not np.isfinite(h) or h <= 0.0):
        raise ValueError(f"{who}: sample_period must be a finite number > 0 "
                         f"(seconds); got {h!r}")
    h = float(h)
    along, d_max, (phi_r, phi_u), xi_min, k_a = _loop_constants(
        who, nominal_plant, params, trajectory, duration, num_points,
        uncertainty_bound, true_plant, true_context, uncertainty,
        model_error)
    phi2 = phi_r * phi_r + phi_u * phi_u
    phi2_over_xi = np.inf if xi_min == 0.0 and phi2 > 0.0 else (
        0.0 if phi2 == 0.0 else phi2 / xi_min)
    inv_omega_sum = 1.0 / params.omega_r + 1.0 / params.omega_u
    remedy = sampling_remedy_mode(sampling_remedy, who)
    delay = bool(computation_delay)
    m0, mt = along.inertia_min, along.true_inertia_min

    def evaluate(period):
        gains = _sampled_gains(period, k_a, m0, mt, phi2_over_xi,
                               inv_omega_sum, remedy, delay)
        return gains, _verdict(gains, remedy)

    (pd_all, paper_all, loop_all, _, _), (index, deciding, limit, chatters,
                                           stable) = evaluate(h)
    margin = limit / deciding if deciding > 0.0 else np.inf
    pd = float(pd_all[index])
    paper = float(paper_all[index])
    loop = float(np.max(loop_all))
    m = float(m0[index])

    # The largest passing h, by bisection (every gain grows with h).
    def passes(period):
        return evaluate(period)[1][4]
    low, high = 0.0, h
    while passes(high) and high < 1.0:
        low, high = high, 2.0 * high
    for _ in range(60):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if passes(middle) else (low, middle)
    max_period = low

    warning = None
    if not stable:
        if remedy is not None:
            what = ("dead zone" if remedy == "dead_zone"
                    else "boundary layer")
            warning = (
                f"the sampled loop at h = {h * 1e3:g} ms is unstable even "
                f"with its {what}: the PD part alone has discrete "
                f"gain h k_a / λ_min(M₀) = {pd:.3g} (λ_min(M₀) = {m:.3g} "
                f"kg m² at t = {along.times[index]:g} s). Remedy: sample "
                f"faster (h ≤ {max_period * 1e3:.3g} ms) or lower k_a")
        else:
            warning = (
                f"the paper's sampled law at h = {h * 1e3:g} ms chatters "
                f"(discrete gain {paper:.3g} > {2.0 if not delay else 1.0:g})"
                " and its bounds feed on "
                f"the chattering (adaptation loop gain {loop:.3g} > 1): "
                "â, b̂ will run away. Remedy: keep the sampled law's "
                "remedy (sampling_remedy=True, the default: the dead zone "
                "of the adaptation), or "
                f"sample faster (h ≤ {max_period * 1e3:.3g} ms), or raise "
                "ω_r, ω_u")
    return SamplingCheck(
        sample_period=h, sampling_remedy=remedy,
        computation_delay=delay, inertia_min=m,
        true_inertia_min=float(mt[index]),
        time=float(along.times[index]), uncertainty_bound=d_max,
        phi_hat=(phi_r, phi_u), xi_min=xi_min, pd_gain=pd,
        paper_gain=paper, adaptation_loop_gain=loop, discrete_gain=deciding,
        chatters=chatters, stable=stable, margin=margin,
        max_sample_period=max_period, warning=warning)


@dataclasses.dataclass
class StiffnessCheck:
    """How stiff the continuous law is along a trajectory.

    ``stiffness`` = (k_a + (φ̂_r² + φ̂_u²)/ξ_min) / λ_min(M₀) (1/s), the
    largest rate of the error dynamics near e_s = 0 at the largest bounds
    ``phi_hat``, at ``time``; ``pd_rate`` = k_a / λ_min(M₀), the PD part's
    share, which acts everywhere. ``stiff`` above :data:`STIFFNESS_LIMIT`
    or :data:`PD_RATE_LIMIT`. ``warning`` names the remedy.
    """

    stiffness: float
    pd_rate: float
    time: float
    inertia_min: float
    uncertainty_bound: float
    phi_hat: tuple
    xi_min: float
    stiff: bool
    warning: str | None

    def summary(self) -> str:
        return (f"continuous law: stiffness {self.stiffness:.3g} 1/s "
                f"(warning above {STIFFNESS_LIMIT:.3g}; PD part "
                f"{self.pd_rate:.3g}, above {PD_RATE_LIMIT:.3g}) at t = "
                f"{self.time:g} s, λ_min(M₀) = {self.inertia_min:.3g} kg m²; "
                f"{'STIFF' if self.stiff else 'fine'}")


def check_stiffness(nominal_plant: MultibodyPlant, params: RdacParams,
                    trajectory, *, duration: float | None = None,
                    num_points: int = 200,
                    uncertainty_bound: float | None = None,
                    true_plant: MultibodyPlant | None = None,
                    true_context=None, uncertainty=None,
                    model_error: float = DEFAULT_MODEL_ERROR
                    ) -> StiffnessCheck:
    """Whether the continuous ``RobustAdaptiveController(nominal_plant,
    params)`` will be stiff on ``trajectory`` (:class:`StiffnessCheck`):
    the same numbers as :func:`check_sampling` (its ``paper_gain`` is
    h × this stiffness), without h. Arguments as there."""
    who = "check_stiffness"
    _check_params(who, params)
    along, d_max, (phi_r, phi_u), xi_min, k_a = _loop_constants(
        who, nominal_plant, params, trajectory, duration, num_points,
        uncertainty_bound, true_plant, true_context, uncertainty,
        model_error)
    phi2 = phi_r * phi_r + phi_u * phi_u
    index = int(np.argmin(along.inertia_min))
    m = float(along.inertia_min[index])
    stiffness = np.inf if xi_min == 0.0 and phi2 > 0.0 else (
        (k_a + (phi2 / xi_min if phi2 > 0.0 else 0.0)) / m)
    pd_rate = k_a / m
    stiff = stiffness > STIFFNESS_LIMIT or pd_rate > PD_RATE_LIMIT
    warning = None
    if pd_rate > PD_RATE_LIMIT:
        # The sampled loop's PD part is stable, with the boundary layer,
        # for h k_a / m < 3/2.
        warning = (
            f"the continuous law will be stiff: the PD part alone is a rate "
            f"k_a / λ_min(M₀) = {pd_rate:.3g} 1/s on an inertia of "
            f"{m:.3g} kg m² (t = {along.times[index]:g} s), and the robust "
            "term adds to it. Remedy: lower k_a, or model the joints' "
            "reflected rotor inertia if the robot has it; a sampled "
            f"controller would need h < {1.5 * m / k_a * 1e3:.2g} ms")
    elif stiff:
        what = ("ξ = 0 (α = 0, the signum law)" if xi_min == 0.0 else
                f"near e_s = 0 the robust term is a gain Φ̂²/ξ ≈ "
                f"{phi2 / xi_min:.3g} N m s/rad on an inertia of "
                f"{m:.3g} kg m² (t = {along.times[index]:g} s)")
        sampled = ("run the controller sampled (sample_period: 0.001, "
                   "which costs the same per simulated second whatever the "
                   "stiffness; check_sampling says whether 1 kHz is inside "
                   "its stable region)")
        warning = (
            f"the continuous law will be stiff: {what}; an explicit "
            f"integrator will take tiny steps. Remedy: {sampled}, or raise "
            f"ξ (α ≥ {phi2 / (STIFFNESS_LIMIT * m - k_a):.3g} brings this "
            "estimate under the limit)"
            if STIFFNESS_LIMIT * m > k_a else
            f"the continuous law will be stiff: {what}. Remedy: {sampled}")
    return StiffnessCheck(
        stiffness=stiffness, pd_rate=pd_rate,
        time=float(along.times[index]),
        inertia_min=m, uncertainty_bound=d_max, phi_hat=(phi_r, phi_u),
        xi_min=xi_min, stiff=stiff, warning=warning)
