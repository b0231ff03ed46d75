"""The robust adaptive term T^r of the RDAC law, as a lean Python LeafSystem.

:class:`RobustTerm` is the one Python system inside
:class:`~rsdac_drake.controller.RobustAdaptiveController` (a Diagram). The
Diagram's C++ blocks compute the nominal torque T^n and the error signals;
this system carries the adaptive state [â, b̂], computes the robust term
(eq. 9) and the adaptation (eqs. 7, 8), adds T^n, and checks every value
before a torque leaves the controller. It needs no robot model.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from .params import RdacParams

WHO = "RobustAdaptiveController"

SIGNALS = "signals"
"""Name of the law's input port: [T^n (n), e_s (n), e (n), ė (n)]."""

INPUTS = "inputs"
"""Name of the input port that receives the controller's own inputs,
stacked: [estimated_state (2n), desired_state (2n), desired_acceleration
(n)]. It is read to check them (and name the culprit) before ``signals``."""

CHECKED_INPUTS = ("estimated_state", "desired_state", "desired_acceleration")


class _Solution:
    """What the law computes at one context (the cache entry's value)."""

    __slots__ = ("generalized_force", "actuation", "T_n", "T_r", "e_s",
                 "phi_hat", "state_rate", "R_e_s")

    def __init__(self, n: int, m: int):
        self.generalized_force = np.zeros(n)
        self.actuation = self.generalized_force
        self.T_n = np.zeros(n)
        self.T_r = np.zeros(n)
        self.e_s = np.zeros(n)
        self.phi_hat = np.zeros(2)
        self.state_rate = np.zeros(m)
        self.R_e_s = np.zeros(m)

    def __deepcopy__(self, memo):
        # Context.Clone() copies the cache; the arrays are never written in
        # place, so sharing them between copies is safe and cheap.
        copy = _Solution.__new__(_Solution)
        for name in _Solution.__slots__:
            setattr(copy, name, getattr(self, name))
        return copy


