"""Unstructured uncertainty T_u (eq. 1) as a diagram block.

The paper writes the robot as M q̈ + C q̇ + G + T_u = T, so T_u is a torque
the robot *loses*. :class:`UnstructuredUncertainty` computes

    T_u(t, q̇) = F_v q̇ + F_c tanh(q̇ / v_c) - d(t)

(viscous friction F_v, smooth Coulomb friction F_c with a velocity scale v_c,
and an external disturbance torque d(t)) and outputs the generalized force
the plant receives, -T_u, on ``generalized_force``; add it to the
controller's torque at the plant's ``applied_generalized_force`` input. It
is a Diagram of Drake's C++ systems (see the class).

Disturbances d(t) are plain callables ``d(t) -> torque`` (a number or one
value per joint), each a pure function of t: :class:`SinusoidalDisturbance`,
:class:`StepDisturbance`, :class:`RandomDisturbance` (seeded, piecewise
constant) and :class:`SumOfDisturbances`.

The other imperfections of a real robot are diagram blocks:
:class:`SensorNoise` (seeded, piecewise-constant noise on the measured state,
between the plant's ``state`` and the controller's ``estimated_state``) and
:class:`TorqueLimiter` (each torque clipped to its effort limit, between the
controller and the plant; :func:`effort_limits_of` reads a plant's limits).

Random signals are pure functions of time: the hold interval k = ⌊t / h⌋
(:func:`sample_index`) and the seed alone pick the value, through numpy's
``default_rng([seed, stream, k])``, so the same t gives the same value in any
order and any context, and the continuous integrator sees a deterministic
signal.
"""

from __future__ import annotations

import numbers
from typing import Callable

import numpy as np
from pydrake.symbolic import (Expression, MakeVectorVariable, Variable,
                              tanh)
from pydrake.systems.framework import (BasicVector, Diagram, DiagramBuilder,
                                       LeafSystem)
from pydrake.systems.primitives import (Adder, ConstantVectorSource, Gain,
                                        MatrixGain, Sine, SymbolicVectorSystem,
                                        TrajectorySource)
from pydrake.trajectories import PiecewisePolynomial

from ..control.finite import check_numbers
from ..control.plant_facts import effort_limits_of  # noqa: F401 (re-exported)


class SinusoidalDisturbance:
    """d(t) = offset + amplitude ⊙ sin(2π frequency t + phase), per joint."""

    def __init__(self, amplitude, frequency, phase=0.0, offset=0.0):
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.frequency = np.asarray(frequency, dtype=float)
        self.phase = np.asarray(phase, dtype=float)
        self.offset = np.asarray(offset, dtype=float)
        for name in ("amplitude", "frequency", "phase", "offset"):
            check_numbers(getattr(self, name).tolist(),
                          f"SinusoidalDisturbance.{name}")

    def __call__(self, t: float) -> np.ndarray:
        return self.offset + self.amplitude * np.sin(
            2.0 * np.pi * self.frequency * t + self.phase)


def _per_joint(name: str, value, n: int) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim > 1 or (array.ndim == 1 and array.size != n):
        raise ValueError(f"UnstructuredUncertainty: {name} must be a scalar "
                         f"or have {n} values; got {value!r}")
    if not np.all(np.isfinite(array)) or np.any(array < 0.0):
        raise ValueError(f"UnstructuredUncertainty: {name} must be finite "
                         f"and >= 0; got {value!r}")
    return np.broadcast_to(array, (n,)).astype(float)


