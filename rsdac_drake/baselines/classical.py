"""Baseline controllers compared against RDAC, with gains matched to it.

Three baselines, all with the port names of Drake's
InverseDynamicsController (inputs ``estimated_state``, ``desired_state``,
``desired_acceleration``; outputs ``generalized_force``, ``actuation``), so
any of them drops into the wiring of :class:`RobustAdaptiveController`:

- :func:`make_idc`: Drake's InverseDynamicsController on the nominal plant
  (computed torque with the *measured* state), gains given or from
  :func:`matched_idc_gains` (:func:`baseline_gains`);
- :class:`PdGravityController`: PD plus nominal gravity compensation, gains
  from :func:`matched_pd_gains`;
- :class:`SlidingModeController`: RDAC's T^n plus a discontinuous robust
  term with a *fixed*, known bound, the design the paper argues against.

Matched poles, InverseDynamicsController. Linearized about e = 0 with a
decoupled inertia m_i (the diagonal of M₀ at a reference configuration),
RDAC's nominal loop on joint i is

    m_i ė_s = -k_a e_s,   ė = -μ e + e_s   →   (s + μ)(s + k_a / m_i),

and Drake's InverseDynamicsController gives ë + k_d ė + k_p e = 0. The same
poles need

    k_p,i = μ k_a / m_i,    k_d,i = μ + k_a / m_i,    k_i = 0.

Matched poles, PD + gravity. T = G₀(q) - k_p e - k_d ė has torque-level
gains: with the same decoupled linearization (gravity cancelled, the desired
motion slow) joint i is m_i ë + k_d,i ė + k_p,i e = 0, and

    m_i s² + k_d,i s + k_p,i = (m_i s + k_a)(s + μ)

needs

    k_p,i = μ k_a,    k_d,i = k_a + μ m_i.

The PD law has no feedforward of q̈_d: it regulates, and lags a moving q_d
(which is the point of comparing it).
"""

from __future__ import annotations

import math
import numbers
from typing import Sequence, Union

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from ..control.controller import (ControllerPorts, actuation_inverse,
                         check_nominal_plant, eval_finite_inputs)
from ..control.dynamics import ManipulatorDynamics
from ..control.law import tracking_signals
from ..control.params import RdacParams


def matched_idc_gains(nominal_plant: MultibodyPlant, params: RdacParams,
                      q_ref) -> tuple[np.ndarray, np.ndarray]:
    """(k_p, k_d) per joint giving the poles -μ and -k_a / m_i of RDAC's PD
    part, with m_i = M₀(q_ref)_ii."""
    n = nominal_plant.num_velocities()
    m = np.diag(ManipulatorDynamics(nominal_plant).mass_matrix(q_ref))
    mu = params.per_joint("mu", n)
    k_a = params.per_joint("k_a", n)
    return mu * k_a / m, mu + k_a / m


