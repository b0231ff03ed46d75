"""The robust adaptive term T^r of the RDAC law, as a lean Python LeafSystem.

:class:`RobustTerm` is the one Python system inside
:class:`~rsdac_drake.control.controller.RobustAdaptiveController` (a Diagram). The
Diagram's C++ blocks compute the nominal torque T^n and the error signals;
this system computes the robust term (eq. 9), the drive R ‖e_s‖ of the
adaptation (eqs. 7, 8), adds T^n, and checks every value before a torque
leaves the controller. It needs no robot model.

Where [â, b̂] lives:

- continuous law: in a C++ ``LinearSystem`` next to this system,
  dĝ/dt = -Γω ĝ + Γ (R ‖e_s‖) for ĝ = [â, b̂] (eqs. 7, 8 exactly), fed by
  this system's ``torque_and_drive`` output and read back at the end of
  its ``signals`` input. So one evaluation of the controller runs one
  Python callback (the torque and the drive together) and no Python
  derivative callback (which costs 2 to 4 µs more per evaluation on
  pydrake 1.51, about as much as the whole law's numpy work). That
  callback reads one input port with the table, two online (``guard``,
  then ``signals``), and computes in Python floats
  (:meth:`RobustTerm._continuous_law`; docs/notes/2026-12-18-performance-history.md,
  "The controller alone and the continuous loop", measures why);
- sampled law: here, as discrete state, with the held sample (below).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (BasicVector, DiscreteStateIndex,
                                       LeafSystem, ValueProducer)

from .dynamics import declare_dynamics_scratch
from .law import (chatter_dead_zone, dead_zone_drive, exceeds_limits,
                  robust_gain, safety_net_can_act, sampled_loop_gain,
                  sampled_robust_torque)
from .params import RdacParams

WHO = "RobustAdaptiveController"

_hypot, _isfinite, _array = math.hypot, math.isfinite, np.array

CHECKED = "checked"
"""Name of the input port with the controller's own inputs stacked,
[q, q̇, q_d, q̇_d, q̈_d] (5n). With ``check_inputs_first`` it is read and
checked before ``signals`` (whose blocks may abort the process on a NaN:
Drake's inverse dynamics do); otherwise it is read only to name the culprit
once something is not finite."""

SIGNALS = "signals"
"""Name of the law's input port: [T^n (n), e_s (n), e (n), ė (n)], then,
for the continuous law, ĝ = [â, b̂] (m) from the C++ integrator."""

TORQUE_AND_DRIVE = "torque_and_drive"
"""Name of the continuous law's main output: [T (n), R ‖e_s‖ (m)]."""

GUARD = "guard"
"""Name of the continuous law's optional input port with every value the
Diagram hands to a C++ block that aborts the process on a non-finite value
(the nominal plant's state in Drake's ``InverseDynamics``, which a
``DRAKE_DEMAND`` checks). Read and checked before ``signals``; exact (a
finite sum of the controller's inputs would not exclude an overflow in
the error signals)."""

HELD_SAMPLE = "held_sample"
"""Name of the sampled law's output of its held sample, discrete group 1:
[T, T^n, T^r, e_s (n each), φ̂_r, φ̂_u] (4n + 2)."""

APPLIED_TORQUE = "applied_torque"
"""Name of the sampled law's output of the applied torque with
``computation_delay`` (discrete group 2, n)."""

CHECKED_INPUTS = ("estimated_state", "desired_state", "desired_acceleration")

DIAGNOSTICS = ("sliding_variable", "nominal_torque", "robust_torque",
               "bound_estimates")


class RobustTerm(LeafSystem):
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

    def _declare_continuous_law(self, n: int, m: int, guard_size: int):
        """The continuous law's ports: ``guard`` (when ``guard_size``),
        ``torque_and_drive`` (the hot path) and the four diagnostics, from
        one cache entry."""
        # [T^n, e_s, (e, ė), ĝ] in ``signals``.
        self._layout = (slice(0, n), slice(n, 2 * n),
                        slice(2 * n, 4 * n), slice(4 * n, 4 * n + m))
        self._guard = None
        if guard_size:
            self._guard = self.DeclareVectorInputPort(
                GUARD, BasicVector(guard_size))
            self._guard_ones = np.ones(guard_size)
        tickets = {self.all_input_ports_ticket(), self.time_ticket()}
        if self._anti_windup:
            tickets.add(self.all_parameters_ticket())
        self.DeclareVectorOutputPort(
            TORQUE_AND_DRIVE, BasicVector(n + m),
            self._calc_torque_and_drive,
            prerequisites_of_calc=tickets)
        # The diagnostics, computed only when one is evaluated (by a
        # logger, at its period), once per context for all four.
        solution = self.DeclareCacheEntry(
            description="T, T^n, T^r, e_s, φ̂ for the diagnostics",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(()),
                calc=lambda context, value: value.set_value(
                    self._continuous_diagnostics(context))),
            prerequisites_of_calc=tickets)
        fields = {"sliding_variable": 3, "nominal_torque": 1,
                  "robust_torque": 2, "bound_estimates": 4}

        def declare(name, size):
            field = fields[name]

            def calc(context, output):
                output.SetFromVector(solution.Eval(context)[field])
            self.DeclareVectorOutputPort(
                name, BasicVector(size), calc,
                prerequisites_of_calc={solution.ticket()})

        for name in DIAGNOSTICS:
            declare(name, 2 if name == "bound_estimates" else n)

    def _declare_sampled_law(self, n: int, sample_period: float,
                             nominal_plant, inertia_grid):
        """The sampled law's state (ĝ, the held sample, the applied
        torque with a delay), its events and its state output ports."""
        if self._reads_inertia and self._inertia_table is None:
            # M₀(q_d,k) online: the nominal plant's own context, one per
            # system context (deep-copied on Clone), used at samples only.
            self._dynamics = declare_dynamics_scratch(
                self, nominal_plant,
                "the nominal plant's context (M₀ at samples)")
        # M₀'s eigen-decomposition on the sample grid t_k = k h, tabulated
        # when the table is known ((k_first, m, V)), else None.
        self._inertia_grid = inertia_grid
        self.DeclareDiscreteState(BasicVector(self.initial_state))
        self.DeclareDiscreteState(BasicVector(np.zeros(4 * n + 2)))
        if self._computation_delay:
            self.DeclareDiscreteState(BasicVector(np.zeros(n)))
        self.DeclarePeriodicDiscreteUpdateEvent(sample_period, 0.0,
                                                self._sample)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize_held)
        # The leakage factors e^{-λωh} of the exact discretization, and
        # (1 - e^{-λωh}) / ω, as Python floats (one sample's update is six
        # multiply-adds: cheaper in floats than in numpy).
        decay = np.exp(-self._gamma * self._omega * sample_period)
        self._decay = decay
        self._decay_list = decay.tolist()
        self._gain_list = ((1.0 - decay) / self._omega).tolist()
        self._omega_list = self._omega.tolist()
        # The held values leave through C++ state output ports (no Python
        # runs when the plant or a logger reads them); the Diagram splits
        # them with a Demultiplexer.
        self.DeclareStateOutputPort(HELD_SAMPLE, DiscreteStateIndex(1))
        self.DeclareStateOutputPort("adaptive_state", DiscreteStateIndex(0))
        if self._computation_delay:
            self.DeclareStateOutputPort(APPLIED_TORQUE, DiscreteStateIndex(2))

    # ---- the law ----------------------------------------------------------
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

    # ---- the continuous law's hot path -----------------------------------
    def _continuous_law(self, context) -> tuple:
        """The continuous law at ``context``: (y, gain, values, φ̂_r, φ̂_u)
        with y = [T, R ‖e_s‖] (a list of n + m floats), T = T^n - gain e_s
        (T^r = -gain e_s, the two terms of eq. 9 at once) and values =
        ``signals`` as a list [T^n, e_s, e, ė, ĝ]. Raises RuntimeError,
        naming the culprit, unless ``guard``, every input, ĝ, T and the
        drive are finite.

        It runs once per evaluation of the controller (one Python
        callback), so it does the least work it can: at most two port
        evaluations (``guard`` only online, where Drake's inverse dynamics
        would abort on a non-finite state), one ``tolist`` and Python
        floats for everything else (numpy's per-call cost is larger than
        the arithmetic on 7 joints), one sum to check all of y.
        """
        if self._needs_time:
            t = context.get_time()
            if self._time_span is not None:
                self._check_time(t)
        if self._guard is not None:
            guard = self._guard.Eval(context)
            if not _isfinite(guard.dot(self._guard_ones)):
                self._fail_guard(context, guard)
        values = self._signals.Eval(context).tolist()
        rows = self._layout
        T_n, e_s, x_e, g = (values[rows[0]], values[rows[1]],
                            values[rows[2]], values[rows[3]])
        e_s_norm = _hypot(*e_s)
        x = _hypot(*x_e)  # ‖x_e‖
        # The drive R ‖e_s‖ of (7), (8): ‖e_s‖ ‖x_e‖^k, k = 0, 1, 2 for
        # R_r and k = 0 .. p for R_u; φ̂_r = R_r â and φ̂_u = R_u b̂
        # (Horner's rule in ‖x_e‖).
        e_x = e_s_norm * x
        drive = [e_s_norm, e_x, e_x * x]
        phi_r = g[0] + x * (g[1] + x * g[2])
        phi_u = 0.0
        for b in g[:2:-1]:
            phi_u = phi_u * x + b
        if self._p <= 2:
            drive += drive[:self._p + 1]
        else:
            drive += drive
            for _ in range(self._p - 2):
                drive.append(drive[-1] * x)
        gain = 0.0
        if self._use_robust_term:
            xi = (self._xi_alpha if self._xi_beta == 0.0
                  else self._xi_alpha * math.exp(-self._xi_beta * t))
            gain = robust_gain(phi_r, phi_u, e_s_norm, xi)
            y = [a - gain * b for a, b in zip(T_n, e_s)]
        else:
            y = T_n
        if self._anti_windup and exceeds_limits(
                y, context.get_numeric_parameter(0).value()):
            drive = [0.0] * len(drive)  # conditional integration
        y += drive
        # T carries T^n (all inputs) and e_s; the drive carries ‖x_e‖; φ̂
        # carries ĝ: a non-finite value anywhere makes this sum non-finite.
        if not _isfinite(sum(y) + phi_r + phi_u):
            self._fail(context, np.array(values))
        return y, gain, values, phi_r, phi_u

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

    def _calc_torque_and_drive(self, context, output):
        # An array, not the list: nanobind (drake 1.58) converts a list to
        # a vector about 3 µs slower than pybind11 (drake 1.51) does.
        output.SetFromVector(_array(self._continuous_law(context)[0]))

    def _continuous_diagnostics(self, context) -> tuple:
        """(T, T^n, T^r, e_s, [φ̂_r, φ̂_u]) of the continuous law."""
        y, gain, values, phi_r, phi_u = self._continuous_law(context)
        n = self._n
        e_s = np.array(values[n:2 * n])
        T_r = -gain * e_s if self._use_robust_term else np.zeros(n)
        return (np.array(y[:n]), np.array(values[:n]), T_r, e_s,
                np.array([phi_r, phi_u]))

    # ---- sampled mode -----------------------------------------------------
    def _law(self, context, discrete_state) -> tuple:
        """The sampled law at ``context``, a sample instant t_k: (held,
        drive, g), lists of floats: held = [T, T^n, T^r, e_s, φ̂_r, φ̂_u]
        (4n + 2: discrete group 1 from this sample on), drive = the R_k
        ‖e_s,k‖ that drives eqs. (7), (8) (m; with the dead zone
        R_k max(0, ‖e_s,k‖ − δ_k), :func:`~rsdac_drake.control.law.
        chatter_dead_zone`; with anti-windup 0 while some |T_k,i| exceeds
        its limit in force, :func:`~rsdac_drake.control.law.
        exceeds_limits`) and g = ĝ_k (m). With the boundary layer, or
        where the dead zone's safety net acts, T^r is
        :func:`~rsdac_drake.control.law.sampled_robust_torque` (eq. 9 with
        ξ raised along the light inertia directions of M₀(q_d,k)). Raises
        RuntimeError, naming the culprit, unless every input, ĝ, T and
        the drive are finite.

        ĝ_k and e_s,k−1 (the held sample's; at the initialization event,
        the held values before it) are read from ``discrete_state``, which
        Drake fills with the context's discrete state before it calls an
        update handler.

        This runs once per sample, so it does the least work it can: one
        evaluation of ``signals`` (and, online, of ``checked`` first), one
        conversion of each to Python floats, the norms (``math.hypot``),
        φ̂, eq. (9)'s gain and the dead zone in floats, one sum to check
        everything (a NaN anywhere upstream reaches T, the drive or φ̂).
        """
        n = self._n
        if self._needs_time:
            t = context.get_time()
            span = self._time_span
            if span is not None and not (span[0] <= t <= span[1]):
                self._check_time(t)
        if self._check_inputs_first:
            checked = self._checked.Eval(context)
            # Not finite for a NaN or inf, and for some |u| > 1.3e154, far
            # below what could overflow the model's inputs (inverse
            # dynamics abort the process on a non-finite state).
            if not _isfinite(checked.dot(checked)):
                self._fail_inputs(checked)
                self._fail_large_inputs(checked)
        signals = self._signals.Eval(context)
        values = signals.tolist()
        g = discrete_state.value(0).tolist()
        T_n, e_s = values[:n], values[n:2 * n]
        e_s_norm = _hypot(*e_s)
        x = _hypot(*values[2 * n:4 * n])  # ‖x_e‖
        # ‖e_s‖ ‖x_e‖^k for k = 0 .. max(2, p): the drive R ‖e_s‖ of (7), (8).
        powers = [e_s_norm]
        for _ in range(self._max_power):
            powers.append(powers[-1] * x)
        drive = powers[:3] + powers[:self._p + 1]
        # φ̂_r = R_r â and φ̂_u = R_u b̂ (Horner's rule in ‖x_e‖).
        phi_r = g[0] + x * (g[1] + x * g[2])
        phi_u = 0.0
        for b in g[:2:-1]:
            phi_u = phi_u * x + b
        if self._use_robust_term:
            xi = self._xi_alpha if self._xi_beta == 0.0 else self.xi(t)
            gain = robust_gain(phi_r, phi_u, e_s_norm, xi)
            T_r = [-gain * b for b in e_s]
            T = [a + r for a, r in zip(T_n, T_r)]  # T^n - gain e_s
        else:
            T_r, T = [0.0] * n, T_n
        # T carries T^n (all inputs) and e_s; the drive carries ‖x_e‖; φ̂
        # carries ĝ: a non-finite value anywhere makes this sum non-finite.
        if not _isfinite(sum(T) + sum(drive) + phi_r + phi_u):
            self._fail(context, signals)
        if self._sampling_remedy and self._use_robust_term:
            if self._dead_zone and e_s_norm > 0.0:
                previous = discrete_state.value(1)[3 * n:4 * n].tolist()
                delta = chatter_dead_zone(
                    e_s, previous, phi_r, phi_u,
                    [d / e_s_norm for d in drive], self._omega_list,
                    self._computation_delay)
                if delta > 0.0:  # else the factor below is exactly 1
                    # R max(0, ‖e_s‖ − δ) = (R ‖e_s‖) max(0, ‖e_s‖ − δ)
                    # / ‖e_s‖.
                    factor = dead_zone_drive(e_s_norm, delta) / e_s_norm
                    drive = [factor * d for d in drive]
            if self._reads_inertia:
                T_r_raised = self._raised_robust_torque(
                    context, e_s_norm, phi_r, phi_u, signals)
                if T_r_raised is not None:
                    T_r = T_r_raised.tolist()
                    T = (signals[:n] + T_r_raised).tolist()
                    if not _isfinite(sum(T)):
                        self._fail(context, signals)
        if self._anti_windup and exceeds_limits(
                T, context.get_numeric_parameter(0).value()):
            # Conditional integration: no drive while T exceeds a limit.
            drive = [0.0] * self._m
        return T + T_n + T_r + e_s + [phi_r, phi_u], drive, g

    def _raised_robust_torque(self, context, e_s_norm, phi_r, phi_u,
                              signals):
        """T^r with ξ raised along the light inertia directions of
        M₀(q_d,k) (:func:`~rsdac_drake.control.law.sampled_robust_torque`,
        an array): all of them with the boundary layer; with the dead
        zone, its safety net, only those where the PD part alone
        overshoots (h k_a > ρ m_i), and None where no direction does."""
        t = context.get_time()
        inertia = self._inertia(context, t)
        threshold = None
        if not self._boundary_layer:
            threshold = self._loop_gain
            if not (self._sample_period * self._k_a_max
                    > threshold * inertia.smallest):
                return None
        n = self._n
        return sampled_robust_torque(
            phi_r, phi_u, signals[n:2 * n], e_s_norm, self.xi(t),
            self._sample_period, self._k_a_max, inertia.known_matrix,
            self._loop_gain, eigen=inertia.eigen,
            pd_gain_threshold=threshold)

    def _inertia(self, context, t: float) -> "SampleInertia":
        """M₀(q_d,k) at the sample instant t, as far as the law asks for it
        (:class:`SampleInertia`): from the grid tabulated with the table
        when t = k h is on it, else from the table at t, else online from
        the nominal plant at q_d (``checked``, already evaluated and
        checked by then)."""
        grid = self._inertia_grid
        if grid is not None:
            h = self._sample_period
            k = round(t / h)
            i = k - grid[0]
            # Drake's periodic event times are exactly k h.
            if 0 <= i < grid[1].shape[0] and k * h == t:
                return SampleInertia(eigen=(grid[1][i], grid[2][i]),
                                     source=(self._inertia_table, t))
        if self._inertia_table is not None:
            return SampleInertia(self._inertia_table(t))
        n = self._n
        q_d = self._checked.Eval(context)[2 * n:3 * n]
        return SampleInertia(self._dynamics.Eval(context).mass_matrix(q_d))

    def _initialize_held(self, context, discrete_state):
        """At initialization, hold T(0) (and apply it, with a delay) so the
        robot never sees a zero torque the loop did not compute."""
        held = self._law(context, discrete_state)[0]
        discrete_state.set_value(1, _array(held))
        if self._computation_delay:
            discrete_state.set_value(2, _array(held[:self._n]))

    def _sample(self, context, discrete_state):
        """One sample: compute T_k, hold it, advance [â, b̂] by one period,
        ĝ_{k+1} = e^{-λωh} ĝ_k + (1 - e^{-λωh}) / ω · R_kᵀ ‖e_s,k‖ (in
        Python floats: m multiply-adds). Each group is written once, from
        an array (which nanobind, drake 1.58, takes 2 µs faster than a
        list)."""
        held, drive, g = self._law(context, discrete_state)
        discrete_state.set_value(0, _array([
            d * a + c * r for d, a, c, r in zip(
                self._decay_list, g, self._gain_list, drive)]))
        if self._computation_delay:
            discrete_state.set_value(
                2, context.get_discrete_state(1).value()[:self._n])
        discrete_state.set_value(1, _array(held))


