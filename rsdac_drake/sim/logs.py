"""The closed loop's logs: periodic loggers, or logs interpolated from the
integrator's own steps, which do not cut them.

A logger that samples every ``period`` (Drake's ``LogVectorOutput``) makes
the simulator end a step at every sample time: on the iiwa's IDC loop, logs
every 10 ms take 786 steps where the run alone takes 527, and every 2 ms
2001 (docs/simulation.md, "The logs"). :class:`DenseLogs` logs the same
ports at the same times without touching the steps: the simulator's
monitor keeps the continuous state at the end of every step, the state at
each sample time is the cubic through the four step ends around it
(:func:`interpolate_steps`), and after the run each sample's time and state
are set on a scratch copy of the context, where the logged output ports are
evaluated. A logged value is then the value the diagram has at that time
and state, and the state is the run's own up to the interpolation error,
which is of the size of the integrator's own error (docs/simulation.md).
(Drake's dense output, ``IntegratorBase.StartDenseIntegration``, would do
the first two steps in C++ but costs one more derivative evaluation per
step; measured there.)

That is right only when the continuous state and the time alone determine
every logged value: :func:`dense_blocker` says why not otherwise (a system
with discrete or abstract state: a discrete plant, a sampled controller, a
sensor hold), and runs with events keep periodic loggers too. Every other
system's outputs must be pure functions of the time, the state and the
parameters, which a continuous integrator already assumes (it evaluates
them at trial times and discards rejected steps); the project's
disturbances and sensor noise are (``rsdac_drake.sim.uncertainty``).

:class:`PeriodicLogs` is Drake's periodic loggers behind the same
interface; :func:`make_logs` picks one of the two.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.systems.primitives import LogVectorOutput, Multiplexer

LOG_MODES = ("auto", "dense", "periodic")
"""``log_mode`` values: ``auto`` (:class:`DenseLogs` where the diagram
allows them, else periodic loggers), ``dense`` (:class:`DenseLogs`, an
error where the diagram does not allow them), ``periodic`` (Drake's
periodic loggers, which end a step at every sample)."""

DENSE_CHUNK_STEPS = 1024
""":class:`DenseLogs` logs the samples and drops the steps every this many
steps, so a long run holds its logs and at most this many step ends (8 kB
per state variable, plus about 0.1 kB of Python per step)."""


def check_log_mode(log_mode: str) -> None:
    if log_mode not in LOG_MODES:
        raise ValueError(f"log_mode must be one of {', '.join(LOG_MODES)}; "
                         f"got {log_mode!r}")


def dense_blocker(systems) -> str:
    """Why the logs of a diagram made of ``systems`` cannot be interpolated
    from its steps ('' when they can): the first system with discrete or
    abstract state, named."""
    for system in systems:
        kinds = [kind for kind, count in (
            ("discrete", system.num_discrete_state_groups()),
            ("abstract", system.num_abstract_states())) if count]
        if kinds:
            name = system.get_name() or type(system).__name__
            return (f"{type(system).__name__} {name!r} has "
                    f"{' and '.join(kinds)} state")
    return ""


def make_logs(builder, ports: dict, period: float, *, plant,
              log_mode: str = "auto", blocker: str = ""):
    """The logs of ``ports`` ({key: OutputPort}, ``"state"`` being
    ``plant``'s state output) for the diagram ``builder`` is building (call
    it last, before ``Build``): :class:`DenseLogs` where ``log_mode``
    allows and :func:`dense_blocker` finds nothing in the builder's systems
    (nor does ``blocker``, the caller's own reason, e.g. events), else
    :class:`PeriodicLogs`. ``log_mode="dense"`` with a reason raises a
    ValueError that names it."""
    check_log_mode(log_mode)
    if log_mode != "periodic":
        blocker = blocker or dense_blocker(builder.GetSystems())
        if log_mode == "dense" and blocker:
            raise ValueError(
                f"log_mode='dense' needs a diagram whose state is all "
                f"continuous and a run without events: {blocker}; use "
                f"log_mode='auto' or 'periodic'")
    if log_mode == "periodic" or blocker:
        return PeriodicLogs(builder, ports, period)
    return DenseLogs(builder, ports, period, plant=plant)


def evaluate_ports(ports: dict, root_context):
    """{key: (1, m) array} of ``ports`` ({key: OutputPort}) evaluated in
    ``root_context`` (the simulator's context), or None if one raises (a
    controller refusing a non-finite state)."""
    values = {}
    for key, port in ports.items():
        try:
            value = port.Eval(port.get_system().GetMyContextFromRoot(
                root_context))
        except RuntimeError:
            return None
        values[key] = np.asarray(value, dtype=float).reshape(1, -1)
    return values


def sample_times(period: float, t_start: float, t_end: float) -> np.ndarray:
    """The sample times k·period (k = 0, 1, ...) in [t_start, t_end]: the
    times a Drake periodic logger with this period publishes at (it
    computes them as offset + k·period, offset 0)."""
    k0 = max(0, int(np.ceil(t_start / period)) - 1)
    k1 = int(np.floor(t_end / period)) + 2
    times = np.arange(k0, k1) * period
    return times[(times >= t_start) & (times <= t_end)]


class PeriodicLogs:
    """Drake's periodic loggers on ``ports`` ({key: OutputPort}): every
    sample ends a simulator step."""

    mode = "periodic"

    def __init__(self, builder, ports: dict, period: float):
        self._loggers = {key: LogVectorOutput(port, builder, period)
                         for key, port in ports.items()}

    def start(self, simulator) -> None:
        """Called after ``simulator.Initialize()`` (nothing to do)."""

    def check(self, root_context) -> None:
        """Called by the monitor every few steps (nothing to do)."""

    cpu_time = 0.0  # the loggers' cost is inside the run

    def finish(self, simulator):
        """(t, {key: (K, m) array}) of the run so far."""
        context = simulator.get_context()
        logs = {key: logger.FindLog(context)
                for key, logger in self._loggers.items()}
        # A run stopped inside a publish (a refused NaN) has one logger a
        # sample ahead: keep the samples every logger has.
        num_samples = min(log.num_samples() for log in logs.values())
        first = next(iter(logs.values()))
        t = first.sample_times()[:num_samples].copy()
        # Re-initializing at an event boundary on the log grid logs that
        # time twice; keep the later sample (after the event's change).
        keep = np.append(np.diff(t) > 0.0, True) if t.size else slice(None)
        return t[keep], {key: log.data().T[:num_samples][keep].copy()
                         for key, log in logs.items()}


class DenseLogs:
    """The same logs as :class:`PeriodicLogs`, interpolated from the
    integrator's own steps: no sample ends a step.

    :meth:`record` (the simulator's monitor calls it after every step)
    keeps the time and the diagram's continuous state at the end of each
    step. Every :data:`DENSE_CHUNK_STEPS` steps (:meth:`check`) and at the
    end of the run (:meth:`finish`, also after an exception: the logs then
    end at the last accepted step), the states at the sample times k·period
    are interpolated from them (:func:`interpolate_steps`), each sample's
    time and state are set on a scratch copy of the context, ``ports``
    ({key: OutputPort}) are evaluated there, and the steps and the
    interpolated states are dropped: a long run holds its logs and at most
    one chunk of steps. ``state_port``, ``plant``'s state output, is read
    from the interpolated state directly. A sample whose ports raise (a
    controller refusing a non-finite state) ends the logs there;
    :attr:`error` and :attr:`error_time` then say what and when, as a
    periodic logger's publish would have raised at that time.
    """

    mode = "dense"

    def __init__(self, builder, ports: dict, period: float, plant=None,
                 state_port: str = "state"):
        self._ports = dict(ports)
        self._period = float(period)
        self._plant = plant
        self._state_port = state_port if plant is not None else None
        # One C++ Multiplexer of every logged port but the state: a sample
        # then costs one Python call to evaluate them all. Nothing reads
        # it during the run, so the run never evaluates it.
        self._evaluated = [key for key in ports if key != self._state_port]
        sizes = [ports[key].size() for key in self._evaluated]
        self._mux = None
        if sizes:
            self._mux = builder.AddSystem(Multiplexer(sizes))
            self._mux.set_name("dense_logs")
            for index, key in enumerate(self._evaluated):
                builder.Connect(ports[key], self._mux.get_input_port(index))
        self._splits = np.cumsum(sizes)[:-1]
        self._state_vector = None  # set by start
        self._reset()

    def _reset(self) -> None:
        self._steps_t, self._steps_x = [], []
        self._times, self._values, self._plant_states = [], [], []
        self.error = None       # what a sample's evaluation raised, if any
        self.error_time = None  # at which sample time
        self.cpu_time = 0.0     # CPU seconds of interpolation and evaluation

    def start(self, simulator) -> None:
        """Called after ``simulator.Initialize()``: the first point."""
        context = simulator.get_context()
        if context.num_continuous_states() == 0:
            raise ValueError("DenseLogs: the diagram has no continuous state;"
                             " use PeriodicLogs")
        self._reset()
        self._scratch = context.Clone()
        self._indices = self._state_indices()
        self._t_next = context.get_time()   # the first sample not yet kept
        # The context's continuous state vector lives as long as the
        # context: one reference serves every step.
        self._state_vector = context.get_continuous_state_vector()
        self.record(context)

    def record(self, root_context) -> None:
        """Keeps the end of a step (the monitor calls it after each)."""
        if self._state_vector is None:
            return  # Simulator.Initialize() calls the monitor before start
        self._steps_t.append(root_context.get_time())
        self._steps_x.append(self._state_vector.CopyToVector())

    def check(self, root_context) -> None:
        """Logs the samples so far and drops the steps once there are
        :data:`DENSE_CHUNK_STEPS` of them (call it every few steps)."""
        if len(self._steps_t) >= DENSE_CHUNK_STEPS:
            self._harvest(final=False)

    def _harvest(self, final: bool) -> None:
        start = time.process_time()
        t_steps = np.asarray(self._steps_t)
        x_steps = np.asarray(self._steps_x)
        if np.any(np.diff(t_steps) <= 0.0):  # never from an integrator
            later = np.append(np.diff(t_steps) > 0.0, True)  # keep the last
            t_steps, x_steps = t_steps[later], x_steps[later]
        # Before the end, only the samples whose stencil (the two steps
        # either side) is complete; keep the three last steps for the next
        # chunk's first stencil, so the chunks change nothing.
        t_end = t_steps[-1] if final else t_steps[-2]
        times = sample_times(self._period, self._t_next, t_end)
        if times.size and self.error is None:
            self._evaluate(times, interpolate_steps(t_steps, x_steps, times))
            self._t_next = float(np.nextafter(times[-1], np.inf))
        if final:
            self._steps_t, self._steps_x = [], []
        else:
            del self._steps_t[:-3], self._steps_x[:-3]
        self.cpu_time += time.process_time() - start

    def _evaluate(self, t, x) -> None:
        """Logs the samples at times ``t`` with the states ``x``."""
        done = t.size
        values = np.empty((t.size, 0))
        if self._mux is not None:
            port = self._mux.get_output_port()
            evaluate = port.Eval
            context = self._mux.GetMyContextFromRoot(self._scratch)
            values = np.empty((t.size, port.size()))
            set_time_and_state = self._scratch.SetTimeAndContinuousState
            for k in range(t.size):
                set_time_and_state(t[k], x[k])
                try:
                    values[k] = evaluate(context)
                except RuntimeError as error:
                    # The samples before it are the logs (as a periodic
                    # logger's publish that raises ends the run there).
                    self.error, self.error_time = error, float(t[k])
                    done = k
                    break
        self._times.append(t[:done])
        self._values.append(values[:done])
        if self._state_port is not None:
            self._plant_states.append(x[:done, self._indices])

    def finish(self, simulator):
        """(t, {key: (K, m) array}) of the run so far."""
        self._state_vector = None
        if self._steps_t:
            self._harvest(final=True)
        if not self._times:
            return np.zeros(0), {key: np.zeros((0, port.size()))
                                 for key, port in self._ports.items()}
        t = np.concatenate(self._times)
        values = np.concatenate(self._values)
        data = dict(zip(self._evaluated,
                        np.split(values, self._splits, axis=1)))
        if self._state_port is not None:
            data[self._state_port] = np.concatenate(self._plant_states)
        self._times, self._values, self._plant_states = [], [], []
        return t, {key: data[key].copy() for key in self._ports}

    def _state_indices(self):
        """Where the plant's [q, v] sit in the diagram's continuous state:
        read back from a state set to 0, 1, 2, ... (None without a
        plant)."""
        if self._plant is None:
            return None
        scratch = self._scratch
        size = scratch.num_continuous_states()
        scratch.SetContinuousState(np.arange(size, dtype=float))
        indices = self._plant.GetPositionsAndVelocities(
            self._plant.GetMyContextFromRoot(scratch))
        return np.rint(indices).astype(int)


def interpolate_steps(t_steps, x_steps, times):
    """x at ``times`` by the cubic through the four step ends around each
    time (the two either side; one-sided at the ends of the run): (len(times),
    N) from ``t_steps`` (K,) increasing and ``x_steps`` (K, N).

    Its error is (t - t₀)(t - t₁)(t - t₂)(t - t₃) x⁗ / 24 on the stencil
    t₀ < t₁ ≤ t ≤ t₂ < t₃, fourth order in the step like the error of the
    integrator's own step; at a step end it is that step's value exactly.
    With fewer than four steps, the polynomial through all of them."""
    t_steps = np.asarray(t_steps, dtype=float)
    x_steps = np.asarray(x_steps, dtype=float)
    times = np.asarray(times, dtype=float)
    count = t_steps.size
    width = min(4, count)
    interval = np.clip(np.searchsorted(t_steps, times, side="right") - 1,
                       0, max(count - 2, 0))
    first = np.clip(interval - 1, 0, count - width)
    stencil = first[:, None] + np.arange(width)          # (M, width)
    nodes = t_steps[stencil]                             # (M, width)
    weights = np.ones_like(nodes)
    for j in range(width):
        for m in range(width):
            if m != j:
                weights[:, j] *= ((times - nodes[:, m])
                                  / (nodes[:, j] - nodes[:, m]))
    return np.einsum("mj,mjn->mn", weights, x_steps[stencil])
