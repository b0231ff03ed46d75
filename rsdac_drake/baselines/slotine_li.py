"""The centralized adaptive baseline: Slotine-Li parameter adaptation, with
the regressor of :mod:`rsdac_drake.baselines.regressor`, as a Drake LeafSystem.

RDAC adapts bounds on the uncertainty; Slotine-Li adapts the robot's lumped
inertial parameters θ (the paper's point iii). Both read the same signals
(:func:`rsdac_drake.control.law.tracking_signals`), so the two laws sit side by side
in docs/slotine_li.md.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import Optional, Sequence, Union

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from ..control.controller import (ControllerPorts, actuation_inverse,
                         check_nominal_plant, eval_finite_inputs)
from ..control.law import tracking_signals
from ..control.params import RdacParams
from .regressor import InertialParameterRegressor, parameter_scales

Gain = Union[float, Sequence[float]]


def _array(who, name, meaning, value, size, *, allow_zero=False,
           size_words="") -> np.ndarray:
    rule = ">= 0" if allow_zero else "> 0"
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        array = None
    if (isinstance(value, bool) or array is None or array.ndim > 1
            or (array.ndim == 1 and array.size != size)):
        raise ValueError(
            f"{who}: {name} ({meaning}) must be a number or {size} numbers "
            f"({size_words}); got {value!r}")
    if not np.all(np.isfinite(array)) or not np.all(
            array >= 0.0 if allow_zero else array > 0.0):
        raise ValueError(f"{who}: {name} ({meaning}) must be finite and "
                         f"{rule}; got {value!r}")
    return np.broadcast_to(array, (size,)).astype(float)


def _number(who, what, value, *, allow_zero=False, or_none=False) -> float:
    """``value`` as a float, or ValueError unless it is a finite number
    > 0 (>= 0 with ``allow_zero``)."""
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not math.isfinite(value)
            or (value < 0.0 if allow_zero else value <= 0.0)):
        rule = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{who}: {what} must be a finite number {rule}"
                         f"{' or None' if or_none else ''}; got {value!r}")
    return float(value)


def _checked_gains(who, gains, regressor, n: int) -> tuple:
    """(μ, K_D, Γ, σ, lower, upper) from ``gains``, checked (ValueError
    names the gain): Γ scaled by the parameter scales² with
    ``scale_gamma``, the box θ₀ ± r s (None, None without one)."""
    p = regressor.num_parameters
    mu = _array(who, "mu", "μ, the slope of e_s = ė + μ e", gains.mu, n,
                size_words="one per joint")
    k_d = _array(who, "k_d", "K_D, the gain on e_s", gains.k_d, n,
                 size_words="one per joint")
    gamma = _array(who, "gamma", "γ, the adaptation gain", gains.gamma, p,
                   size_words="one per parameter of θ")
    scales = parameter_scales(regressor)
    if gains.scale_gamma:
        gamma = gamma * scales**2
    sigma = _number(who, "sigma (σ, the leak of θ̂ toward θ₀)", gains.sigma,
                    allow_zero=True)
    if gains.box is None:
        return mu, k_d, gamma, sigma, None, None
    box = _number(who, "box (r, the half-width of the box θ₀ ± r s that "
                  "θ̂ is projected onto)", gains.box, or_none=True)
    theta0 = regressor.theta0
    return mu, k_d, gamma, sigma, theta0 - box * scales, theta0 + box * scales


def _check_regressor_table(who, table, desired_compensation: bool, n: int,
                           p: int) -> None:
    """ValueError unless ``table`` is None or a DesiredRegressorTable of
    Y's shape (n, p) for the desired-compensation variant."""
    if table is None:
        return
    if not desired_compensation:
        raise ValueError(
            f"{who}: regressor_table needs desired_compensation=True"
            " (only the desired-trajectory regressor can be "
            "tabulated)")
    if not isinstance(table, DesiredRegressorTable):
        raise ValueError(f"{who}: regressor_table must be a "
                         "DesiredRegressorTable; got "
                         f"{type(table).__name__}")
    if table.Y.shape[1:] != (n, p):
        raise ValueError(
            f"{who}: the regressor table has Y of shape "
            f"{table.Y.shape[1:]}, the controller needs "
            f"{(n, p)} (same plant and viscous_friction?)")