class SampleInertia:
    """M₀(q_d,k) at one sample of the sampled law, computed only as far as
    the law asks for it: ``eigen`` (m, V) = ``np.linalg.eigh(M₀)``,
    ``eigenvalues`` (ascending), ``smallest`` (λ_min) and ``matrix``.
    Built from the matrix, or from a tabulated decomposition with
    ``source`` = (a function t ↦ M₀, t) for the matrix if it is needed."""

    __slots__ = ("_matrix", "_eigen", "_eigenvalues", "_source")

    def __init__(self, matrix=None, eigen=None, source=None):
        self._matrix = matrix
        self._eigen = eigen
        self._eigenvalues = None if eigen is None else eigen[0]
        self._source = source

    @property
    def matrix(self) -> np.ndarray:
        if self._matrix is None:
            function, t = self._source
            self._matrix = function(t)
        return self._matrix

    @property
    def known_matrix(self) -> np.ndarray | None:
        """The matrix if it was given or computed, else None (with
        ``eigen`` tabulated, a law that has the decomposition needs no
        matrix)."""
        return self._matrix

    @property
    def eigen(self) -> tuple:
        """(m, V): M₀ = V diag(m) Vᵀ, m ascending."""
        if self._eigen is None:
            self._eigen = symmetric_eigen(self.matrix)
            self._eigenvalues = self._eigen[0]
        return self._eigen

    @property
    def eigenvalues(self) -> np.ndarray:
        if self._eigenvalues is None:
            self._eigenvalues = symmetric_eigen(self.matrix, False)[0]
        return self._eigenvalues

    @property
    def smallest(self) -> float:
        """λ_min(M₀)."""
        return float(self.eigenvalues[0])