class UnstructuredUncertainty(Diagram):
    """Friction and disturbance torques of the true robot.

    @system
    name: UnstructuredUncertainty
    input_ports:
    - state              (q, q̇; 2n)
    output_ports:
    - generalized_force  (-T_u; n)
    - uncertainty        (T_u; n)
    @endsystem

    A Diagram of Drake's C++ systems (no Python runs during a simulation
    unless a disturbance has no C++ form):

    - viscous friction: a ``MatrixGain`` -F_v on q̇;
    - smooth Coulomb friction: a ``SymbolicVectorSystem`` of -F_c tanh(q̇ /
      v_c) (present only when some F_c > 0; it carries one constant
      continuous state, zero, because Drake's SymbolicVectorSystem needs a
      state next to the plant's continuous state; ``coulomb_state=False``
      leaves it out, for a diagram with no other continuous state, where
      the simulator would otherwise integrate that constant alone:
      :func:`~rsdac_drake.sim.closed_loop.simulate_closed_loop` does that on a
      discrete plant under a controller with no continuous state);
    - d(t): :class:`SinusoidalDisturbance` is Drake's ``Sine`` plus a
      constant, :class:`StepDisturbance` a zero-order-hold
      ``TrajectorySource``, :class:`SumOfDisturbances` the sum of its
      parts; any other callable (:class:`RandomDisturbance`, a user's
      function) is evaluated in Python once per context time
      (``python_parts`` counts them);
    - an ``Adder`` of the parts gives -T_u, a ``Gain`` of -1 gives T_u.

    The values equal :meth:`T_u` (the closed form) to rounding. The
    disturbances' numbers are copied when the block is built.

    Args:
        num_joints: n.
        viscous: F_v ≥ 0 (N m s/rad), scalar or per joint.
        coulomb: F_c ≥ 0 (N m), scalar or per joint.
        coulomb_velocity: v_c > 0 (rad/s), the width of the tanh.
        disturbance: optional d(t) -> (n,) external torque on the joints.
        coulomb_state: give the Coulomb block its constant continuous state
            (default). False only for a diagram with no continuous state
            anywhere else: next to other continuous state, Drake aborts the
            process (a ``DRAKE_DEMAND`` in SymbolicVectorSystem's
            derivatives).

    Raises:
        ValueError: a bad gain, or a disturbance whose size is neither 1
            nor n (named).
    """

    def __init__(self, num_joints: int, *, viscous=0.0, coulomb=0.0,
                 coulomb_velocity: float = 0.05,
                 disturbance: Callable[[float], np.ndarray] | None = None,
                 coulomb_state: bool = True):
        super().__init__()
        n = int(num_joints)
        self._n = n
        self.viscous = _per_joint("viscous", viscous, n)
        self.coulomb = _per_joint("coulomb", coulomb, n)
        if not (np.isfinite(coulomb_velocity) and coulomb_velocity > 0.0):
            raise ValueError("UnstructuredUncertainty: coulomb_velocity must "
                             f"be finite and > 0; got {coulomb_velocity!r}")
        self.coulomb_velocity = float(coulomb_velocity)
        self.disturbance = disturbance
        self._coulomb_state = bool(coulomb_state) and bool(
            np.any(self.coulomb > 0.0))
        builder = DiagramBuilder()
        # -F_v q̇ (also the anchor of the exported state input).
        viscous_gain = builder.AddSystem(MatrixGain(
            np.hstack([np.zeros((n, n)), -np.diag(self.viscous)])))
        builder.ExportInput(viscous_gain.get_input_port(), "state")
        parts = [viscous_gain.get_output_port()]
        if np.any(self.coulomb > 0.0):
            coulomb_system = builder.AddSystem(_coulomb_friction(
                self.coulomb, self.coulomb_velocity, self._coulomb_state))
            builder.ConnectInput("state", coulomb_system.get_input_port())
            parts.append(coulomb_system.get_output_port())
        self._python_parts = 0
        if disturbance is not None:
            port, self._python_parts = _add_disturbance(builder, disturbance,
                                                        n)
            parts.append(port)
        force = parts[0]
        if len(parts) > 1:
            adder = builder.AddSystem(Adder(len(parts), n))
            for i, part in enumerate(parts):
                builder.Connect(part, adder.get_input_port(i))
            force = adder.get_output_port()
        negate = builder.AddSystem(Gain(-1.0, n))
        builder.Connect(force, negate.get_input_port())
        builder.ExportOutput(force, "generalized_force")
        builder.ExportOutput(negate.get_output_port(), "uncertainty")
        builder.BuildInto(self)

    @property
    def coulomb_state(self) -> bool:
        """True if the block carries the Coulomb block's constant
        continuous state (its only state)."""
        return self._coulomb_state

    def without_coulomb_state(self) -> "UnstructuredUncertainty":
        """This block without the Coulomb block's constant state: a new
        block with the same T_u (the same gains and disturbance object) for
        a diagram with no other continuous state; ``self`` if it has no such
        state."""
        if not self._coulomb_state:
            return self
        return UnstructuredUncertainty(
            self._n, viscous=self.viscous, coulomb=self.coulomb,
            coulomb_velocity=self.coulomb_velocity,
            disturbance=self.disturbance, coulomb_state=False)

    @property
    def python_parts(self) -> int:
        """How many Python systems the block holds (0 or 1: the
        disturbances with no C++ form, summed in one system)."""
        return self._python_parts

    def T_u(self, t: float, v: np.ndarray) -> np.ndarray:
        """T_u(t, q̇) = F_v q̇ + F_c tanh(q̇ / v_c) - d(t), in Python (the
        closed form the block's C++ systems reproduce)."""
        tau = self.viscous * v + self.coulomb * np.tanh(
            v / self.coulomb_velocity)
        if self.disturbance is not None:
            tau = tau - np.broadcast_to(self.disturbance(t), (self._n,))
        return tau

    def torque(self, context) -> np.ndarray:
        """T_u in ``context`` (this block's own context): the
        ``uncertainty`` output."""
        return self.GetOutputPort("uncertainty").Eval(context).copy()