@dataclasses.dataclass
class SlotineLiGains:
    """Design parameters of :class:`SlotineLiController`.

    Attributes:
        mu: μ > 0, the slope of e_s = ė + μ e (a number or one per joint).
        k_d: K_D > 0, the gain on e_s (N m s/rad; a number or one per
            joint). Matched to RDAC: K_D = k_a (:meth:`from_rdac`).
        gamma: γ > 0, the adaptation gain (a number or one per parameter).
            With ``scale_gamma`` (default) Γ = diag(γ s²), s the parameter
            sizes of :func:`~rsdac_drake.baselines.regressor.parameter_scales`, so one
            γ adapts a 5 kg mass and a 0.01 kg m² inertia at comparable
            relative rates; otherwise Γ = diag(γ).
        sigma: σ >= 0, the σ-modification: dθ̂/dt gets -σ Γ (θ̂ - θ₀), a
            leak toward the nominal θ₀ (0: off).
        box: None (off) or r > 0: θ̂ is projected onto the box
            θ₀ ± r s (Ψ of Assumption 3, centred on the nominal model as in
            Remark 1).
        scale_gamma: see ``gamma``.
    """

    mu: Gain = 10.0
    k_d: Gain = 20.0
    gamma: Gain = 1.0
    sigma: float = 0.0
    box: Optional[float] = None
    scale_gamma: bool = True

    @classmethod
    def from_rdac(cls, params: RdacParams, **kwargs) -> "SlotineLiGains":
        """μ and K_D = k_a of RDAC's PD part; the rest from ``kwargs``."""
        return cls(mu=params.mu, k_d=params.k_a, **kwargs)


class _Regressor:
    """Cache value: the regressor (a per-context copy) and its last Y."""

    def __init__(self, regressor: InertialParameterRegressor):
        self.regressor = copy.deepcopy(regressor)
        self.Y = np.zeros((regressor.num_joints, regressor.num_parameters))
        self.a = np.zeros(regressor.num_joints)


class _Solution:
    def __init__(self, n: int, p: int):
        self.generalized_force = np.zeros(n)
        self.actuation = np.zeros(n)
        self.e_s = np.zeros(n)
        self.model_torque = np.zeros(n)
        self.theta_hat = np.zeros(p)
        self.rate = np.zeros(p)


