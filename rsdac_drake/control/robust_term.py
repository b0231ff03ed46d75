"""The robust adaptive term T^r of the RDAC law, as a lean Python LeafSystem.

:class:`RobustTerm` is the one Python system inside
:class:`~rsdac_drake.control.controller.RobustAdaptiveController` (a Diagram). The
Diagram's C++ blocks compute the nominal torque T^n and the error signals;
this system computes the robust term (eq. 9), the drive R ‖e_s‖ of the
adaptation (eqs. 7, 8), adds T^n, and checks every value before a torque
leaves the controller. It needs no robot model.

This module holds the system itself: its construction, its shared inputs
(``checked``, ``signals``) and the checks. Each law is in a module of its
own:

- :mod:`rsdac_drake.control.continuous_robust_term`: the continuous law
  ([â, b̂] in a C++ ``LinearSystem`` next to this system, one Python
  callback per evaluation);
- :mod:`rsdac_drake.control.sampled_robust_term`: the sampled law ([â, b̂]
  and the held sample as discrete state here, one Python call per
  sample) with its remedies;
- :mod:`rsdac_drake.control.sample_inertia`: M₀ at the sampled law's
  samples (the inertia-on-grid table, the inertia floors).

Every name these modules define that was imported from here is still
importable from here.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .continuous_robust_term import (DIAGNOSTICS, GUARD, TORQUE_AND_DRIVE,
                                     ContinuousRobustTerm)
from .law import sampled_loop_gain
from .params import RdacParams
from .sample_inertia import (SampleInertia, inertia_on_grid,
                             reads_sample_inertia, symmetric_eigen,
                             table_inertia_floor)
from .sampled_robust_term import (APPLIED_TORQUE, HELD_SAMPLE,
                                  SampledRobustTerm)

__all__ = ["APPLIED_TORQUE", "CHECKED", "CHECKED_INPUTS", "DIAGNOSTICS",
           "GUARD", "HELD_SAMPLE", "SIGNALS", "TORQUE_AND_DRIVE", "WHO",
           "RobustTerm", "SampleInertia", "inertia_on_grid",
           "reads_sample_inertia", "symmetric_eigen", "table_inertia_floor"]

WHO = "RobustAdaptiveController"

CHECKED = "checked"
"""Name of the input port with the controller's own inputs stacked,
[q, q̇, q_d, q̇_d, q̈_d] (5n). With ``check_inputs_first`` it is read and
checked before ``signals`` (whose blocks may abort the process on a NaN:
Drake's inverse dynamics do); otherwise it is read only to name the culprit
once something is not finite."""

SIGNALS = "signals"
"""Name of the law's input port: [T^n (n), e_s (n), e (n), ė (n)], then,
for the continuous law, ĝ = [â, b̂] (m) from the C++ integrator."""

CHECKED_INPUTS = ("estimated_state", "desired_state", "desired_acceleration")


class RobustTerm(ContinuousRobustTerm, SampledRobustTerm, LeafSystem):
    r"""The robust adaptive term T^r and the total torque T = T^n + T^r.

    @system
    name: RobustTerm
    input_ports:
    - checked               ([q, q̇, q_d, q̇_d, q̈_d]; 5n)
    - guard                 (the inverse dynamics' inputs; continuous, online)
    - signals               ([T^n, e_s, e, ė (, ĝ)]; 4n (+ m))
    output_ports:
    - torque_and_drive      ([T, R ‖e_s‖]; n + m; continuous law only)
    - sliding_variable      (e_s; n; continuous law only)
    - nominal_torque        (T^n; n; continuous law only)
    - robust_torque         (T^r; n; continuous law only)
    - bound_estimates       ([φ̂_r, φ̂_u]; 2; continuous law only)
    - held_sample           ([T, T^n, T^r, e_s, φ̂_r, φ̂_u]; 4n + 2; sampled)
    - applied_torque        (T of the previous sample; n; sampled, delay)
    - adaptive_state        ([â, b̂]; m = 3 + p + 1; sampled law only)
    @endsystem

    With ‖x_e‖ = ‖(e, ė)‖ and ĝ = [â, b̂],

        T^r = -φ̂_r² e_s / (‖e_s‖ φ̂_r + ξ) - φ̂_u² e_s / (‖e_s‖ φ̂_u + ξ)    (9)
        φ̂_r = R_r â,  φ̂_u = R_u b̂,
        R_r = [1, ‖x_e‖, ‖x_e‖²],  R_u = [1, ‖x_e‖, ..., ‖x_e‖^p],
        ξ(t) = α exp(-β t),
        dâ/dt = Γ_r (R_rᵀ ‖e_s‖ - ω_r â)                                  (7)
        db̂/dt = Γ_u (R_uᵀ ‖e_s‖ - ω_u b̂)                                  (8)

    With ``anti_windup`` (not in the paper, docs/theory.md), R ‖e_s‖ in (7),
    (8) is replaced by 0 while some |T_i| exceeds its effort limit in force
    (numeric parameter 0): conditional integration.

    A term of (9) whose denominator is exactly 0 contributes 0 (so e_s
    exactly 0 gives T^r exactly 0 when ξ = 0). T^n and e_s arrive computed
    (by the Diagram's C++ blocks); this system adds T^n to T^r, so the
    torque leaves the controller only through its checks: a non-finite
    value in the inputs, ĝ, T or the drive raises RuntimeError naming the
    controller input (or the adaptive state) that has it, before any output
    is set; with ``check_inputs_first``, ``checked`` is checked before
    ``signals`` is even read; with a feedforward table, a time outside
    ``time_span`` raises before T^n is read. No NaN becomes a torque.

    Sampled (``sample_period`` = h): at t_k = k h it reads its inputs once,
    holds [T, T^n, T^r, e_s, φ̂_r, φ̂_u] (discrete group 1) and advances
    ĝ (group 0) by the exact solution of (7), (8) over one period with
    R_k ‖e_s,k‖ held:

        ĝ_{k+1} = e^{-λωh} ĝ_k + (1 - e^{-λωh}) R_kᵀ ‖e_s,k‖ / ω.

    An initialization event fills the held values with the sample at the
    initial state. With ``computation_delay``, group 2 is the applied torque
    (sample k's torque applied from t_{k+1} on). Outputs are then the held
    groups themselves (C++ state output ports: no Python runs when they are
    read, and no direct feedthrough), so the Diagram's C++ blocks feeding
    ``signals`` are evaluated at the samples only, and one Python call per
    sample (the update event) is all the law costs.

    Args:
        n: number of joints.
        params: the design parameters (validated).
        use_robust_term: if False, T^r ≡ 0; ĝ still adapts.
        sample_period, computation_delay: as in RobustAdaptiveController.
        B_inv: B⁻¹ for the sampled ``actuation`` output, None when B = I.
        time_span: (t_first, t_last) of a feedforward table, or None.
        check_inputs_first: check ``checked`` before reading ``signals``
            (sampled law).
        guard_size: continuous law: the size of the ``guard`` input (0:
            no such port), checked before ``signals`` is read.
        sampling_remedy: sampled law only, a deviation from the paper made
            for sampling (docs/sampled.md): None (the paper's law) or a
            name of :data:`rsdac_drake.control.law.SAMPLING_REMEDIES`: the dead
            zone of the adaptation (:func:`rsdac_drake.control.law.
            chatter_dead_zone`) or the sampling-aware boundary layer
            (:func:`rsdac_drake.control.law.sampled_robust_torque`). Both need
            M₀(q_d,k) at each sample: from ``inertia_table`` (a function
            t ↦ M₀) if given, else from ``nominal_plant``
            (ManipulatorDynamics, one plant context per system context).
        k_a_max: the largest per-joint k_a (for the remedy).
        effort_limits: with ``anti_windup``, the effort limits in force at
            the start (n values, +inf: none), a numeric parameter of this
            system (:meth:`set_effort_limits` changes it mid-run).
        anti_windup: conditional integration of (7), (8)
            (:func:`rsdac_drake.control.law.exceeds_limits`, docs/theory.md): while
            some |T_i| exceeds its limit in force, the drive R ‖e_s‖ is 0
            (the σ-leakage goes on); otherwise the law is exactly the
            paper's.
        inertia_grid: with ``inertia_table``, the eigen-decomposition of
            M₀ on the sample grid, ``(k_first, m, V)`` as
            :func:`inertia_on_grid` gives it: a sample at
            t = k h exactly on the grid reads them instead of decomposing
            M₀ (any other time computes them).
        inertia_floor: a lower bound of λ_min(M₀(q_d,k)) at every sample
            (:func:`~rsdac_drake.control.plant_facts.inertia_floor_of`,
            :func:`table_inertia_floor`; 0: none known). Where it rules
            the dead zone's safety net out (:func:`reads_sample_inertia`),
            the default remedy reads no M₀ at all.
    """

    def __init__(self, n: int, params: RdacParams, *,
                 use_robust_term: bool = True,
                 sample_period: float | None = None,
                 computation_delay: bool = False,
                 B_inv: np.ndarray | None = None,
                 time_span: tuple[float, float] | None = None,
                 check_inputs_first: bool = True,
                 guard_size: int = 0,
                 sampling_remedy: str | None = None,
                 k_a_max: float = 0.0,
                 nominal_plant=None,
                 inertia_table=None,
                 inertia_grid=None,
                 inertia_floor: float = 0.0,
                 effort_limits=None,
                 anti_windup: bool = False):
        super().__init__()
        self.set_name("robust_term")
        self._n = n
        self._p = p = int(params.p)
        self._m = m = 3 + p + 1
        self._use_robust_term = bool(use_robust_term)
        self._sample_period = sample_period
        self._sampled = sample_period is not None
        self._computation_delay = bool(computation_delay)
        self._B_inv = B_inv
        self._time_span = time_span
        self._check_inputs_first = bool(check_inputs_first)
        # Anti-windup: the effort limits in force, numeric parameter 0.
        self._anti_windup = bool(anti_windup)
        if self._anti_windup:
            limits = (np.full(n, np.inf) if effort_limits is None
                      else np.asarray(effort_limits, dtype=float))
            self.DeclareNumericParameter(BasicVector(limits))
        remedy = sampling_remedy if sample_period is not None else None
        self._sampling_remedy = remedy is not None
        self._dead_zone = remedy is not None and "dead_zone" in remedy
        self._boundary_layer = (remedy is not None
                                and "boundary_layer" in remedy)
        self._k_a_max = float(k_a_max)
        self._loop_gain = sampled_loop_gain(computation_delay)
        # M₀(q_d,k) at the samples: for the boundary layer, and for the dead
        # zone's safety net unless the inertia floor rules it out.
        self._reads_inertia = reads_sample_inertia(
            remedy, sample_period, self._k_a_max, inertia_floor,
            computation_delay)
        self._inertia_table = inertia_table
        # ξ constant and no table: the law never needs the time.
        self._needs_time = time_span is not None or params.xi_beta != 0.0
        self._xi_alpha = float(params.xi_alpha)
        self._xi_beta = float(params.xi_beta)
        # Γ and ω of eqs. (7), (8) over the whole state ĝ = [â, b̂].
        self._gamma = np.concatenate([params.gamma_r(), params.gamma_u()])
        self._omega = np.concatenate([np.full(3, float(params.omega_r)),
                                      np.full(p + 1, float(params.omega_u))])
        self._max_power = max(2, p)
        self.initial_state = np.concatenate([params.a_hat_initial,
                                             params.b_hat_initial])
        # Where each controller input sits in the ``checked`` vector.
        self._input_blocks = tuple(
            (name, slice(a, b)) for name, (a, b) in zip(
                CHECKED_INPUTS, ((0, 2 * n), (2 * n, 4 * n), (4 * n, 5 * n))))

        self._checked = self.DeclareVectorInputPort(CHECKED,
                                                    BasicVector(5 * n))
        self._signals = self.DeclareVectorInputPort(
            SIGNALS, BasicVector(4 * n + (0 if self._sampled else m)))

        if self._sampled:
            self._declare_sampled_law(n, sample_period, nominal_plant,
                                      inertia_grid)
        else:
            self._check_inputs_first = False
            self._declare_continuous_law(n, m, guard_size)

    # ---- accessors and checks ----------------------------------------------
    @property
    def num_adaptive_states(self) -> int:
        return self._m

    def set_effort_limits(self, context, limits) -> None:
        """Sets the effort limits in force in ``context`` (this system's
        context), as events change them (a derated drive)."""
        context.get_mutable_numeric_parameter(0).SetFromVector(
            np.asarray(limits, dtype=float))

    def effort_limits(self, context) -> np.ndarray:
        """The effort limits in force in ``context`` (+inf: none)."""
        return context.get_numeric_parameter(0).CopyToVector()

    @property
    def anti_windup(self) -> bool:
        return self._anti_windup

    def xi(self, t: float) -> float:
        """ξ(t) = α exp(-β t)."""
        if self._xi_beta == 0.0:
            return self._xi_alpha
        return self._xi_alpha * math.exp(-self._xi_beta * t)

    def _check_time(self, t: float) -> None:
        """Raises RuntimeError if ``t`` is outside the feedforward table's
        span (the table never clamps silently)."""
        span = self._time_span
        if not (span[0] <= t <= span[1]):
            raise RuntimeError(
                f"NominalFeedforwardTable: time t = {t} is outside the "
                f"table's span [{span[0]}, {span[1]}]; build the table "
                "over the whole run")

    def _fail_inputs(self, checked):
        """Raises RuntimeError naming the first non-finite controller input
        in ``checked``, if any."""
        for name, rows in self._input_blocks:
            value = checked[rows]
            if not np.all(np.isfinite(value)):
                raise RuntimeError(
                    f"{WHO}: input port '{name}' has a non-finite value "
                    f"{value}; check the system that drives it (no torque "
                    "is computed from NaN or inf)")

    def _fail_large_inputs(self, checked):
        """Raises RuntimeError for finite inputs whose sum of squares
        overflows (some |value| above about 1.3e154): the nominal model's
        inputs, linear in them, could overflow too, and Drake's inverse
        dynamics abort the process on the non-finite state that would reach
        them. Below that, with the controller's gains, they cannot."""
        largest = float(np.max(np.abs(checked)))
        raise RuntimeError(
            f"{WHO}: the inputs are finite but far too large (max |value| = "
            f"{largest:.3g}; at most about 1e154 is accepted): the nominal "
            "model's inputs computed from them could overflow (no torque is "
            "computed from them)")

    def _fail(self, context, signals):
        """Raises RuntimeError naming what is not finite (slow path)."""
        self._fail_inputs(self._checked.Eval(context))
        state = self._adaptive_state(context, signals)
        if not np.all(np.isfinite(state)):
            raise RuntimeError(
                f"{WHO}: the adaptive state [â, b̂] has a non-finite value "
                f"{state}; the integration diverged")
        n = self._n
        raise RuntimeError(
            f"{WHO}: the torque is not finite at t = {context.get_time()} "
            f"(T^n = {signals[:n]}, e_s = {signals[n:2 * n]}); the state or "
            "the gains overflowed")

    def _adaptive_state(self, context, signals) -> np.ndarray:
        if self._sampled:
            return context.get_discrete_state(0).value()
        return signals[4 * self._n:]

    def _fail_guard(self, context, guard):
        """``guard`` summed to a non-finite value: names the input that
        made it so, or says the error signals overflowed; returns if every
        value was finite after all (an overflow of the sum alone)."""
        if np.all(np.isfinite(guard)):
            return
        self._fail_inputs(self._checked.Eval(context))
        raise RuntimeError(
            f"{WHO}: the error signals handed to the nominal plant's "
            f"inverse dynamics are not finite at t = {context.get_time()} "
            "(the inputs are finite, but too large: they overflowed)")