def _coulomb_friction(coulomb: np.ndarray, velocity_scale: float,
                      state: bool = True):
    """A SymbolicVectorSystem y = -F_c ⊙ tanh(q̇ / v_c) of x = (q, q̇).

    Drake's SymbolicVectorSystem with no state aborts the process when a
    diagram with continuous state asks it for derivatives (a DRAKE_DEMAND
    on its dynamics): with ``state`` it gets one constant state z, ż = 0,
    which adds nothing to the integrator's error (but makes a diagram with
    no other continuous state integrate it)."""
    n = coulomb.size
    x = MakeVectorVariable(2 * n, "x")
    z = Variable("z")
    output = [-float(coulomb[i]) * tanh(x[n + i] / velocity_scale)
              if coulomb[i] > 0.0 else Expression(0.0) for i in range(n)]
    if not state:
        return SymbolicVectorSystem(input=x, output=output)
    return SymbolicVectorSystem(state=[z], dynamics=[Expression(0.0)],
                                input=x, output=output)


def _broadcast_disturbance(who: str, name: str, value, n: int) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim > 1 or (array.ndim == 1 and array.size not in (1, n)):
        raise ValueError(f"UnstructuredUncertainty: the {who}'s {name} must "
                         f"be a number or have {n} values (one per joint); "
                         f"got {value!r}")
    return np.broadcast_to(array.reshape(-1) if array.ndim else array,
                           (n,)).astype(float)


def _flatten_disturbances(disturbance) -> list:
    if isinstance(disturbance, SumOfDisturbances):
        parts = []
        for d in disturbance.disturbances:
            parts += _flatten_disturbances(d)
        return parts
    return [disturbance]


def _add_disturbance(builder, disturbance, n: int):
    """Adds d(t) to ``builder``; returns (its output port, the number of
    Python systems used)."""
    ports, constant, python = [], np.zeros(n), []
    for d in _flatten_disturbances(disturbance):
        if isinstance(d, SinusoidalDisturbance):
            amplitude = _broadcast_disturbance("SinusoidalDisturbance",
                                               "amplitude", d.amplitude, n)
            omega = 2.0 * np.pi * _broadcast_disturbance(
                "SinusoidalDisturbance", "frequency", d.frequency, n)
            phase = _broadcast_disturbance("SinusoidalDisturbance", "phase",
                                           d.phase, n)
            constant = constant + _broadcast_disturbance(
                "SinusoidalDisturbance", "offset", d.offset, n)
            sine = builder.AddSystem(Sine(amplitude, omega, phase))
            ports.append(sine.get_output_port(0))
        elif isinstance(d, StepDisturbance):
            torque = _broadcast_disturbance("StepDisturbance", "torque",
                                            d.torque, n)
            # d = 0 before t₀, torque from t₀ on (a segment holds from its
            # start time; outside the breaks the value clamps to the end).
            span = max(1.0, abs(d.time))
            hold = PiecewisePolynomial.ZeroOrderHold(
                [d.time - span, d.time, d.time + span],
                np.column_stack([np.zeros(n), torque, torque]))
            ports.append(builder.AddSystem(TrajectorySource(
                hold)).get_output_port())
        else:
            python.append(d)
    if python:
        leaf = builder.AddSystem(_DisturbanceSource(
            python[0] if len(python) == 1 else SumOfDisturbances(*python), n))
        ports.append(leaf.get_output_port())
    if np.any(constant != 0.0):
        ports.append(builder.AddSystem(
            ConstantVectorSource(constant)).get_output_port())
    if not ports:
        ports.append(builder.AddSystem(
            ConstantVectorSource(np.zeros(n))).get_output_port())
    if len(ports) == 1:
        return ports[0], int(len(python) > 0)
    adder = builder.AddSystem(Adder(len(ports), n))
    for i, port in enumerate(ports):
        builder.Connect(port, adder.get_input_port(i))
    return adder.get_output_port(), int(len(python) > 0)