class SlotineLiController(ControllerPorts, LeafSystem):
    r"""Slotine-Li adaptive control, or its desired-compensation variant.

    @system
    name: SlotineLiController
    input_ports:
    - estimated_state       (q, q̇; 2n)
    - desired_state         (q_d, q̇_d; 2n)
    - desired_acceleration  (q̈_d; n)
    output_ports:
    - generalized_force     (T; n, generalized-velocity order)
    - actuation             (B⁻¹ T; n, actuator order)
    - sliding_variable      (e_s; n)
    - model_torque          (Y θ̂ + I_r ⊙ a; n)
    - parameter_estimates   (θ̂, as used by the law; p)
    @endsystem

    With the signals of RDAC, e = q − q_d, ė = q̇ − q̇_d, ė_r = q̇_d − μ e,
    ë_r = q̈_d − μ ė, e_s = ė + μ e, and the regressor
    Y(q, v, a, b) θ + I_r ⊙ a = M(q) a + C(q, v) b + G(q):

        T      = Y θ̂ + I_r ⊙ a − K_D e_s
        dθ̂/dt  = Proj(−Γ Yᵀ e_s − σ Γ (θ̂ − θ₀))

    with, for Slotine-Li (default), Y = Y(q, q̇, ë_r, ė_r), a = ë_r;
    with ``desired_compensation`` (Sadegh-Horowitz), Y = Y(q_d, q̇_d, q̈_d,
    q̇_d), a = q̈_d: the regressor depends on the desired trajectory only and
    may be tabulated before the run (``regressor_table``). θ̂(0) = θ₀, the
    nominal plant's θ. Proj is the identity without a box; with one, a
    component at a face of the box stops moving outward, and the law uses θ̂
    clipped to the box. Without σ and box, and with T_u = 0 and the true
    θ, V = ½ e_sᵀ M(q) e_s + ½ θ̃ᵀ Γ⁻¹ θ̃ has dV/dt = −e_sᵀ K_D e_s
    (θ̃ = θ̂ − θ; the textbook proof, checked in tests/test_slotine_li.py).
    The Sadegh-Horowitz term k_n ‖e‖² e_s is not added (the gains stay
    matched to RDAC's); their result is then local.

    Args:
        nominal_plant: a finalized, fully actuated float MultibodyPlant with
            nq == nv: θ₀ and the regressor come from it. Not owned.
        gains: :class:`SlotineLiGains`.
        desired_compensation: the Sadegh-Horowitz variant above.
        viscous_friction: adapt one viscous coefficient per joint too.
        regressor_table: with ``desired_compensation``, a
            :class:`DesiredRegressorTable` read at the context time instead
            of evaluating Y online.

    State: continuous θ̂ (p = 10 per body [+ n]).

    Raises:
        ValueError: an unsuitable plant, gains or table (named).
        RuntimeError (during simulation): a non-finite value on an input
            port (named) or in θ̂. A NaN never becomes a torque.
    """

    _WHO = "SlotineLiController"

    def __init__(self, nominal_plant: MultibodyPlant,
                 gains: SlotineLiGains | None = None, *,
                 desired_compensation: bool = False,
                 viscous_friction: bool = False,
                 regressor_table: "DesiredRegressorTable | None" = None):
        super().__init__()
        who = self._WHO
        check_nominal_plant(nominal_plant, who)
        gains = SlotineLiGains() if gains is None else gains
        if not isinstance(gains, SlotineLiGains):
            raise ValueError(f"{who}: gains must be a SlotineLiGains; got "
                             f"{type(gains).__name__}")
        n = nominal_plant.num_velocities()
        regressor = InertialParameterRegressor(
            nominal_plant, viscous_friction=viscous_friction)
        p = regressor.num_parameters
        (self._mu, self._k_d, self._gamma, self._sigma, self._lower,
         self._upper) = _checked_gains(who, gains, regressor, n)
        _check_regressor_table(who, regressor_table, desired_compensation,
                               n, p)
        theta0 = regressor.theta0
        self._gains = gains
        self._regressor = regressor
        self._theta0 = theta0
        self._I_r = regressor.known_reflected_inertia
        self._desired = bool(desired_compensation)
        self._table = regressor_table
        self._n, self._p = n, p
        self._B_inv = actuation_inverse(nominal_plant)

        self.DeclareContinuousState(BasicVector(theta0))
        self._declare_ports(n, p)

    def _declare_ports(self, n: int, p: int) -> None:
        """The three inputs, the cache entries of Y (inputs only) and of
        the solution (inputs and θ̂), and the outputs read from it."""
        regressor = self._regressor
        self._estimated_state = self.DeclareVectorInputPort(
            "estimated_state", BasicVector(2 * n))
        self._desired_state = self.DeclareVectorInputPort(
            "desired_state", BasicVector(2 * n))
        self._desired_acceleration = self.DeclareVectorInputPort(
            "desired_acceleration", BasicVector(n))
        # Y depends on the inputs only (the desired ones, or the time with a
        # table): a cache entry of its own, so θ̂ changing does not redo it.
        if self._table is not None:
            regressor_tickets = {self.time_ticket()}
        elif self._desired:
            regressor_tickets = {
                self.input_port_ticket(self._desired_state.get_index()),
                self.input_port_ticket(
                    self._desired_acceleration.get_index())}
        else:
            regressor_tickets = {self.all_input_ports_ticket()}
        self._Y = self.DeclareCacheEntry(
            description="Slotine-Li regressor Y and its acceleration a",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(_Regressor(regressor)),
                calc=self._calc_regressor),
            prerequisites_of_calc=regressor_tickets)
        self._solution = self.DeclareCacheEntry(
            description="Slotine-Li torque and parameter rate",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(_Solution(n, p)),
                calc=self._calc_solution),
            prerequisites_of_calc={self.all_input_ports_ticket(),
                                   self.xc_ticket(), self._Y.ticket()})

        def declare(name, size, field):
            def calc(context, output):
                output.SetFromVector(getattr(self._solution.Eval(context),
                                             field))
            return self.DeclareVectorOutputPort(
                name, BasicVector(size), calc,
                prerequisites_of_calc={self._solution.ticket()})

        self._generalized_force = declare("generalized_force", n,
                                          "generalized_force")
        self._actuation = declare("actuation", n, "actuation")
        declare("sliding_variable", n, "e_s")
        declare("model_torque", n, "model_torque")
        declare("parameter_estimates", p, "theta_hat")

    # ---- accessors ----------------------------------------------------------
    @property
    def num_joints(self) -> int:
        return self._n

    @property
    def num_parameters(self) -> int:
        return self._p

    @property
    def nominal_plant(self) -> MultibodyPlant:
        """The nominal model the law computes with (the regressor's)."""
        return self._regressor.plant

    @property
    def regressor(self) -> InertialParameterRegressor:
        """The regressor (do not evaluate it while a simulation runs)."""
        return self._regressor

    @property
    def theta0(self) -> np.ndarray:
        return self._theta0.copy()

    @property
    def gamma(self) -> np.ndarray:
        """The diagonal of Γ."""
        return self._gamma.copy()

    @property
    def box(self):
        """(lower, upper) of the projection box, or None."""
        if self._lower is None:
            return None
        return self._lower.copy(), self._upper.copy()

    def get_parameter_estimates(self, context) -> np.ndarray:
        """θ̂ in ``context`` (this system's context)."""
        return context.get_continuous_state_vector().CopyToVector()

    def set_parameter_estimates(self, context, theta_hat) -> None:
        """Sets θ̂ in ``context`` after checking its size and values."""
        theta_hat = np.asarray(theta_hat, dtype=float).reshape(-1)
        if theta_hat.size != self._p or not np.all(np.isfinite(theta_hat)):
            raise ValueError(
                f"{self._WHO}.set_parameter_estimates: θ̂ must be "
                f"{self._p} finite values; got shape {theta_hat.shape}")
        context.get_mutable_continuous_state_vector().SetFromVector(
            theta_hat)

    # ---- computation --------------------------------------------------------
    def _inputs(self, context):
        return eval_finite_inputs(
            self._WHO, context, (self._estimated_state, self._desired_state,
                                 self._desired_acceleration))

    def _calc_regressor(self, context, abstract_value):
        cache = abstract_value.get_mutable_value()
        n = self._n
        if self._table is not None:
            cache.Y, cache.a = self._table.eval(context.get_time())
            return
        if self._desired:
            x_d, a_d = eval_finite_inputs(
                self._WHO, context,
                (self._desired_state, self._desired_acceleration))
            q_d, v_d = x_d[:n], x_d[n:]
            cache.Y = cache.regressor.calc(q_d, v_d, a_d, v_d)
            cache.a = a_d
            return
        x, x_d, a_d = self._inputs(context)
        s = tracking_signals(x[:n], x[n:], x_d[:n], x_d[n:], a_d, self._mu)
        cache.Y = cache.regressor.calc(x[:n], x[n:], s.e_r_ddot, s.e_r_dot)
        cache.a = s.e_r_ddot

    def _calc_solution(self, context, abstract_value):
        sol = abstract_value.get_mutable_value()
        n = self._n
        x, x_d, a_d = self._inputs(context)
        theta_hat = context.get_continuous_state_vector().CopyToVector()
        if not math.isfinite(theta_hat.sum()):
            raise RuntimeError(
                f"{self._WHO}: the parameter estimate θ̂ has a non-finite "
                f"value at t = {context.get_time()}; the integration "
                "diverged")
        regressor = self._Y.Eval(context)
        Y = regressor.Y
        e = x[:n] - x_d[:n]
        e_s = x[n:] - x_d[n:] + self._mu * e
        if self._lower is not None:
            theta_hat = np.clip(theta_hat, self._lower, self._upper)
        model = Y @ theta_hat + self._I_r * regressor.a
        T = model - self._k_d * e_s
        if not math.isfinite(T.sum()):
            raise RuntimeError(
                f"{self._WHO}: the torque is not finite at t = "
                f"{context.get_time()} ({T}); the state or the gains "
                "overflowed")
        rate = -self._gamma * (Y.T @ e_s)
        if self._sigma > 0.0:
            rate -= self._sigma * self._gamma * (theta_hat - self._theta0)
        if self._lower is not None:
            state = context.get_continuous_state_vector().CopyToVector()
            rate[(state >= self._upper) & (rate > 0.0)] = 0.0
            rate[(state <= self._lower) & (rate < 0.0)] = 0.0
        sol.generalized_force = T
        sol.actuation = T if self._B_inv is None else self._B_inv @ T
        sol.e_s = e_s
        sol.model_torque = model
        sol.theta_hat = theta_hat
        sol.rate = rate

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().SetFromVector(
            self._solution.Eval(context).rate)


