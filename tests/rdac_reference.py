"""The RobustAdaptiveController as one Python LeafSystem, before it became
a Diagram, kept verbatim as the reference (with the sampling-aware boundary
layer): one Python LeafSystem evaluating the whole law with
ManipulatorDynamics and the rsdac_drake.control.law functions. Tests pin
the Diagram to it (tests/test_controller_diagram.py). Not part of the
package."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from rsdac_drake.control.controller import (ControllerPorts, actuation_inverse,
                                    check_nominal_plant, eval_finite_inputs)
from rsdac_drake.control.dynamics import ManipulatorDynamics
from rsdac_drake.control.feedforward import NominalFeedforwardTable
from rsdac_drake.control.law import (adaptation_rate, chatter_dead_zone,
                             sampling_remedy_mode, regressor_powers, robust_term,
                             sampled_loop_gain, sampled_robust_torque,
                             tracking_signals)
from rsdac_drake.control.params import RdacParams


class _Solution:
    """Everything the law computes at one context (the cache entry value).
    Context.Clone() deep-copies it; its ManipulatorDynamics then clones the
    nominal plant context, so each controller context has its own."""

    def __init__(self, plant: MultibodyPlant | None, n: int, m: int):
        # The nominal plant's own context, one per controller context.
        self.dynamics = (ManipulatorDynamics(plant) if plant is not None
                         else None)
        self.generalized_force = np.zeros(n)
        self.actuation = np.zeros(n)
        self.e_s = np.zeros(n)
        self.T_n = np.zeros(n)
        self.T_r = np.zeros(n)
        self.phi_hat = np.zeros(2)
        self.R_e_s = np.zeros(m)
        self.state_rate = np.zeros(m)


class ReferenceRdac(ControllerPorts, LeafSystem):
    r"""Robust decentralized adaptive controller (RDAC), eqs. (2), (7)-(9).

    @system
    name: RobustAdaptiveController
    input_ports:
    - estimated_state       (q, q̇; 2n)
    - desired_state         (q_d, q̇_d; 2n)
    - desired_acceleration  (q̈_d; n)
    output_ports:
    - generalized_force     (T; n, generalized-velocity order)
    - actuation             (B⁻¹ T; n, actuator order)
    - sliding_variable      (e_s; n)
    - nominal_torque        (T^n; n)
    - robust_torque         (T^r; n)
    - bound_estimates       ([φ̂_r, φ̂_u]; 2)
    - adaptive_state        ([â, b̂]; 3 + p + 1)
    @endsystem

    With e = q - q_d, ė = q̇ - q̇_d, x_e = (e, ė),
    ė_r = q̇_d - μ e, ë_r = q̈_d - μ ė and e_s = ė + μ e, the torque is

        T   = T^n + T^r                                                  (2)
        T^n = M₀(q_d) ë_r + C₀(q_d, q̇_d) ė_r + G₀(q_d) - k_a e_s
        T^r = -φ̂_r² e_s / (‖e_s‖ φ̂_r + ξ) - φ̂_u² e_s / (‖e_s‖ φ̂_u + ξ)    (9)
        φ̂_r = R_r â,  φ̂_u = R_u b̂,
        R_r = [1, ‖x_e‖, ‖x_e‖²],  R_u = [1, ‖x_e‖, ..., ‖x_e‖^p],
        ξ(t) = α exp(-β t),

    and the continuous state [â, b̂] follows the σ-modified laws

        dâ/dt = Γ_r (R_rᵀ ‖e_s‖ - ω_r â)                                  (7)
        db̂/dt = Γ_u (R_uᵀ ‖e_s‖ - ω_u b̂)                                  (8)

    M₀, C₀, G₀ come from ``nominal_plant`` and are evaluated on the desired
    trajectory (q_d, q̇_d), never on the measured state. C₀ is the
    Christoffel-symbol Coriolis matrix (Property 2), so C₀(q_d, q̇_d) ė_r is
    unique; it is computed by polarization of the plant's bias term. A robust
    term whose denominator is exactly 0 contributes 0. ``generalized_force``
    has the meaning of the output of that name of Drake's
    InverseDynamicsController: connect it to the true plant's
    ``applied_generalized_force`` input, or connect ``actuation`` to its
    ``actuation`` input.

    Args:
        nominal_plant: a finalized, fully actuated float MultibodyPlant with
            nq == nv == number of actuators: the model the controller
            believes in (M₀, C₀, G₀). It is not owned; keep it alive. The
            controller keeps one context for it per controller context (in a
            cache entry), so one controller serves many simulator contexts.
        params: the design parameters (:class:`RdacParams`).
        feedforward: optional :class:`NominalFeedforwardTable` along the
            desired trajectory (paper feature ii). When given, M₀, C₀, G₀ are
            read from it at the context time instead of being computed online.
        use_robust_term: if False, T^r ≡ 0 (the "nominal only" baseline);
            [â, b̂] still follow (7), (8) as a diagnostic.
        sample_period: None (default) for the continuous-time law above.
            A period h > 0 makes the controller sampled, as a robot's torque
            loop runs: at each t_k = k h it reads its inputs, computes T_k
            and holds it (zero-order hold) until t_{k+1}; [â, b̂] becomes
            discrete state, updated by the exact solution of (7), (8) over
            one period with the sample's R ‖e_s‖ held:
            ĝ_{k+1} = e^{-λωh} ĝ_k + (1 - e^{-λωh}) R_kᵀ ‖e_s,k‖ / ω.
            All outputs are then held sample values (no direct feedthrough).
        computation_delay: with ``sample_period``, apply the torque computed
            at sample k only from sample k + 1 on (one-sample delay, as a
            real control loop has). ``generalized_force`` and ``actuation``
            are delayed; the diagnostic outputs show sample k's values.
        sampling_remedy: as RobustAdaptiveController's: True (the
            default) or "dead_zone" for the dead zone of the adaptation
            (with the boundary layer as its safety net where
            h k_a > ρ λ_min(M₀)), "boundary_layer", or False for the
            paper's law sampled as is (docs/sampled.md).

    State: continuous [â (3), b̂ (p + 1)] by default. Sampled: discrete group
    0 = [â, b̂]; group 1 = the held sample [T, T^n, T^r, e_s, φ̂_r, φ̂_u]
    (4n + 2); with ``computation_delay``, group 2 = the applied torque (n).
    An initialization event fills the held values with the sample at the
    initial state (and, with a delay, the applied torque too).

    Raises:
        ValueError: bad ``params`` or an unsuitable ``nominal_plant`` (the
            message says which rule and why).
        RuntimeError (during simulation): a non-finite value on an input port
            or in the adaptive state (the message names it). A NaN never
            becomes a torque.
    """

    def __init__(self, nominal_plant: MultibodyPlant, params: RdacParams, *,
                 feedforward: NominalFeedforwardTable | None = None,
                 use_robust_term: bool = True,
                 sample_period: float | None = None,
                 computation_delay: bool = False,
                 sampling_remedy: bool | str = True):
        super().__init__()
        who = "RobustAdaptiveController"
        if not isinstance(params, RdacParams):
            raise ValueError(f"{who}: params must be an RdacParams; got "
                             f"{type(params).__name__}")
        params.validate()
        check_nominal_plant(nominal_plant, who)
        n = nominal_plant.num_velocities()
        if feedforward is not None:
            if not isinstance(feedforward, NominalFeedforwardTable):
                raise ValueError(
                    f"{who}: feedforward must be a NominalFeedforwardTable; "
                    f"got {type(feedforward).__name__}")
            if feedforward.num_joints != n:
                raise ValueError(
                    f"{who}: the feedforward table has "
                    f"{feedforward.num_joints} joints, the plant {n}")
        if sample_period is not None:
            h = sample_period
            if (isinstance(h, bool) or not isinstance(h, (int, float))
                    or not np.isfinite(h) or h <= 0.0):
                raise ValueError(
                    f"{who}: sample_period must be a finite number > 0 "
                    f"(seconds) or None for the continuous law; got {h!r}")
            sample_period = float(h)
        elif computation_delay:
            raise ValueError(
                f"{who}: computation_delay=True needs a sample_period (a "
                "one-sample delay is defined for the sampled controller)")
        self._sample_period = sample_period
        # The sampling-aware boundary layer (docs/sampled.md): sampled only.
        mode = sampling_remedy_mode(sampling_remedy)
        self._remedy = mode if sample_period is not None else None
        self._sampling_remedy = self._remedy is not None
        self._loop_gain = sampled_loop_gain(computation_delay)
        self._computation_delay = bool(computation_delay)
        self._plant = nominal_plant
        self._params = params
        self._table = feedforward
        self._use_robust_term = bool(use_robust_term)
        self._n = n
        self._p = int(params.p)
        self._mu = params.per_joint("mu", n)
        self._k_a = params.per_joint("k_a", n)
        self._k_a_max = float(np.max(self._k_a))
        self._gamma_r = params.gamma_r()
        self._gamma_u = params.gamma_u()
        self._omega_r = float(params.omega_r)
        self._omega_u = float(params.omega_u)
        m = 3 + self._p + 1
        # Γ and ω of eqs. (7), (8) over the whole state [â, b̂].
        self._gamma = np.concatenate([self._gamma_r, self._gamma_u])
        self._omega = np.concatenate([np.full(3, self._omega_r),
                                      np.full(self._p + 1, self._omega_u)])
        self._powers = np.concatenate([np.arange(3.0),
                                       np.arange(self._p + 1.0)])
        self._B_inv = actuation_inverse(nominal_plant)
        self._num_states = m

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
        if sample_period is not None:
            self._decay = np.exp(-self._gamma * self._omega * sample_period)

        self._estimated_state = self.DeclareVectorInputPort(
            "estimated_state", BasicVector(2 * n))
        self._desired_state = self.DeclareVectorInputPort(
            "desired_state", BasicVector(2 * n))
        self._desired_acceleration = self.DeclareVectorInputPort(
            "desired_acceleration", BasicVector(n))

        plant_for_cache = None if feedforward is not None else nominal_plant
        self._solution = self.DeclareCacheEntry(
            description="RDAC solution (torques, e_s, φ̂, state rate)",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    _Solution(plant_for_cache, n, m)),
                calc=self._calc_solution),
            prerequisites_of_calc={self.all_input_ports_ticket(),
                                   state_ticket, self.time_ticket()})

        if sample_period is None:
            def declare(name, size, field):
                def calc(context, output):
                    output.SetFromVector(
                        getattr(self._solution.Eval(context), field))
                return self.DeclareVectorOutputPort(
                    name, BasicVector(size), calc,
                    prerequisites_of_calc={self._solution.ticket()})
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
                B_inv = self._B_inv if field == "actuation" else None
                # (None also when B = I: then actuation is T itself.)

                def calc(context, output):
                    value = context.get_discrete_state(group).value()[rows]
                    output.SetFromVector(
                        value if B_inv is None else B_inv @ value)
                return self.DeclareVectorOutputPort(
                    name, BasicVector(size), calc,
                    prerequisites_of_calc={self.xd_ticket()})

        self._generalized_force = declare("generalized_force", n,
                                          "generalized_force")
        self._actuation = declare("actuation", n, "actuation")
        declare("sliding_variable", n, "e_s")
        declare("nominal_torque", n, "T_n")
        declare("robust_torque", n, "T_r")
        declare("bound_estimates", 2, "phi_hat")
        self.DeclareVectorOutputPort(
            "adaptive_state", BasicVector(m), self._calc_adaptive_state,
            prerequisites_of_calc={state_ticket})

    # ---- accessors ----------------------------------------------------------
    @property
    def params(self) -> RdacParams:
        return self._params

    @property
    def num_joints(self) -> int:
        return self._n

    @property
    def sample_period(self) -> float | None:
        """The sampling period h, or None for the continuous law."""
        return self._sample_period

    @property
    def sampling_remedy(self) -> bool:
        """True if the sampled law raises ξ to its sampling-aware boundary
        layer (docs/sampled.md); always False for the continuous law."""
        return self._sampling_remedy

    def _adaptive_state(self, context) -> np.ndarray:
        if self._sample_period is None:
            return context.get_continuous_state_vector().CopyToVector()
        return context.get_discrete_state(0).CopyToVector()

    def get_adaptive_state(self, context):
        """(â, b̂) in ``context`` (this system's context)."""
        x = self._adaptive_state(context)
        return x[:3].copy(), x[3:].copy()

    def set_adaptive_state(self, context, a_hat, b_hat) -> None:
        """Sets (â, b̂) in ``context``, after checking sizes and values (a
        wrong-size state would abort the process inside Drake)."""
        a_hat = np.asarray(a_hat, dtype=float).reshape(-1)
        b_hat = np.asarray(b_hat, dtype=float).reshape(-1)
        if a_hat.size != 3 or b_hat.size != self._p + 1:
            raise ValueError(
                f"RobustAdaptiveController.set_adaptive_state: â needs 3 "
                f"values and b̂ needs p + 1 = {self._p + 1}; got "
                f"{a_hat.size} and {b_hat.size}")
        x = np.concatenate([a_hat, b_hat])
        if not np.all(np.isfinite(x)) or np.any(x < 0.0):
            raise ValueError(
                "RobustAdaptiveController.set_adaptive_state: â and b̂ must "
                f"be finite and >= 0; got â = {a_hat}, b̂ = {b_hat}")
        if self._sample_period is None:
            context.get_mutable_continuous_state_vector().SetFromVector(x)
        else:
            context.get_mutable_discrete_state(0).SetFromVector(x)

    # ---- computation ------------------------------------------------------
    def _calc_solution(self, context, abstract_value):
        sol = abstract_value.get_mutable_value()
        n = self._n
        x, x_d, a_d = eval_finite_inputs(
            "RobustAdaptiveController", context,
            (self._estimated_state, self._desired_state,
             self._desired_acceleration))
        state = self._adaptive_state(context)
        if not math.isfinite(state.sum()):
            raise RuntimeError(
                "RobustAdaptiveController: the adaptive state [â, b̂] has a "
                f"non-finite value {state}; the integration diverged")
        a_hat, b_hat = state[:3], state[3:]
        q, v = x[:n], x[n:]
        q_d, v_d = x_d[:n], x_d[n:]
        t = context.get_time()

        s = tracking_signals(q, v, q_d, v_d, a_d, self._mu)
        M0 = None
        if self._table is not None:
            M0, C0, G0 = self._table.eval(t)
            T_model = M0 @ s.e_r_ddot + C0 @ s.e_r_dot + G0
        else:
            # M₀(q_d) ë_r + C₀(q_d, q̇_d) ė_r + G₀(q_d), in one pass.
            T_model = sol.dynamics.manipulator_torque(q_d, v_d, s.e_r_dot,
                                                      s.e_r_ddot)
        T_n = T_model - self._k_a * s.e_s

        e_s_norm = math.sqrt(s.e_s @ s.e_s)
        # [R_r, R_u] = ‖x_e‖^[0, 1, 2, 0, 1, ..., p], in one call.
        R = regressor_powers(s.x_e_norm, self._powers)
        phi_r = float(R[:3] @ a_hat)
        phi_u = float(R[3:] @ b_hat)
        if self._use_robust_term:
            xi = self._params.xi(t)
            if M0 is None and self._remedy is not None:
                M0 = sol.dynamics.mass_matrix(q_d)
            net = (self._remedy == "dead_zone"
                   and self._sample_period * self._k_a_max
                   > self._loop_gain * np.linalg.eigvalsh(M0)[0])
            if self._remedy == "boundary_layer" or net:
                # Eq. (9) with ξ_i = max(ξ, h Φ̂² / max(ρ m_i − h k_a,
                # ρ m_i / 2)) along each eigen-direction m_i of M₀(q_d,k)
                # (the dead zone's safety net: only where h k_a > ρ m_i).
                T_r = sampled_robust_torque(
                    phi_r, phi_u, s.e_s, e_s_norm, xi, self._sample_period,
                    self._k_a_max, M0, self._loop_gain,
                    pd_gain_threshold=self._loop_gain if net else None)
            else:
                T_r = (robust_term(phi_r, s.e_s, e_s_norm, xi)
                       + robust_term(phi_u, s.e_s, e_s_norm, xi))
        else:
            T_r = np.zeros(n)
        T = T_n + T_r
        if not math.isfinite(T.sum()):
            raise RuntimeError(
                f"RobustAdaptiveController: the torque is not finite at t = "
                f"{t} (T^n = {T_n}, T^r = {T_r}); the state or the gains "
                "overflowed")

        sol.generalized_force = T
        sol.actuation = T if self._B_inv is None else self._B_inv @ T
        sol.e_s = s.e_s
        sol.T_n = T_n
        sol.T_r = T_r
        sol.phi_hat = np.array([phi_r, phi_u])
        sol.R_e_s = R * e_s_norm
        # Eqs. (7), (8) side by side: Γ (Rᵀ ‖e_s‖ − ω ĝ) for ĝ = [â, b̂].
        sol.state_rate = adaptation_rate(self._gamma, R, e_s_norm,
                                         self._omega, state)

    def _calc_adaptive_state(self, context, output):
        output.SetFromVector(self._adaptive_state(context))

    def DoCalcTimeDerivatives(self, context, derivatives):
        if self._sample_period is None:
            derivatives.get_mutable_vector().SetFromVector(
                self._solution.Eval(context).state_rate)

    def _held_values(self, sol) -> np.ndarray:
        return np.concatenate([sol.generalized_force, sol.T_n, sol.T_r,
                               sol.e_s, sol.phi_hat])

    def _initialize_held(self, context, discrete_state):
        """At initialization, hold T(0) (and apply it, with a delay) so the
        robot never sees a zero torque the loop did not compute."""
        sol = self._solution.Eval(context)
        discrete_state.get_mutable_vector(1).SetFromVector(
            self._held_values(sol))
        if self._computation_delay:
            discrete_state.get_mutable_vector(2).SetFromVector(
                sol.generalized_force)

    def _drive(self, context, sol) -> np.ndarray:
        """R ‖e_s,k‖, or with the dead zone R max(0, ‖e_s,k‖ − δ_k)."""
        e_s_norm = math.sqrt(sol.e_s @ sol.e_s)
        if (self._remedy != "dead_zone" or not self._use_robust_term
                or e_s_norm == 0.0):
            return sol.R_e_s
        n = self._n
        previous = context.get_discrete_state(1).value()[3 * n:4 * n]
        R = sol.R_e_s / e_s_norm
        delta = chatter_dead_zone(sol.e_s, previous, sol.phi_hat[0],
                                  sol.phi_hat[1], R, self._omega,
                                  self._computation_delay)
        return R * max(0.0, e_s_norm - delta)

    def _sample(self, context, discrete_state):
        """One sample: compute T_k, hold it, advance [â, b̂] by one period."""
        sol = self._solution.Eval(context)
        a_hat, b_hat = self.get_adaptive_state(context)
        state = np.concatenate([a_hat, b_hat])
        discrete_state.get_mutable_vector(0).SetFromVector(
            self._decay * state
            + (1.0 - self._decay) * self._drive(context, sol) / self._omega)
        if self._computation_delay:
            discrete_state.get_mutable_vector(2).SetFromVector(
                context.get_discrete_state(1).value()[:self._n])
        discrete_state.get_mutable_vector(1).SetFromVector(
            self._held_values(sol))