class RobustTerm(LeafSystem):
    r"""The robust adaptive term T^r and the total torque T = T^n + T^r.

    @system
    name: RobustTerm
    input_ports:
    - inputs                ([q, q̇, q_d, q̇_d, q̈_d]; 5n, only checked)
    - signals               ([T^n, e_s, e, ė]; 4n)
    output_ports:
    - generalized_force     (T = T^n + T^r; n)
    - actuation             (B⁻¹ T; n)
    - sliding_variable      (e_s; n)
    - nominal_torque        (T^n; n)
    - robust_torque         (T^r; n)
    - bound_estimates       ([φ̂_r, φ̂_u]; 2)
    - adaptive_state        ([â, b̂]; 3 + p + 1)
    @endsystem

    With ‖x_e‖ = ‖(e, ė)‖,

        T^r = -φ̂_r² e_s / (‖e_s‖ φ̂_r + ξ) - φ̂_u² e_s / (‖e_s‖ φ̂_u + ξ)    (9)
        φ̂_r = R_r â,  φ̂_u = R_u b̂,
        R_r = [1, ‖x_e‖, ‖x_e‖²],  R_u = [1, ‖x_e‖, ..., ‖x_e‖^p],
        ξ(t) = α exp(-β t),
        dâ/dt = Γ_r (R_rᵀ ‖e_s‖ - ω_r â)                                  (7)
        db̂/dt = Γ_u (R_uᵀ ‖e_s‖ - ω_u b̂)                                  (8)

    A term of (9) whose denominator is exactly 0 contributes 0 (so e_s
    exactly 0 gives T^r exactly 0 when ξ = 0). T^n and e_s arrive computed
    (by the Diagram's C++ blocks); this system only adds T^n to T^r, so the
    torque leaves the controller through its checks: ``inputs`` is checked
    before ``signals`` is read (Drake's inverse dynamics abort the process
    on a non-finite state), and a non-finite value raises RuntimeError
    naming the controller input; a non-finite adaptive state or torque
    raises too; with a feedforward table, a time outside ``time_span``
    raises before T^n is read. No NaN becomes a torque. With
    ``check_inputs_first=False`` (for a T^n that stays finite-safe on
    NaN, as the table's affine system does) ``inputs`` is read only to name
    the culprit once ``signals`` is not finite.

    Sampled (``sample_period`` = h): at t_k = k h it reads its input once,
    holds [T, T^n, T^r, e_s, φ̂_r, φ̂_u] (discrete group 1) and advances
    [â, b̂] (group 0) by the exact solution of (7), (8) over one period with
    R_k ‖e_s,k‖ held:

        ĝ_{k+1} = e^{-λωh} ĝ_k + (1 - e^{-λωh}) R_kᵀ ‖e_s,k‖ / ω.

    An initialization event fills the held values with the sample at the
    initial state. With ``computation_delay``, group 2 is the applied torque
    (sample k's torque applied from t_{k+1} on). Outputs are then held
    values only (no direct feedthrough), so the Diagram's C++ blocks feeding
    ``signals`` are evaluated at samples only.

    Args:
        n: number of joints.
        params: the design parameters (validated).
        use_robust_term: if False, T^r ≡ 0; [â, b̂] still adapt.
        sample_period, computation_delay: as in RobustAdaptiveController.
        B_inv: B⁻¹ for the ``actuation`` output, None when B = I.
        time_span: (t_first, t_last) of a feedforward table, or None.
        check_inputs_first: check ``inputs`` before reading ``signals``
            (needed when the blocks computing ``signals`` abort on NaN).
    """

    def __init__(self, n: int, params: RdacParams, *,
                 use_robust_term: bool = True,
                 sample_period: float | None = None,
                 computation_delay: bool = False,
                 B_inv: np.ndarray | None = None,
                 time_span: tuple[float, float] | None = None,
                 check_inputs_first: bool = True):
        super().__init__()
        self.set_name("robust_term")
        self._n = n
        self._p = p = int(params.p)
        self._params = params
        self._m = m = 3 + p + 1
        self._use_robust_term = bool(use_robust_term)
        self._sample_period = sample_period
        self._computation_delay = bool(computation_delay)
        self._B_inv = B_inv
        self._time_span = time_span
        self._check_inputs_first = bool(check_inputs_first)
        self._xi_alpha = float(params.xi_alpha)
        self._xi_beta = float(params.xi_beta)
        # Γ and ω of eqs. (7), (8) over the whole state ĝ = [â, b̂].
        self._gamma = np.concatenate([params.gamma_r(), params.gamma_u()])
        self._omega = np.concatenate([np.full(3, float(params.omega_r)),
                                      np.full(p + 1, float(params.omega_u))])
        self._gamma_omega = self._gamma * self._omega
        self._powers = np.concatenate([np.arange(3.0), np.arange(p + 1.0)])
        initial_state = np.concatenate([params.a_hat_initial,
                                        params.b_hat_initial])

        if sample_period is None:
            self.DeclareContinuousState(BasicVector(initial_state))
            state_ticket = self.xc_ticket()
        else:
            self.DeclareDiscreteState(BasicVector(initial_state))
            self.DeclareDiscreteState(BasicVector(np.zeros(4 * n + 2)))
            if self._computation_delay:
                self.DeclareDiscreteState(BasicVector(np.zeros(n)))
            self.DeclarePeriodicDiscreteUpdateEvent(
                sample_period, 0.0, self._sample)
            self.DeclareInitializationDiscreteUpdateEvent(
                self._initialize_held)
            state_ticket = self.xd_ticket()
            # The leakage factors e^{-λωh} of the exact discretization.
            self._decay = np.exp(-self._gamma_omega * sample_period)

        self._inputs = self.DeclareVectorInputPort(INPUTS,
                                                   BasicVector(5 * n))
        self._signals = self.DeclareVectorInputPort(SIGNALS,
                                                    BasicVector(4 * n))
        self._input_blocks = tuple(zip(
            CHECKED_INPUTS, (slice(0, 2 * n), slice(2 * n, 4 * n),
                             slice(4 * n, 5 * n))))

        if sample_period is None:
            self._solution = self.DeclareCacheEntry(
                description="T^r, T, e_s, φ̂ and d[â, b̂]/dt",
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(_Solution(n, m)),
                    calc=self._calc_solution),
                prerequisites_of_calc={self.all_input_ports_ticket(),
                                       state_ticket, self.time_ticket()})
            solution = self._solution

            def declare(name, size, field):
                def calc(context, output):
                    output.SetFromVector(
                        getattr(solution.Eval(context), field))
                return self.DeclareVectorOutputPort(
                    name, BasicVector(size), calc,
                    prerequisites_of_calc={solution.ticket()})
        else:
            held = {"generalized_force": (1, slice(0, n)),
                    "actuation": (1, slice(0, n)),
                    "T_n": (1, slice(n, 2 * n)),
                    "T_r": (1, slice(2 * n, 3 * n)),
                    "e_s": (1, slice(3 * n, 4 * n)),
                    "phi_hat": (1, slice(4 * n, 4 * n + 2))}
            if self._computation_delay:
                held["generalized_force"] = held["actuation"] = (
                    2, slice(0, n))

            def declare(name, size, field):
                group, rows = held[field]
                B = self._B_inv if field == "actuation" else None

                def calc(context, output):
                    value = context.get_discrete_state(group).value()[rows]
                    output.SetFromVector(value if B is None else B @ value)
                return self.DeclareVectorOutputPort(
                    name, BasicVector(size), calc,
                    prerequisites_of_calc={self.xd_ticket()})

        declare("generalized_force", n, "generalized_force")
        declare("actuation", n, "actuation")
        declare("sliding_variable", n, "e_s")
        declare("nominal_torque", n, "T_n")
        declare("robust_torque", n, "T_r")
        declare("bound_estimates", 2, "phi_hat")
        self.DeclareVectorOutputPort(
            "adaptive_state", BasicVector(m), self._calc_adaptive_state,
            prerequisites_of_calc={state_ticket})

    # ---- state ------------------------------------------------------------
    @property
    def num_adaptive_states(self) -> int:
        return self._m

    def adaptive_state(self, context) -> np.ndarray:
        """[â, b̂] in this system's ``context``."""
        if self._sample_period is None:
            return context.get_continuous_state_vector().CopyToVector()
        return context.get_discrete_state(0).CopyToVector()

    def set_adaptive_state(self, context, x: np.ndarray) -> None:
        """Sets [â, b̂] (checked by the caller) in this system's context."""
        if self._sample_period is None:
            context.get_mutable_continuous_state_vector().SetFromVector(x)
        else:
            context.get_mutable_discrete_state(0).SetFromVector(x)

    # ---- the law ----------------------------------------------------------
    def xi(self, t: float) -> float:
        """ξ(t) = α exp(-β t)."""
        if self._xi_beta == 0.0:
            return self._xi_alpha
        return self._xi_alpha * math.exp(-self._xi_beta * t)

    def _fail_non_finite_input(self, inputs):
        """Raises RuntimeError naming the first non-finite controller input
        (slow path)."""
        for name, rows in self._input_blocks:
            value = inputs[rows]
            if not np.all(np.isfinite(value)):
                raise RuntimeError(
                    f"{WHO}: input port '{name}' has a non-finite value "
                    f"{value}; check the system that drives it (no torque "
                    "is computed from NaN or inf)")

    def _fail_non_finite(self, context, signals, state):
        """Raises RuntimeError naming what is not finite (slow path)."""
        self._fail_non_finite_input(self._inputs.Eval(context))
        if not np.all(np.isfinite(state)):
            raise RuntimeError(
                f"{WHO}: the adaptive state [â, b̂] has a non-finite value "
                f"{state}; the integration diverged")
        n = self._n
        raise RuntimeError(
            f"{WHO}: the torque is not finite at t = {context.get_time()} "
            f"(T^n = {signals[:n]}, e_s = {signals[n:2 * n]}); the state or "
            "the gains overflowed")

    def _law(self, context, sol: _Solution, xi: float | None = None):
        """Fills ``sol`` at ``context``: eq. (9), T = T^n + T^r, φ̂, and the
        regressor drive R ‖e_s‖ of eqs. (7), (8). ``xi`` overrides ξ(t)."""
        t = context.get_time()
        span = self._time_span
        if span is not None and not (span[0] <= t <= span[1]):
            raise RuntimeError(
                f"NominalFeedforwardTable: time t = {t} is outside the "
                f"table's span [{span[0]}, {span[1]}]; build the table over "
                "the whole run")
        n = self._n
        if self._check_inputs_first:
            inputs = self._inputs.Eval(context)
            if not math.isfinite(inputs.sum()):
                self._fail_non_finite_input(inputs)
        if self._sample_period is None:
            state = context.get_continuous_state_vector().CopyToVector()
        else:
            state = context.get_discrete_state(0).CopyToVector()
        signals = self._signals.Eval(context)
        if not math.isfinite(signals.sum() + state.sum()):
            self._fail_non_finite(context, signals, state)
        T_n = signals[:n]
        e_s = signals[n:2 * n]
        x_e = signals[2 * n:]
        e_s_norm = math.sqrt(e_s.dot(e_s))
        x_e_norm = math.sqrt(x_e.dot(x_e))
        # [R_r, R_u] = ‖x_e‖^[0, 1, 2, 0, 1, ..., p], in one call.
        R = np.power(x_e_norm, self._powers)
        phi_r = float(R[:3].dot(state[:3]))
        phi_u = float(R[3:].dot(state[3:]))
        if self._use_robust_term:
            if xi is None:
                xi = self.xi(t)
            gain = 0.0
            # One term of (9) per bound; an exactly zero denominator gives 0.
            for phi in (phi_r, phi_u):
                denominator = e_s_norm * phi + xi
                if denominator != 0.0:
                    gain += phi * phi / denominator
            T_r = -gain * e_s
            T = T_n + T_r
        else:
            T_r = np.zeros(n)
            T = T_n
        if not math.isfinite(T.sum()):
            self._fail_non_finite(context, signals, state)
        sol.generalized_force = T
        sol.actuation = T if self._B_inv is None else self._B_inv @ T
        sol.T_n = T_n
        sol.T_r = T_r
        sol.e_s = e_s
        sol.phi_hat = np.array([phi_r, phi_u])
        sol.R_e_s = R * e_s_norm
        return state

    def _calc_solution(self, context, abstract_value):
        sol = abstract_value.get_mutable_value()
        state = self._law(context, sol)
        # Eqs. (7), (8) side by side: Γ (Rᵀ ‖e_s‖ − ω ĝ) for ĝ = [â, b̂].
        sol.state_rate = self._gamma * sol.R_e_s - self._gamma_omega * state

    def _calc_adaptive_state(self, context, output):
        output.SetFromVector(self.adaptive_state(context))

    def DoCalcTimeDerivatives(self, context, derivatives):
        if self._sample_period is None:
            derivatives.get_mutable_vector().SetFromVector(
                self._solution.Eval(context).state_rate)

    # ---- sampled mode -----------------------------------------------------
    def _sample_law(self, context) -> tuple[_Solution, np.ndarray]:
        """The law at a sample instant t_k: (held values, ĝ_k)."""
        sol = _Solution(self._n, self._m)
        state = self._law(context, sol)
        return sol, state

    def _next_adaptive_state(self, sol: _Solution, state: np.ndarray):
        """ĝ_{k+1}: the exact solution of (7), (8) over one period."""
        return self._decay * state + (1.0 - self._decay) * sol.R_e_s \
            / self._omega

    @staticmethod
    def _held_values(sol: _Solution) -> np.ndarray:
        return np.concatenate([sol.generalized_force, sol.T_n, sol.T_r,
                               sol.e_s, sol.phi_hat])

    def _initialize_held(self, context, discrete_state):
        """At initialization, hold T(0) (and apply it, with a delay) so the
        robot never sees a zero torque the loop did not compute."""
        sol, _ = self._sample_law(context)
        discrete_state.get_mutable_vector(1).SetFromVector(
            self._held_values(sol))
        if self._computation_delay:
            discrete_state.get_mutable_vector(2).SetFromVector(
                sol.generalized_force)

    def _sample(self, context, discrete_state):
        """One sample: compute T_k, hold it, advance [â, b̂] by one period."""
        sol, state = self._sample_law(context)
        discrete_state.get_mutable_vector(0).SetFromVector(
            self._next_adaptive_state(sol, state))
        if self._computation_delay:
            discrete_state.get_mutable_vector(2).SetFromVector(
                context.get_discrete_state(1).value()[:self._n])
        discrete_state.get_mutable_vector(1).SetFromVector(
            self._held_values(sol))