def baseline_gains(kind: str, nominal_plant: MultibodyPlant,
                   params: RdacParams, q_ref, kp=None, kd=None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(k_p, k_d) per joint of the ``idc`` or ``pd_gravity`` baseline: the
    explicit ``kp``, ``kd`` when given (a number or one per joint; idc's per
    unit of nominal inertia, 1/s² and 1/s; pd_gravity's in N m/rad and N m
    s/rad), each one not given matched to ``params``' poles at ``q_ref``
    (:func:`matched_idc_gains`, :func:`matched_pd_gains`)."""
    if kind not in ("idc", "pd_gravity"):
        raise ValueError(f"baseline_gains: kind must be idc or pd_gravity; "
                         f"got {kind!r}")
    if kp is None or kd is None:
        rule = matched_idc_gains if kind == "idc" else matched_pd_gains
        matched_kp, matched_kd = rule(nominal_plant, params, q_ref)
    n = nominal_plant.num_velocities()
    who = f"baseline_gains ({kind})"
    return (matched_kp if kp is None else _per_joint_gain(
                who, "kp", "k_p, the position gain", kp, n),
            matched_kd if kd is None else _per_joint_gain(
                who, "kd", "k_d, the velocity gain", kd, n))


def make_idc(nominal_plant: MultibodyPlant, params: RdacParams, q_ref,
             kp=None, kd=None) -> InverseDynamicsController:
    """Drake's InverseDynamicsController on the nominal plant, with a
    reference acceleration input; its gains ``kp``, ``kd`` (per unit of
    nominal inertia, a number or one per joint, as Drake takes them) or,
    when not given, matched to ``params`` (:func:`baseline_gains`)."""
    check_nominal_plant(nominal_plant, "make_idc")
    kp, kd = baseline_gains("idc", nominal_plant, params, q_ref, kp, kd)
    return InverseDynamicsController(
        robot=nominal_plant, kp=kp, ki=np.zeros_like(kp), kd=kd,
        has_reference_acceleration=True)


def matched_pd_gains(nominal_plant: MultibodyPlant, params: RdacParams,
                     q_ref) -> tuple[np.ndarray, np.ndarray]:
    """Torque-level (k_p, k_d) per joint for :class:`PdGravityController`
    giving m_i ë + k_d ė + k_p e = 0 the poles -μ and -k_a / m_i of RDAC's PD
    part: k_p = μ k_a, k_d = k_a + μ m_i, with m_i = M₀(q_ref)_ii."""
    check_nominal_plant(nominal_plant, "matched_pd_gains")
    n = nominal_plant.num_velocities()
    q_ref = np.asarray(q_ref, dtype=float).reshape(-1)
    if q_ref.size != n or not np.all(np.isfinite(q_ref)):
        raise ValueError(
            f"matched_pd_gains: q_ref must have {n} finite values (one per "
            f"joint of the nominal plant); got {q_ref.tolist()!r}")
    m = np.diag(ManipulatorDynamics(nominal_plant).mass_matrix(q_ref))
    mu = params.per_joint("mu", n)
    k_a = params.per_joint("k_a", n)
    return mu * k_a, k_a + mu * m


# ---------------------------------------------------------------------------
# Shared machinery of the LeafSystem baselines
# ---------------------------------------------------------------------------
class _Scratch:
    """The cache entry value: a nominal-plant context of its own (one per
    controller context; ManipulatorDynamics clones it with the context) and
    the last computed torques."""

    def __init__(self, plant: MultibodyPlant, n: int):
        self.dynamics = ManipulatorDynamics(plant)
        self.generalized_force = np.zeros(n)
        self.actuation = np.zeros(n)
        self.e_s = np.zeros(n)
        self.T_n = np.zeros(n)
        self.T_r = np.zeros(n)


class _JointTorqueController(ControllerPorts, LeafSystem):
    """Ports, checks and the per-context cache shared by the baselines."""

    _WHO = "baseline"

    def __init__(self, nominal_plant: MultibodyPlant):
        super().__init__()
        check_nominal_plant(nominal_plant, self._WHO)
        n = nominal_plant.num_velocities()
        self._plant = nominal_plant
        self._n = n
        self._B_inv = actuation_inverse(nominal_plant)
        self._estimated_state = self.DeclareVectorInputPort(
            "estimated_state", BasicVector(2 * n))
        self._desired_state = self.DeclareVectorInputPort(
            "desired_state", BasicVector(2 * n))
        self._desired_acceleration = self.DeclareVectorInputPort(
            "desired_acceleration", BasicVector(n))

    def _declare_cache_and_outputs(self, inputs_used, outputs):
        """One cache entry computed from ``inputs_used`` (ports), and an
        output port per (name, field of _Scratch)."""
        self._scratch = self.DeclareCacheEntry(
            description=f"{self._WHO} torques (per-context nominal plant)",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    _Scratch(self._plant, self._n)),
                calc=self._calc_scratch),
            prerequisites_of_calc={self.input_port_ticket(port.get_index())
                                   for port in inputs_used})
        ports = {}
        for name, field in outputs:
            def calc(context, output, field=field):
                output.SetFromVector(
                    getattr(self._scratch.Eval(context), field))
            ports[name] = self.DeclareVectorOutputPort(
                name, BasicVector(self._n), calc,
                prerequisites_of_calc={self._scratch.ticket()})
        self._generalized_force = ports["generalized_force"]
        self._actuation = ports["actuation"]

    @property
    def num_joints(self) -> int:
        return self._n

    @property
    def nominal_plant(self) -> MultibodyPlant:
        """The nominal model the law computes with."""
        return self._plant

    # ---- computation ------------------------------------------------------
    def _eval_finite(self, context, *ports) -> list[np.ndarray]:
        return eval_finite_inputs(self._WHO, context, ports)

    def _finish(self, scratch, T, context) -> None:
        if not math.isfinite(T.sum()):
            raise RuntimeError(
                f"{self._WHO}: the torque is not finite at t = "
                f"{context.get_time()} ({T}); the state or the gains "
                "overflowed")
        scratch.generalized_force = T
        scratch.actuation = T if self._B_inv is None else self._B_inv @ T

    def _calc_scratch(self, context, abstract_value):
        raise NotImplementedError


def _per_joint_gain(who: str, name: str, meaning: str, value, n: int,
                    *, allow_zero: bool = False) -> np.ndarray:
    rule = ">= 0" if allow_zero else "> 0"
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        array = None
    if (array is None or array.ndim > 1
            or (array.ndim == 1 and array.size != n)):
        raise ValueError(
            f"{who}: {name} ({meaning}) must be a number or {n} numbers "
            f"(one per joint); got {value!r}")
    if not np.all(np.isfinite(array)) or not np.all(
            array >= 0.0 if allow_zero else array > 0.0):
        raise ValueError(
            f"{who}: {name} ({meaning}) must be finite and {rule}; got "
            f"{value!r}")
    return np.broadcast_to(array, (n,)).astype(float)


# ---------------------------------------------------------------------------
# PD + gravity
# ---------------------------------------------------------------------------
class PdGravityController(_JointTorqueController):
    r"""PD control with nominal gravity compensation at the measured q.

    @system
    name: PdGravityController
    input_ports:
    - estimated_state       (q, q̇; 2n)
    - desired_state         (q_d, q̇_d; 2n)
    - desired_acceleration  (q̈_d; n; accepted and ignored)
    output_ports:
    - generalized_force     (T; n, generalized-velocity order)
    - actuation             (B⁻¹ T; n, actuator order)
    @endsystem

    With e = q - q_d and ė = q̇ - q̇_d,

        T = G₀(q) - k_p e - k_d ė

    with diagonal torque-level gains k_p, k_d (N m/rad, N m s/rad). G₀ comes
    from ``nominal_plant`` at the *measured* q. ``desired_acceleration``
    exists only so the controller drops into the same wiring as RDAC and
    Drake's InverseDynamicsController; it is never evaluated (so it may be
    left unconnected) and no output depends on it.
    :func:`matched_pd_gains` gives gains with RDAC's linearized poles.

    Args:
        nominal_plant: a finalized, fully actuated float MultibodyPlant with
            nq == nv (G₀). Not owned; keep it alive. One plant context per
            controller context lives in a cache entry.
        kp: k_p > 0, a number or one per joint.
        kd: k_d > 0, a number or one per joint.

    Raises:
        ValueError: an unsuitable plant or gains (the message says which).
        RuntimeError (during simulation): a non-finite value on
            ``estimated_state`` or ``desired_state`` (named).
    """

    _WHO = "PdGravityController"

    def __init__(self, nominal_plant: MultibodyPlant, kp, kd):
        super().__init__(nominal_plant)
        n = self._n
        self._kp = _per_joint_gain(self._WHO, "kp", "k_p, the position gain",
                                   kp, n)
        self._kd = _per_joint_gain(self._WHO, "kd", "k_d, the velocity gain",
                                   kd, n)
        self._declare_cache_and_outputs(
            [self._estimated_state, self._desired_state],
            [("generalized_force", "generalized_force"),
             ("actuation", "actuation")])

    @property
    def kp(self) -> np.ndarray:
        return self._kp.copy()

    @property
    def kd(self) -> np.ndarray:
        return self._kd.copy()

    def _calc_scratch(self, context, abstract_value):
        scratch = abstract_value.get_mutable_value()
        n = self._n
        x, x_d = self._eval_finite(context, self._estimated_state,
                                   self._desired_state)
        q = x[:n]
        e = q - x_d[:n]
        e_dot = x[n:] - x_d[n:]
        T = scratch.dynamics.gravity(q) - self._kp * e - self._kd * e_dot
        self._finish(scratch, T, context)


# ---------------------------------------------------------------------------
# Sliding mode with a fixed bound
# ---------------------------------------------------------------------------
Bound = Union[float, Sequence[float]]


def _bound_coefficients(who: str, bound) -> np.ndarray:
    if isinstance(bound, bool):
        raise ValueError(f"{who}: bound must be a number or a sequence of "
                         f"polynomial coefficients; got {bound!r}")
    if isinstance(bound, numbers.Real):
        if not (np.isfinite(bound) and bound > 0.0):
            raise ValueError(f"{who}: bound (ρ, the fixed bound of the "
                             f"uncertainty) must be finite and > 0; got "
                             f"{bound!r}")
        return np.array([float(bound)])
    try:
        rho = np.asarray(bound, dtype=float)
    except (TypeError, ValueError):
        rho = None
    if rho is None or rho.ndim != 1 or rho.size == 0:
        raise ValueError(
            f"{who}: bound must be a number ρ > 0 or a flat, non-empty "
            f"sequence [ρ0, ρ1, ...] of ρ(‖x_e‖) = Σ ρ_j ‖x_e‖^j; got "
            f"{bound!r}")
    if not np.all(np.isfinite(rho)) or np.any(rho < 0.0) or not np.any(
            rho > 0.0):
        raise ValueError(
            f"{who}: bound coefficients [ρ0, ρ1, ...] must be finite, >= 0 "
            f"and not all 0; got {bound!r}")
    return rho


class SlidingModeController(_JointTorqueController):
    r"""RDAC's nominal torque plus a sliding-mode term with a fixed bound.

    @system
    name: SlidingModeController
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
    @endsystem

    The classical robust design the paper argues against: the bound on the
    uncertainty must be known in advance and is not adapted. With the signals
    of :func:`rsdac_drake.control.law.tracking_signals`,

        T   = T^n + T^r
        T^n = M₀(q_d) ë_r + C₀(q_d, q̇_d) ė_r + G₀(q_d) - k_a e_s   (eq. 2)
        T^r = -ρ(‖x_e‖) e_s / ‖e_s‖              (0 at e_s = 0)
        ρ(‖x_e‖) = Σ_j ρ_j ‖x_e‖^j               (``bound``; a number is ρ0)

    T^n is RDAC's, term for term.

    With ``boundary_layer`` ε > 0 the term is -ρ e_s / max(‖e_s‖, ε): the
    same outside the ball ‖e_s‖ < ε, linear (gain ρ/ε) inside it.

    Stiffness: with ε = 0 the right-hand side is discontinuous on e_s = 0.
    Once the loop reaches the surface, an error-controlled integrator keeps
    crossing it and shrinks its steps until the chatter fits its accuracy;
    runs are correct but slow, and the torque chatters at the step rate. Use
    a fixed-step integrator, a discrete plant, or ε > 0 for long runs
    (inside the layer the gain is ρ/ε, so a small ε is stiff too). Measured
    on the two-link demo set-up (ρ = 5 + 20 ‖x_e‖, the default RK3 at
    accuracy 1e-4, drake 1.51.1): 2 s took 22,000 steps and 7.7 s of wall
    time with ε = 0, 1,000 steps and 0.3 s with ε = 0.05.

    Args:
        nominal_plant: a finalized, fully actuated float MultibodyPlant with
            nq == nv (M₀, C₀, G₀). Not owned; keep it alive.
        params: an :class:`RdacParams`; only ``mu`` and ``k_a`` are used.
        bound: ρ > 0 (N m), or coefficients [ρ0, ρ1, ...] (each >= 0, not
            all 0; ρ_j in N m / unit^j).
        boundary_layer: ε >= 0 (the unit of e_s, rad/s); default 0 (the
            discontinuous law).

    Raises:
        ValueError: an unsuitable plant, params or bound (named).
        RuntimeError (during simulation): a non-finite value on an input port
            (named).
    """

    _WHO = "SlidingModeController"

    def __init__(self, nominal_plant: MultibodyPlant, params: RdacParams,
                 bound: Bound, *, boundary_layer: float = 0.0):
        if not isinstance(params, RdacParams):
            raise ValueError(f"{self._WHO}: params must be an RdacParams; "
                             f"got {type(params).__name__}")
        params.validate()
        super().__init__(nominal_plant)
        n = self._n
        self._mu = params.per_joint("mu", n)
        self._k_a = params.per_joint("k_a", n)
        self._rho = _bound_coefficients(self._WHO, bound)
        eps = boundary_layer
        if (isinstance(eps, bool) or not isinstance(eps, numbers.Real)
                or not np.isfinite(eps) or eps < 0.0):
            raise ValueError(
                f"{self._WHO}: boundary_layer (ε, the width of the layer "
                f"around e_s = 0) must be a finite number >= 0; got {eps!r}")
        self._epsilon = float(eps)
        self._declare_cache_and_outputs(
            [self._estimated_state, self._desired_state,
             self._desired_acceleration],
            [("generalized_force", "generalized_force"),
             ("actuation", "actuation"), ("sliding_variable", "e_s"),
             ("nominal_torque", "T_n"), ("robust_torque", "T_r")])

    @property
    def bound_coefficients(self) -> np.ndarray:
        """[ρ0, ρ1, ...]."""
        return self._rho.copy()

    @property
    def boundary_layer(self) -> float:
        return self._epsilon

    def bound(self, x_e_norm: float) -> float:
        """ρ(‖x_e‖) = Σ_j ρ_j ‖x_e‖^j."""
        return float(self._rho @ (x_e_norm ** np.arange(self._rho.size,
                                                        dtype=float)))

    def _calc_scratch(self, context, abstract_value):
        scratch = abstract_value.get_mutable_value()
        n = self._n
        x, x_d, a_d = self._eval_finite(
            context, self._estimated_state, self._desired_state,
            self._desired_acceleration)
        q_d, v_d = x_d[:n], x_d[n:]
        s = tracking_signals(x[:n], x[n:], q_d, v_d, a_d, self._mu)
        # M₀(q_d) ë_r + C₀(q_d, q̇_d) ė_r + G₀(q_d), in one pass.
        T_n = (scratch.dynamics.manipulator_torque(q_d, v_d, s.e_r_dot,
                                                   s.e_r_ddot)
               - self._k_a * s.e_s)
        denominator = max(math.sqrt(s.e_s @ s.e_s), self._epsilon)
        if denominator == 0.0:
            T_r = np.zeros(n)
        else:
            T_r = (-self.bound(s.x_e_norm) / denominator) * s.e_s
        scratch.e_s = s.e_s
        scratch.T_n = T_n
        scratch.T_r = T_r
        self._finish(scratch, T_n + T_r, context)