class DesiredRegressorTable:
    """Y_d(t) = Y(q_d, q̇_d, q̈_d, q̇_d) and q̈_d at knots of a desired
    trajectory, for the desired-compensation variant (like RDAC's
    :class:`~rsdac_drake.control.feedforward.NominalFeedforwardTable`: exact at the
    knots, linear in between; memory K n p floats).

    Build it with :meth:`from_trajectory`.
    """

    def __init__(self, times, Y, a):
        self.times = np.asarray(times, dtype=float)
        self.Y = np.asarray(Y, dtype=float)
        self.a = np.asarray(a, dtype=float)
        K = self.times.size
        if self.times.ndim != 1 or K < 2 or not np.all(
                np.diff(self.times) > 0.0):
            raise ValueError("DesiredRegressorTable: times must be a flat, "
                             "strictly increasing array of at least 2 knots")
        if self.Y.ndim != 3 or self.Y.shape[0] != K or self.a.shape != (
                K, self.Y.shape[1]):
            raise ValueError(
                f"DesiredRegressorTable: Y must be (K, n, p) and a (K, n) "
                f"with K = {K}; got {self.Y.shape} and {self.a.shape}")
        if not (np.all(np.isfinite(self.Y)) and np.all(np.isfinite(self.a))):
            raise ValueError("DesiredRegressorTable: non-finite values")

    @classmethod
    def from_trajectory(cls, nominal_plant: MultibodyPlant, trajectory,
                        times, *, viscous_friction: bool = False):
        """Tabulates Y_d along ``trajectory`` (``eval(t) -> (q_d, q̇_d,
        q̈_d)``) at ``times``."""
        regressor = InertialParameterRegressor(
            nominal_plant, viscous_friction=viscous_friction)
        times = np.asarray(times, dtype=float)
        Y, a = [], []
        for t in times:
            q_d, v_d, a_d = trajectory.eval(t)
            Y.append(regressor.calc(q_d, v_d, a_d, v_d))
            a.append(a_d)
        return cls(times, np.array(Y), np.array(a))

    def eval(self, t: float):
        """(Y_d, q̈_d) at time t; RuntimeError outside the table's span."""
        times = self.times
        if not (times[0] <= t <= times[-1]):
            raise RuntimeError(
                f"DesiredRegressorTable: time t = {t} is outside the table's "
                f"span [{times[0]}, {times[-1]}]; build it over the whole run")
        k = min(int(np.searchsorted(times, t, side="right")) - 1,
                times.size - 2)
        w = (t - times[k]) / (times[k + 1] - times[k])
        return ((1.0 - w) * self.Y[k] + w * self.Y[k + 1],
                (1.0 - w) * self.a[k] + w * self.a[k + 1])