_dsyev = None


def symmetric_eigen(M: np.ndarray, vectors: bool = True) -> tuple:
    """(m, V) of a symmetric matrix, m ascending, as ``np.linalg.eigh``
    (V None without ``vectors``), by LAPACK's ``dsyev`` called directly:
    for the 7 × 7 inertia of one sample that costs about half of numpy's
    wrapper (docs/notes/2026-12-18-performance-history.md,
    "Sampled controller"). Falls back to
    numpy if LAPACK reports a failure."""
    global _dsyev
    if _dsyev is None:  # scipy.linalg takes 0.3 s to import: on first use
        from scipy.linalg.lapack import dsyev as _dsyev
    m, V, info = _dsyev(M, compute_v=int(vectors))
    if info != 0:
        return np.linalg.eigh(M) if vectors else (np.linalg.eigvalsh(M),
                                                  None)
    return m, (V if vectors else None)


def reads_sample_inertia(remedy: str | None, sample_period: float | None,
                         k_a_max: float, inertia_floor: float,
                         computation_delay: bool = False) -> bool:
    """Whether the sampled law with ``remedy`` (a name of
    :data:`~rsdac_drake.control.law.SAMPLING_REMEDIES`, or None) reads
    M₀(q_d,k) at its samples: the boundary layer always; the dead zone
    unless ``inertia_floor`` (a lower bound of λ_min(M₀) at every sample)
    rules its safety net out (:func:`~rsdac_drake.control.law.
    safety_net_can_act`); the paper's law and the continuous law never."""
    if remedy is None or sample_period is None:
        return False
    if remedy == "boundary_layer":
        return True
    return safety_net_can_act(sample_period, k_a_max, inertia_floor,
                              sampled_loop_gain(computation_delay))