class _DisturbanceSource(LeafSystem):
    """d(t) of a Python callable, evaluated once per context time."""

    def __init__(self, disturbance, n: int):
        super().__init__()
        self._disturbance = disturbance
        self._n = n
        self.DeclareVectorOutputPort(
            "disturbance", BasicVector(n),
            lambda context, output: output.SetFromVector(np.broadcast_to(
                disturbance(context.get_time()), (n,))),
            prerequisites_of_calc={self.time_ticket()})


# ---------------------------------------------------------------------------
# More disturbances d(t): plain callables t -> torque, pure functions of t
# ---------------------------------------------------------------------------
def _finite_array(who: str, name: str, value, *, nonnegative: bool = False,
                  size: int | None = None) -> np.ndarray:
    """``value`` as a float scalar or flat array, checked."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{who}: {name} must be a number or a sequence of "
                         f"numbers; got {value!r}") from None
    if array.ndim > 1:
        raise ValueError(f"{who}: {name} must be a number or a flat "
                         f"sequence; got {value!r}")
    if size is not None and array.ndim == 1 and array.size != size:
        raise ValueError(f"{who}: {name} must be a number or have {size} "
                         f"values (one per joint); got {value!r}")
    if array.ndim == 1 and array.size == 0:
        raise ValueError(f"{who}: {name} must not be empty")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{who}: {name} must be finite; got {value!r}")
    if nonnegative and np.any(array < 0.0):
        raise ValueError(f"{who}: {name} must be >= 0; got {value!r}")
    return array


def _positive_number(who: str, name: str, value) -> float:
    if (isinstance(value, bool) or not isinstance(value, numbers.Real)
            or not np.isfinite(value) or value <= 0.0):
        raise ValueError(f"{who}: {name} must be a finite number > 0; got "
                         f"{value!r}")
    return float(value)


def _count(who: str, name: str, value, minimum: int) -> int:
    if (isinstance(value, bool) or not isinstance(value, numbers.Integral)
            or value < minimum):
        raise ValueError(f"{who}: {name} must be an integer >= {minimum}; "
                         f"got {value!r}")
    return int(value)


def sample_index(t: float, period: float) -> int:
    """The index k of the hold interval [k h, (k + 1) h) holding time t, for
    h = ``period``. A time within 1e-9 h below k h counts as k, so that
    t = k h computed in floating point (0.3 / 0.1 = 2.999...) lands in
    interval k."""
    return int(np.floor(t / period + 1e-9))


# Stream tags keep the random streams of different blocks apart when they
# are given the same seed (numpy's SeedSequence of [seed, stream, k]).
_STREAM_DISTURBANCE = 1
_STREAM_SENSOR_NOISE = 2


def _standard_normal(seed: int, stream: int, k: int, size: int
                     ) -> np.ndarray:
    """size N(0, 1) values that depend on (seed, stream, k) only."""
    return np.random.default_rng([seed, stream, k]).standard_normal(size)


class StepDisturbance:
    """d(t) = torque for t ≥ time, 0 before (a load picked up at ``time``).

    Args:
        time: the step time t₀ (s), finite.
        torque: the torque after the step (N m), a number (every joint) or
            one value per joint.
    """

    def __init__(self, time: float, torque):
        who = "StepDisturbance"
        if (isinstance(time, bool) or not isinstance(time, numbers.Real)
                or not np.isfinite(time)):
            raise ValueError(f"{who}: time must be a finite number "
                             f"(seconds); got {time!r}")
        self.time = float(time)
        self.torque = _finite_array(who, "torque", torque)

    def __call__(self, t: float) -> np.ndarray:
        if t >= self.time:
            return self.torque.copy()
        return np.zeros_like(self.torque)


class RandomDisturbance:
    """A seeded, piecewise-constant random torque: on [k h, (k + 1) h),
    d(t) = std ⊙ w_k with w_k ~ N(0, I_n) drawn from the seed and k alone.

    So d is a pure function of t (the same t always gives the same value, in
    any order, in any context), zero-mean, with per-joint standard deviation
    ``std``; values of different intervals are independent. d(t) = 0 for
    t < 0. Jumps at every k h: an error-controlled integrator refines its
    step at each one, so keep h well above the step size you want.

    Args:
        std: standard deviation σ ≥ 0 (N m), a number or one per joint.
        seed: integer ≥ 0.
        period: the hold period h > 0 (s).
        num_joints: n ≥ 1.
    """

    def __init__(self, std, seed: int, period: float, num_joints: int):
        who = "RandomDisturbance"
        self.num_joints = _count(who, "num_joints", num_joints, 1)
        self.std = np.broadcast_to(
            _finite_array(who, "std", std, nonnegative=True,
                          size=self.num_joints),
            (self.num_joints,)).astype(float)
        self.seed = _count(who, "seed", seed, 0)
        self.period = _positive_number(who, "period", period)
        self._last = (None, None)  # memo of the last interval (pure)

    def value_at_index(self, k: int) -> np.ndarray:
        """d on the k-th hold interval."""
        last_k, value = self._last
        if last_k != k:
            value = self.std * _standard_normal(
                self.seed, _STREAM_DISTURBANCE, k, self.num_joints)
            self._last = (k, value)
        return value.copy()

    def __call__(self, t: float) -> np.ndarray:
        if t < 0.0:
            return np.zeros(self.num_joints)
        return self.value_at_index(sample_index(t, self.period))


class SumOfDisturbances:
    """d(t) = Σ_j d_j(t) of callables d_j(t) -> torque (numpy broadcasting:
    a scalar-valued one adds to every joint)."""

    def __init__(self, *disturbances):
        if not disturbances:
            raise ValueError("SumOfDisturbances needs at least one "
                             "disturbance")
        for i, d in enumerate(disturbances):
            if not callable(d):
                raise ValueError(
                    f"SumOfDisturbances: argument {i} must be a callable "
                    f"d(t) -> torque; got {type(d).__name__}")
        self.disturbances = tuple(disturbances)

    def __call__(self, t: float) -> np.ndarray:
        total = np.asarray(self.disturbances[0](t), dtype=float)
        for d in self.disturbances[1:]:
            total = total + np.asarray(d(t), dtype=float)
        return total


# ---------------------------------------------------------------------------
# Sensor noise and actuator limits: diagram blocks
# ---------------------------------------------------------------------------
class SensorNoise(LeafSystem):
    """Adds seeded, piecewise-constant noise to a measured state.

    @system
    name: SensorNoise
    input_ports:
    - state        (q, q̇; 2n)
    output_ports:
    - noisy_state  (q + n_q, q̇ + n_v; 2n)
    - noise        ((n_q, n_v); 2n)
    @endsystem

    On [k h, (k + 1) h) the noise is (σ_q ⊙ w_q,k, σ_v ⊙ w_v,k) with
    (w_q,k, w_v,k) ~ N(0, I_2n) drawn from (seed, k) alone: a pure function
    of the context time, so the continuous integrator sees a deterministic,
    piecewise-constant signal and a run is reproducible. The noise is 0 for
    t < 0. Put it between the plant's ``state`` output and the controller's
    ``estimated_state`` input. Every k h is a jump: choose h no smaller than
    the sensor's real sample period (e.g. 1 ms).

    Args:
        num_joints: n ≥ 1.
        position_std: σ_q ≥ 0 (rad), a number or one per joint.
        velocity_std: σ_v ≥ 0 (rad/s), a number or one per joint.
        period: the hold period h > 0 (s).
        seed: integer ≥ 0 (independent of a :class:`RandomDisturbance` with
            the same seed).

    Raises:
        ValueError: a bad argument (named).
    """

    def __init__(self, num_joints: int, position_std=0.0, velocity_std=0.0,
                 period: float = 1e-3, seed: int = 0):
        super().__init__()
        who = "SensorNoise"
        n = _count(who, "num_joints", num_joints, 1)
        self._n = n
        self.position_std = np.broadcast_to(
            _finite_array(who, "position_std", position_std,
                          nonnegative=True, size=n), (n,)).astype(float)
        self.velocity_std = np.broadcast_to(
            _finite_array(who, "velocity_std", velocity_std,
                          nonnegative=True, size=n), (n,)).astype(float)
        self.period = _positive_number(who, "period", period)
        self.seed = _count(who, "seed", seed, 0)
        self._std = np.concatenate([self.position_std, self.velocity_std])
        self._state = self.DeclareVectorInputPort("state", BasicVector(2 * n))
        self.DeclareVectorOutputPort(
            "noisy_state", BasicVector(2 * n),
            lambda context, output: output.SetFromVector(
                self._state.Eval(context) + self.noise(context.get_time())),
            prerequisites_of_calc={self.time_ticket(),
                                   self._state.ticket()})
        self.DeclareVectorOutputPort(
            "noise", BasicVector(2 * n),
            lambda context, output: output.SetFromVector(
                self.noise(context.get_time())),
            prerequisites_of_calc={self.time_ticket()})

    @property
    def num_joints(self) -> int:
        return self._n

    def noise(self, t: float) -> np.ndarray:
        """(n_q, n_v) at time t (2n values)."""
        if t < 0.0:
            return np.zeros(2 * self._n)
        k = sample_index(t, self.period)
        return self._std * _standard_normal(self.seed, _STREAM_SENSOR_NOISE,
                                            k, 2 * self._n)


class TorqueLimiter(LeafSystem):
    """Clips each joint torque to its effort limit, as a drive does.

    @system
    name: TorqueLimiter
    input_ports:
    - generalized_force  (T; n)
    output_ports:
    - generalized_force  (clip(T_i, -T̄_i, T̄_i); n)
    - saturated          (1.0 where |T_i| > T̄_i, else 0.0; n)
    @endsystem

    Put it between a controller's ``generalized_force`` and the plant. The
    input and the output share the name ``generalized_force`` (Drake keeps
    input and output names apart). :func:`effort_limits_of` reads the limits
    T̄ of a plant.

    Args:
        effort_limits: T̄_i > 0 (N m; +inf for an unlimited joint), one per
            joint; its length is n.

    Raises:
        ValueError: an empty, non-positive or NaN limit (named).
        RuntimeError (during simulation): a NaN torque on the input.
    """

    def __init__(self, effort_limits):
        super().__init__()
        who = "TorqueLimiter"
        try:
            limits = np.asarray(effort_limits, dtype=float)
        except (TypeError, ValueError):
            limits = None
        if limits is None or limits.ndim != 1 or limits.size == 0:
            raise ValueError(
                f"{who}: effort_limits must be a flat, non-empty sequence "
                f"with one limit per joint; got {effort_limits!r}")
        if np.any(np.isnan(limits)) or np.any(limits <= 0.0):
            raise ValueError(
                f"{who}: effort_limits must be > 0 (+inf for no limit), one "
                f"per joint; got {effort_limits!r}")
        n = limits.size
        self._n = n
        self._limits = limits
        self._input = self.DeclareVectorInputPort("generalized_force",
                                                  BasicVector(n))
        self.DeclareVectorOutputPort(
            "generalized_force", BasicVector(n),
            lambda context, output: output.SetFromVector(
                np.clip(self._torque(context), -limits, limits)),
            prerequisites_of_calc={self._input.ticket()})
        self.DeclareVectorOutputPort(
            "saturated", BasicVector(n),
            lambda context, output: output.SetFromVector(
                (np.abs(self._torque(context)) > limits).astype(float)),
            prerequisites_of_calc={self._input.ticket()})

    @property
    def effort_limits(self) -> np.ndarray:
        return self._limits.copy()

    @property
    def num_joints(self) -> int:
        return self._n

    def _torque(self, context) -> np.ndarray:
        tau = self._input.Eval(context)
        if np.any(np.isnan(tau)):
            raise RuntimeError(
                f"TorqueLimiter: input port 'generalized_force' has a NaN "
                f"value {tau}; check the controller that drives it")
        return tau