def table_inertia_floor(table) -> float:
    """A lower bound of λ_min(M₀(t)) at every t in a feedforward table's
    span: the smallest over its knots. Between two knots the table's M₀ is
    (1 − w) M₀,k + w M₀,k+1 (:meth:`NominalFeedforwardTable.eval`), and
    λ_min is concave on symmetric matrices, so λ_min there is at least the
    smaller of the two knots' values."""
    return float(np.min(np.linalg.eigvalsh(table.M0)[:, 0]))


def inertia_on_grid(table, sample_period: float):
    """The eigen-decomposition of a feedforward table's M₀ at every sample
    instant t_k = k h inside its span: (k_first, m (K, n), V (K, n, n)),
    M₀(t_k) = V_k diag(m_k) V_kᵀ with m_k ascending (``np.linalg.eigh``).

    M₀(t_k) is interpolated as :meth:`NominalFeedforwardTable.eval` does
    it (the same floating-point operations, so the same matrices), and
    decomposed once, here, for the whole run. 8 n (n + 1) bytes per
    sample: 448 kB per simulated second for 7 joints at 1 kHz (4.5 MB
    for a 10 s table)."""
    h = float(sample_period)
    times = table.times
    first, last = table.time_span
    k_first = math.ceil(first / h)
    while k_first * h < first:
        k_first += 1
    k_last = math.floor(last / h)
    while k_last * h > last:
        k_last -= 1
    if k_last < k_first:
        n = table.num_joints
        return k_first, np.zeros((0, n)), np.zeros((0, n, n))
    t = np.arange(k_first, k_last + 1) * h
    j = np.minimum(np.searchsorted(times, t, side="right") - 1,
                   times.size - 2)
    w = ((t - times[j]) / (times[j + 1] - times[j]))[:, None, None]
    M0 = (1.0 - w) * table.M0[j] + w * table.M0[j + 1]
    m, V = np.linalg.eigh(M0)
    return k_first, m, V
