#!/usr/bin/env python3
"""Benchmark: RDAC against Drake's InverseDynamicsController and a floor.

Runs the same closed loop (the demo set-ups of rsdac_drake.study.demo: the
mismatched two-link arm and the mismatched iiwa 14, boundary-layer ξ) with
each controller, interleaved, several times, and prints Markdown tables as
it goes (each table's header first, then its rows as they are measured):

1. the harness (iiwa 14, continuous plant, 5 × the repetitions): the
   *floor* against the project's own IDC loop (``simulate_closed_loop``)
   with and without its logs (periodic loggers, and the dense logs that do
   not cut steps, every 10 ms and every 2 ms) and its monitor, with the
   Python trajectory source and T_u the C++ ones replaced, and the RDAC
   loops without logs; then what the dense logs cost after each run;
2. closed-loop CPU time (median over repetitions) against the floor and
   against the project's IDC loop in the same run, steps, evaluations and
   µs per evaluation, for the continuous plant and a discrete plant at
   1 kHz;
3. the cost per controller evaluation alone (a fixed context, inputs
   changed every call), for 2 and 7 joints;
4. how the cost grows with simulated duration;
5. the sampled controller per ξ mode;
6. the anatomy of one continuous-law evaluation (iiwa): the controller
   against its parts, Drake's InverseDynamics alone and twice, a trivial
   Python leaf (the callback floor), the C++ part alone;
7. the sampled controller on the 1 kHz discrete plant (iiwa 14): online
   and with the table, the remedy on and off, against the IDC loop, the
   callback floor (C++ inverse dynamics held by one trivial Python update
   per sample) and the loop with the Coulomb block's constant state kept,
   and the pieces of one sample timed alone;
8. stiff loops: ``integration_scheme: auto`` (the default) against
   today's RK3 at 1e-4 and an accurate RK3 at 1e-7 on the stiff
   light-wrist arm of tests/stiff_arm.py, then against RK3 on every
   shipped scenario and the two demos (ratios, RMS ‖e‖ differences);
9. the speed targets, measured and met or not.

The floor is what the simulation costs with no project code at all: the
true plant with its own joint damping (no other T_u), Drake's
InverseDynamicsController, the same trajectory as a C++ ``TrajectorySource``
(a C² cubic spline through samples every 1 ms), no Python system and no
logger.

    python scripts/benchmark.py [--reps 3] [--duration 4] [--quick]
                                [--tables harness closed_loop ...]
                                [--campaign]

Controllers: ``rdac`` (online nominal model), ``rdac_table`` (the off-line
feedforward table, paper feature ii), ``rdac_1khz`` (sampled at 1 kHz),
``idc`` (Drake's InverseDynamicsController, C++, in the project's harness).
Times are this process's CPU seconds of the simulation alone (the
diagram's construction excluded), medians over the repetitions; the
machine's load still moves them, so compare ratios within one run.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import os
import platform
import statistics
import sys
import time

import numpy as np
from pydrake.systems.analysis import (ApplySimulatorConfig, Simulator,
                                      SimulatorConfig)
from pydrake.systems.framework import (BasicVector, DiagramBuilder,
                                       DiscreteStateIndex, LeafSystem)
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.primitives import (ConstantVectorSource, Demultiplexer,
                                        MatrixGain, Multiplexer,
                                        TrajectorySource)
from pydrake.trajectories import PiecewisePolynomial

from rsdac_drake import (NominalFeedforwardTable, RobustAdaptiveController,
                         UnstructuredUncertainty, load_plant, make_idc,
                         simulate_closed_loop)
from rsdac_drake.baselines.classical import matched_idc_gains
from rsdac_drake.sim.closed_loop import default_simulator_config
from rsdac_drake.sim.integrator_choice import EXPLICIT, with_scheme
from rsdac_drake.study.demo import iiwa_params, iiwa_setup, two_link_setup
from rsdac_drake.control.params import RdacParams
from rsdac_drake.sim.robots import add_plant

CONTROLLERS = ("rdac", "rdac_table", "rdac_1khz", "idc")
TABLES = ("harness", "closed_loop", "evaluation", "duration", "sampled",
          "anatomy", "sampled_discrete", "stiff")
LOG_PERIOD = 0.01
TARGETS = {
    "harness": 1.3,          # project's IDC loop / floor
    "rdac_table_loop": 2.3,  # RDAC (table) loop / floor, continuous
    "rdac_loop": 2.8,        # RDAC (online) loop / floor, continuous
    "rdac_1khz_discrete": 1.0,  # sampled RDAC / project's IDC, 1 kHz plant
    "rdac_table_eval": 2.0,  # controller alone / IDC, 7 joints
    "rdac_eval": 3.0,
}


class _Table:
    """A Markdown table printed as it is measured: the header at once, then
    each row when it is ready (stdout only, so rows never land above their
    header)."""

    def __init__(self, title: str, columns):
        self.rows = []
        print(f"\n## {title}\n", flush=True)
        print("| " + " | ".join(columns) + " |")
        print("|" + "---|" * len(columns), flush=True)

    def row(self, *cells):
        self.rows.append(cells)
        print("| " + " | ".join(str(c) for c in cells) + " |", flush=True)


def _cases():
    return {
        "two_link": (two_link_setup(), RdacParams()),
        "iiwa14": (iiwa_setup(), iiwa_params()),
    }


def _rms_second_half(log, duration):
    """RMS ‖e‖ over the second half of the run (t ≥ duration / 2): many
    samples for a short run too."""
    norms = np.linalg.norm(log.e[log.t >= 0.5 * duration], axis=1)
    return float(np.sqrt(np.mean(norms ** 2))) if norms.size else float("nan")


# ---------------------------------------------------------------------------
# The floor: no project system, no Python, no logger
# ---------------------------------------------------------------------------
def _floor(setup, params, nominal, duration, time_step):
    """CPU time, steps and evaluations of the floor diagram."""
    builder = DiagramBuilder()
    plant, _ = add_plant(builder, setup.robot.true_url, time_step)
    n = plant.num_velocities()
    trajectory = setup.trajectory
    times = np.arange(0.0, duration + 0.1 + 5e-4, 1e-3)
    spline = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        times.tolist(), np.column_stack([trajectory.eval(t)[0]
                                         for t in times]), False)
    source = builder.AddSystem(TrajectorySource(spline, 2))
    split = builder.AddSystem(Demultiplexer([2 * n, n]))
    idc = builder.AddSystem(make_idc(nominal, params,
                                     trajectory.eval(0.0)[0]))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(n)))
    builder.Connect(source.get_output_port(), split.get_input_port())
    builder.Connect(plant.get_state_output_port(),
                    idc.GetInputPort("estimated_state"))
    builder.Connect(split.get_output_port(0),
                    idc.GetInputPort("desired_state"))
    builder.Connect(split.get_output_port(1),
                    idc.GetInputPort("desired_acceleration"))
    builder.Connect(idc.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(with_scheme(default_simulator_config(), EXPLICIT),
                         simulator)
    plant_context = plant.GetMyMutableContextFromRoot(
        simulator.get_mutable_context())
    q_d0, v_d0, _ = trajectory.eval(0.0)
    plant.SetPositions(plant_context, q_d0 + setup.initial_error)
    plant.SetVelocities(plant_context, v_d0)
    start = time.process_time()
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    cpu = time.process_time() - start
    return _Result(cpu, simulator.get_num_steps_taken(),
                   simulator.get_integrator()
                   .get_num_derivative_evaluations(), float("nan"))


@dataclasses.dataclass
class _Result:
    cpu: float  # CPU seconds of the simulation (process time)
    steps: int
    derivative_evaluations: int
    rms: float
    log_mode: str = ""
    log_cpu: float = 0.0  # CPU seconds of the dense logs after the run
    samples: int = 0

    @property
    def evaluations(self) -> int:
        """The integrator's derivative evaluations, or the steps of a
        diagram with no continuous state (a discrete plant under IDC)."""
        return self.derivative_evaluations or self.steps


# ---------------------------------------------------------------------------
# The project's harness
# ---------------------------------------------------------------------------
def _make(kind, nominal, params, setup, duration):
    if kind == "idc":
        return make_idc(nominal, params, setup.trajectory.eval(0.0)[0])
    if kind == "rdac":
        return RobustAdaptiveController(nominal, params)
    if kind == "rdac_1khz":
        return RobustAdaptiveController(nominal, params, sample_period=1e-3)
    table = NominalFeedforwardTable.from_trajectory(
        nominal, setup.trajectory, np.linspace(0.0, duration,
                                               int(duration * 1000) + 1))
    return RobustAdaptiveController(nominal, params, feedforward=table)


def _run(kind, setup, params, nominal, duration, time_step, **options):
    # Free the previous runs' diagrams now, not inside the timed window.
    gc.collect()
    if kind == "floor":
        return _floor(setup, params, nominal, duration, time_step)
    controller = _make(kind, nominal, params, setup, duration)
    trajectory = options.pop("trajectory", setup.trajectory)
    uncertainty = options.pop("uncertainty", None) or setup.make_uncertainty()
    log = simulate_closed_loop(
        setup.robot.true_url, controller, trajectory,
        duration=duration, uncertainty=uncertainty,
        initial_error=setup.initial_error, time_step=time_step,
        **{"log_period": LOG_PERIOD, **options})
    return _Result(log.cpu_time, log.num_steps,
                   log.num_derivative_evaluations,
                   _rms_second_half(log, duration), log.log_mode,
                   log.log_cpu_time, log.t.size)


class _PythonTrajectory:
    """Hides the trajectory's type: the project's source then evaluates it
    in Python (the form every trajectory had before the C++ sources)."""

    def __init__(self, trajectory):
        self._trajectory = trajectory
        self.num_joints = trajectory.num_joints

    def eval(self, t):
        return self._trajectory.eval(t)


class _PythonUncertainty(LeafSystem):
    """The demo's T_u computed in a Python LeafSystem (the form T_u had
    before the C++ block)."""

    def __init__(self, setup):
        super().__init__()
        block = setup.make_uncertainty()
        n = setup.trajectory.num_joints
        self._state = self.DeclareVectorInputPort("state", BasicVector(2 * n))

        def T_u(context):
            return block.T_u(context.get_time(),
                             self._state.Eval(context)[n:])
        self.DeclareVectorOutputPort(
            "generalized_force", BasicVector(n),
            lambda context, output: output.SetFromVector(-T_u(context)))
        self.DeclareVectorOutputPort(
            "uncertainty", BasicVector(n),
            lambda context, output: output.SetFromVector(T_u(context)))


def harness_table(reps, duration, measured):
    """The iiwa's continuous loop: the floor against the project's IDC loop
    in its variants."""
    setup, params = _cases()["iiwa14"]
    nominal = load_plant(setup.robot.nominal_url)
    periodic = {"log_mode": "periodic"}
    variants = {
        "floor (C++ only, no T_u, no logs)": ("floor", {}),
        "IDC loop, logs every 10 ms": ("idc", periodic),
        "IDC loop, logs every 10 ms, dense": ("idc", {"log_mode": "dense"}),
        "IDC loop, logs every 2 ms (the default), periodic": (
            "idc", {"log_period": 2e-3, **periodic}),
        "IDC loop, logs every 2 ms (the default), dense": (
            "idc", {"log_period": 2e-3, "log_mode": "dense"}),
        "IDC loop, no logs (log period > duration)": (
            "idc", {"log_period": 10.0 * duration, **periodic}),
        "IDC loop + monitor (error_cap, progress), dense logs": (
            "idc", {"error_cap": 3.0, "progress": lambda t: None}),
        "IDC loop, Python source and T_u (before)": (
            "idc", {"python": True, **periodic}),
        "RDAC loop (table), no logs": (
            "rdac_table", {"log_period": 10.0 * duration, **periodic}),
        "RDAC loop (table), logs every 10 ms, dense": (
            "rdac_table", {"log_mode": "dense"}),
        "RDAC loop (online), no logs": (
            "rdac", {"log_period": 10.0 * duration, **periodic}),
    }
    results = {name: [] for name in variants}
    # These runs are short: five times the repetitions, for steadier
    # medians of the small differences this table is about.
    for _ in range(5 * reps):
        for name, (kind, options) in variants.items():  # interleaved
            options = dict(options)
            if options.pop("python", False):
                options["trajectory"] = _PythonTrajectory(setup.trajectory)
                options["uncertainty"] = _PythonUncertainty(setup)
            results[name].append(_run(kind, setup, params, nominal, duration,
                                      0.0, **options))
    table = _Table("The harness (iiwa 14, continuous plant)",
                   ["diagram", "CPU (s, median)", "ratio to floor", "steps",
                    "derivative evals", "µs per eval"])
    floor = statistics.median(r.cpu for r in
                              results["floor (C++ only, no T_u, no logs)"])
    for name, runs in results.items():
        cpu = statistics.median(r.cpu for r in runs)
        first = runs[0]
        table.row(name, f"{cpu:.3f}", f"{cpu / floor:.2f}", first.steps,
                  first.evaluations, f"{1e6 * cpu / first.evaluations:.0f}")
        measured[f"harness: {name}"] = cpu / floor
    logs = _Table("The dense logs' own cost (the same runs)",
                  ["diagram", "samples", "log CPU (s, median)",
                   "µs per sample", "share of the run's CPU"])
    for name, runs in results.items():
        if runs[0].log_mode != "dense":
            continue
        log_cpu = statistics.median(r.log_cpu for r in runs)
        cpu = statistics.median(r.cpu for r in runs)
        logs.row(name, runs[0].samples, f"{log_cpu:.4f}",
                 f"{1e6 * log_cpu / runs[0].samples:.1f}",
                 f"{log_cpu / cpu:.2f}")
    return table


def closed_loop_table(reps, duration, robots, measured):
    table = _Table(
        "Closed loop (RK3, accuracy 1e-4, logs every 10 ms)",
        ["robot", "plant", "controller", "CPU (s, median)",
         "ratio to floor", "ratio to IDC loop", "steps", "evals",
         "µs per eval", "RMS ‖e‖, 2nd half (rad)"])
    kinds = ("floor",) + CONTROLLERS
    for robot in robots:
        setup, params = _cases()[robot]
        nominal = load_plant(setup.robot.nominal_url)
        for plant_name, time_step in (("continuous", 0.0),
                                      ("discrete 1 kHz", 1e-3)):
            results = {kind: [] for kind in kinds}
            for _ in range(reps):
                for kind in kinds:  # interleaved
                    results[kind].append(_run(kind, setup, params, nominal,
                                              duration, time_step))
            floor = statistics.median(r.cpu for r in results["floor"])
            idc = statistics.median(r.cpu for r in results["idc"])
            for kind in kinds:
                cpu = statistics.median(r.cpu for r in results[kind])
                first = results[kind][0]
                rms = "–" if kind == "floor" else f"{first.rms:.2e}"
                table.row(robot, plant_name, kind, f"{cpu:.3f}",
                          f"{cpu / floor:.2f}", f"{cpu / idc:.2f}",
                          first.steps, first.evaluations,
                          f"{1e6 * cpu / first.evaluations:.0f}", rms)
                measured[f"{robot} {plant_name} {kind} / floor"] = \
                    cpu / floor
                measured[f"{robot} {plant_name} {kind} / idc"] = cpu / idc
    return table


def _time_evaluations(system, context, set_inputs, count):
    """µs per output evaluation, inputs changed before every call."""
    port = system.GetOutputPort("generalized_force")
    start = time.process_time()
    for k in range(count):
        set_inputs(k)
        port.Eval(context)
    return 1e6 * (time.process_time() - start) / count


def evaluation_table(count, measured):
    table = _Table("One controller evaluation",
                   ["robot", "n", "controller", "µs per evaluation",
                    "ratio to IDC"])
    for robot, (setup, params) in _cases().items():
        nominal = load_plant(setup.robot.nominal_url)
        n = nominal.num_velocities()
        feedforward = NominalFeedforwardTable.from_trajectory(
            nominal, setup.trajectory, np.linspace(0.0, 1.0, 1001))
        systems = {
            "rdac": RobustAdaptiveController(nominal, params),
            "rdac_table": RobustAdaptiveController(nominal, params,
                                                   feedforward=feedforward),
            "idc": make_idc(nominal, params, setup.trajectory.eval(0.0)[0]),
        }
        rng = np.random.default_rng(0)
        states = rng.normal(0.0, 0.3, (count, 2 * n))
        setters = {}
        for kind, system in systems.items():
            context = system.CreateDefaultContext()
            inputs = [system.GetInputPort(name) for name in (
                "estimated_state", "desired_state", "desired_acceleration")]

            def set_inputs(k, context=context, inputs=inputs):
                t = (k % 1000) * 1e-3
                q_d, v_d, a_d = setup.trajectory.eval(t)
                context.SetTime(t)
                inputs[0].FixValue(context, np.concatenate([q_d, v_d])
                                   + 0.05 * states[k])
                inputs[1].FixValue(context, np.concatenate([q_d, v_d]))
                inputs[2].FixValue(context, a_d)

            setters[kind] = (system, context, set_inputs)
        # Blocks of calls, the kinds interleaved: each block's cost with
        # the output evaluated minus the same block's input changes alone;
        # the median over blocks.
        blocks = {kind: [] for kind in systems}
        for _ in range(9):
            for kind, (system, context, set_inputs) in setters.items():
                gc.collect()
                start = time.process_time()
                for k in range(count):
                    set_inputs(k)
                overhead = 1e6 * (time.process_time() - start) / count
                blocks[kind].append(_time_evaluations(
                    system, context, set_inputs, count) - overhead)
        costs = {kind: statistics.median(values)
                 for kind, values in blocks.items()}
        for kind, cost in costs.items():
            table.row(robot, n, kind, f"{cost:.1f}",
                      f"{cost / costs['idc']:.2f}")
            measured[f"{robot} eval {kind} / idc"] = cost / costs["idc"]
    return table


def duration_table(reps, durations):
    setup, params = _cases()["iiwa14"]
    nominal = load_plant(setup.robot.nominal_url)
    table = _Table("Cost against simulated duration (iiwa 14, continuous)",
                   ["simulated s", "controller", "CPU (s, median)",
                    "CPU per simulated s", "ratio to IDC loop"])
    for duration in durations:
        cpus = {kind: [] for kind in CONTROLLERS}
        for _ in range(reps):
            for kind in CONTROLLERS:
                cpus[kind].append(_run(kind, setup, params, nominal,
                                        duration, 0.0).cpu)
        idc = statistics.median(cpus["idc"])
        for kind in CONTROLLERS:
            cpu = statistics.median(cpus[kind])
            table.row(f"{duration:g}", kind, f"{cpu:.3f}",
                      f"{cpu / duration:.3f}", f"{cpu / idc:.2f}")
    return table


def sampled_table(reps, durations):
    """Sampled RDAC (1 kHz) on the two-link arm, continuous plant: the cost
    per simulated second for each ξ mode as the run gets longer."""
    setup, base = _cases()["two_link"]
    nominal = load_plant(setup.robot.nominal_url)
    modes = {
        "discontinuous (α = 0)": dict(xi_alpha=0.0),
        "boundary layer (α = 0.1, β = 0)": dict(xi_alpha=0.1, xi_beta=0.0),
        "continuous (α = 0.1, β = 0.5)": dict(xi_alpha=0.1, xi_beta=0.5),
    }
    table = _Table("Sampled RDAC (1 kHz) per ξ mode (two-link, continuous "
                   "plant)", ["ξ mode", "simulated s", "CPU (s, median)",
                              "CPU per simulated s",
                              "steps per simulated s"])
    for mode, changes in modes.items():
        params = dataclasses.replace(base, **changes)
        for duration in durations:
            cpus, steps = [], 0
            for _ in range(reps):
                gc.collect()
                controller = RobustAdaptiveController(nominal, params,
                                                      sample_period=1e-3)
                log = simulate_closed_loop(
                    setup.robot.true_url, controller, setup.trajectory,
                    duration=duration, uncertainty=setup.make_uncertainty(),
                    initial_error=setup.initial_error, log_period=LOG_PERIOD)
                cpus.append(log.cpu_time)
                steps = log.num_steps
            cpu = statistics.median(cpus)
            table.row(mode, f"{duration:g}", f"{cpu:.3f}",
                      f"{cpu / duration:.3f}", f"{steps / duration:.0f}")
    return table


class _CallbackFloor(LeafSystem):
    """A trivial Python leaf: reads one input port, sets a constant output
    (what any Python system costs per evaluation, whatever it computes)."""

    def __init__(self, size, n):
        super().__init__()
        port = self.DeclareVectorInputPort("u", BasicVector(size))
        zero = np.zeros(n)

        def calc(context, output):
            port.Eval(context)
            output.SetFromVector(zero)
        self.DeclareVectorOutputPort("generalized_force", BasicVector(n),
                                     calc)


def _two_inverse_dynamics(nominal):
    """MatrixGain → Demux → 2 × InverseDynamics → Mux → MatrixGain: the
    online controller's nominal part without the rest."""
    from pydrake.systems.controllers import InverseDynamics
    from pydrake.systems.primitives import MatrixGain, Multiplexer
    from rsdac_drake.control.controller import undamped_context
    n = nominal.num_velocities()
    builder = DiagramBuilder()
    rows = builder.AddSystem(MatrixGain(np.eye(5 * n)))
    builder.ExportInput(rows.get_input_port(), "u")
    split = builder.AddSystem(Demultiplexer([2 * n, 2 * n, n]))
    builder.Connect(rows.get_output_port(), split.get_input_port())
    stack = builder.AddSystem(Multiplexer([n, n]))
    for i in range(2):
        system = builder.AddSystem(InverseDynamics(
            nominal, plant_context=undamped_context(nominal)))
        builder.Connect(split.get_output_port(i),
                        system.get_input_port_estimated_state())
        builder.Connect(split.get_output_port(2),
                        system.get_input_port_desired_acceleration())
        builder.Connect(system.get_output_port(), stack.get_input_port(i))
    total = builder.AddSystem(MatrixGain(np.hstack([4.0 / 3.0 * np.eye(n),
                                                    -1.0 / 3.0 * np.eye(n)])))
    builder.Connect(stack.get_output_port(), total.get_input_port())
    builder.ExportOutput(total.get_output_port(), "generalized_force")
    return builder.Build()


def _idc_loop_derivatives(setup, params, nominal, python_leaf):
    """A function timing one derivative evaluation of the iiwa's IDC loop
    (true plant, Drake's IDC, the project's C++ trajectory source and T_u,
    no logger), with or without a trivial Python leaf reading the plant's
    state and adding zero to the torque: what one Python callback costs
    inside a closed loop, not alone."""
    from pydrake.systems.primitives import Adder
    from rsdac_drake.sim.trajectories import DesiredTrajectorySource
    builder = DiagramBuilder()
    plant, _ = add_plant(builder, setup.robot.true_url, 0.0)
    n = plant.num_velocities()
    idc = builder.AddSystem(make_idc(nominal, params,
                                     setup.trajectory.eval(0.0)[0]))
    source = builder.AddSystem(DesiredTrajectorySource(setup.trajectory))
    uncertainty = builder.AddSystem(setup.make_uncertainty())
    adder = builder.AddSystem(Adder(3 if python_leaf else 2, n))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(n)))
    state = plant.get_state_output_port()
    builder.Connect(state, idc.GetInputPort("estimated_state"))
    builder.Connect(source.GetOutputPort("desired_state"),
                    idc.GetInputPort("desired_state"))
    builder.Connect(source.GetOutputPort("desired_acceleration"),
                    idc.GetInputPort("desired_acceleration"))
    builder.Connect(state, uncertainty.GetInputPort("state"))
    builder.Connect(idc.GetOutputPort("generalized_force"),
                    adder.get_input_port(0))
    builder.Connect(uncertainty.GetOutputPort("generalized_force"),
                    adder.get_input_port(1))
    if python_leaf:
        leaf = builder.AddSystem(_CallbackFloor(2 * n, n))
        builder.Connect(state, leaf.get_input_port())
        builder.Connect(leaf.get_output_port(), adder.get_input_port(2))
    builder.Connect(adder.get_output_port(),
                    plant.get_applied_generalized_force_input_port())
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q_d, v_d, _ = setup.trajectory.eval(0.5)
    plant.SetPositions(plant_context, q_d + 0.01)
    plant.SetVelocities(plant_context, v_d)
    x = context.get_continuous_state_vector().CopyToVector()

    def set_inputs(k):
        context.SetTimeAndContinuousState(0.5 + 1e-6 * k,
                                          x * (1.0 + 1e-9 * k))
    return set_inputs, lambda: diagram.EvalTimeDerivatives(context)


def anatomy_table(count, measured):
    """Where one evaluation of the continuous-law controller goes (iiwa, 7
    joints), everything interleaved in one run; costs with the input
    updates subtracted, medians over blocks of ``count`` calls."""
    from pydrake.systems.controllers import InverseDynamics
    from rsdac_drake.control.controller import undamped_context
    setup, params = _cases()["iiwa14"]
    nominal = load_plant(setup.robot.nominal_url)
    n = nominal.num_velocities()
    feedforward = NominalFeedforwardTable.from_trajectory(
        nominal, setup.trajectory, np.linspace(0.0, 1.0, 1001))
    rng = np.random.default_rng(0)
    samples = [setup.trajectory.eval((k % 1000) * 1e-3)
               for k in range(count)]
    noise = 0.05 * rng.normal(0.0, 0.3, (count, 2 * n))
    controller_inputs = [
        (np.concatenate(s[:2]) + noise[k], np.concatenate(s[:2]), s[2])
        for k, s in enumerate(samples)]
    plain = [(rng.uniform(-1.0, 1.0, 2 * n), rng.uniform(-1.0, 1.0, n))
             for _ in range(count)]
    stacked = [(np.concatenate(u),) for u in controller_inputs]

    def case(system, values, port=None, inputs=None):
        context = system.CreateDefaultContext()
        inputs = inputs or [system.get_input_port(i)
                            for i in range(system.num_input_ports())]
        out = port(system, context) if port else (
            lambda o=system.GetOutputPort("generalized_force"): o.Eval(
                context))

        def set_inputs(k):
            context.SetTime((k % 1000) * 1e-3)
            for p, v in zip(inputs, values[k]):
                p.FixValue(context, v)
        return set_inputs, out

    def leaf_signals(system, context):
        leaf = system.robust_term
        sub = system.GetSubsystemContext(leaf, context)
        port = leaf.GetInputPort("signals")
        return lambda: port.Eval(sub)

    def leaf_law(system, context):
        leaf = system.robust_term
        sub = system.GetSubsystemContext(leaf, context)
        # Inputs cached (evaluated once per input change, untimed: the
        # overhead pass below runs the same call).
        return lambda: leaf._continuous_law(sub)

    idc = make_idc(nominal, params, setup.trajectory.eval(0.0)[0])
    ID = InverseDynamics(nominal, plant_context=undamped_context(nominal))
    online = RobustAdaptiveController(nominal, params)
    table = RobustAdaptiveController(nominal, params, feedforward=feedforward)
    ctrl_inputs = lambda c: [c.GetInputPort(name) for name in (
        "estimated_state", "desired_state", "desired_acceleration")]
    cases = {
        "Drake's IDC": case(idc, controller_inputs, inputs=ctrl_inputs(idc)),
        "one InverseDynamics": case(ID, plain),
        "two InverseDynamics (gain, demux, mux, gain)": case(
            _two_inverse_dynamics(nominal), stacked),
        "a trivial Python leaf (callback floor)": case(
            _CallbackFloor(5 * n, n), stacked),
        "RDAC, table": case(table, controller_inputs,
                            inputs=ctrl_inputs(table)),
        "RDAC, table: the C++ part alone (leaf's input)": case(
            table, controller_inputs, leaf_signals, ctrl_inputs(table)),
        "RDAC, online": case(online, controller_inputs,
                             inputs=ctrl_inputs(online)),
        "RDAC, online: the C++ part alone (leaf's input)": case(
            online, controller_inputs, leaf_signals, ctrl_inputs(online)),
        "IDC loop, one derivative evaluation (state update subtracted)":
            _idc_loop_derivatives(setup, params, nominal, False),
        "the same + a trivial Python leaf": _idc_loop_derivatives(
            setup, params, nominal, True),
    }
    blocks = {name: [] for name in cases}
    for _ in range(9):
        for name, (set_inputs, out) in cases.items():  # interleaved
            gc.collect()
            start = time.process_time()
            for k in range(count):
                set_inputs(k)
            overhead = time.process_time() - start
            start = time.process_time()
            for k in range(count):
                set_inputs(k)
                out()
            blocks[name].append(1e6 * (time.process_time() - start
                                       - overhead) / count)
    # The leaf's law alone, its inputs already evaluated (a Python call,
    # without the callback's own cost).
    for system, name in ((table, "RDAC, table"), (online, "RDAC, online")):
        set_inputs, law = case(system, controller_inputs, leaf_law,
                               ctrl_inputs(system))
        values = []
        for _ in range(9):
            set_inputs(0)
            law()
            start = time.process_time()
            for _ in range(count):
                law()
            values.append(1e6 * (time.process_time() - start) / count)
        blocks[f"{name}: the leaf's law, inputs cached"] = values
    table_out = _Table("Anatomy of one continuous-law evaluation (iiwa 14)",
                       ["what", "µs per evaluation", "ratio to IDC"])
    costs = {name: statistics.median(v) for name, v in blocks.items()}
    idc_cost = costs["Drake's IDC"]
    for name, cost in costs.items():
        table_out.row(name, f"{cost:.1f}", f"{cost / idc_cost:.2f}")
        measured[f"anatomy: {name}"] = cost / idc_cost
    print(f"\n({len(online.GetSystems())} subsystems online, "
          f"{len(table.GetSystems())} with the table; one Python callback "
          "per evaluation; the leaf reads 2 input ports online, 1 with the "
          "table)", flush=True)
    return table_out


class _Hold(LeafSystem):
    """One periodic Python update that copies its input into a discrete
    state, exported by a C++ state output port: the least a sampled Python
    controller costs."""

    def __init__(self, n, period):
        super().__init__()
        self._u = self.DeclareVectorInputPort("u", BasicVector(n))
        self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("y", DiscreteStateIndex(0))

    def _update(self, context, discrete_state):
        discrete_state.get_mutable_vector(0).SetFromVector(
            self._u.Eval(context))


def _callback_floor(nominal, params, q_ref, period=1e-3):
    """The callback floor: Drake's (stateless) C++ InverseDynamics with
    IDC's gains, a_ref = q̈_d - k_p e - k_d ė, held by one trivial Python
    update per sample. It tracks like IDC (so the plant costs the same) and
    has no continuous state (so the simulator integrates nothing), like the
    sampled RDAC."""
    n = nominal.num_velocities()
    kp, kd = matched_idc_gains(nominal, params, q_ref)
    builder = DiagramBuilder()
    inputs = builder.AddSystem(Multiplexer([2 * n, 2 * n, n]))
    I = np.eye(n)
    gain = builder.AddSystem(MatrixGain(np.hstack(
        [-np.diag(kp), -np.diag(kd), np.diag(kp), np.diag(kd), I])))
    inverse = builder.AddSystem(InverseDynamics(nominal))
    hold = builder.AddSystem(_Hold(n, period))
    for i, name in enumerate(("estimated_state", "desired_state",
                              "desired_acceleration")):
        builder.ExportInput(inputs.get_input_port(i), name)
    builder.Connect(inputs.get_output_port(), gain.get_input_port())
    builder.ConnectInput("estimated_state",
                         inverse.get_input_port_estimated_state())
    builder.Connect(gain.get_output_port(),
                    inverse.get_input_port_desired_acceleration())
    builder.Connect(inverse.get_output_port_generalized_force(),
                    hold.get_input_port())
    builder.ExportOutput(hold.get_output_port(), "generalized_force")
    return builder.Build()


class _CoulombStateKept(UnstructuredUncertainty):
    """The demo's T_u keeping the Coulomb block's constant state even where
    simulate_closed_loop would drop it (the loop as it was before)."""

    def without_coulomb_state(self):
        return self


def sampled_discrete_table(reps, duration, measured):
    """The sampled RDAC (1 kHz) on the iiwa's 1 kHz discrete plant, logs
    every 10 ms: per sample against the project's IDC loop and the
    callback floor."""
    setup, params = _cases()["iiwa14"]
    nominal = load_plant(setup.robot.nominal_url)
    n = nominal.num_velocities()
    table = NominalFeedforwardTable.from_trajectory(
        nominal, setup.trajectory, np.linspace(0.0, duration,
                                               int(duration * 1000) + 1))

    def rdac(**kwargs):
        return lambda: RobustAdaptiveController(nominal, params,
                                                sample_period=1e-3, **kwargs)

    def kept():
        return _CoulombStateKept(
            n, viscous=setup.viscous, coulomb=setup.coulomb,
            disturbance=setup.make_uncertainty().disturbance)
    variants = {
        "IDC loop (Drake's IDC, continuous PID state)": (
            lambda: make_idc(nominal, params, setup.trajectory.eval(0.0)[0]),
            None),
        "callback floor (C++ inverse dynamics held by a trivial Python "
        "update)": (lambda: _callback_floor(
            nominal, params, setup.trajectory.eval(0.0)[0]), None),
        "RDAC sampled, online, remedy (default)": (rdac(), None),
        "RDAC sampled, online, paper's law": (
            rdac(sampling_remedy=False), None),
        "RDAC sampled, table, remedy": (rdac(feedforward=table), None),
        "RDAC sampled, table, paper's law": (
            rdac(feedforward=table, sampling_remedy=False), None),
        "RDAC sampled, online, remedy, Coulomb state kept": (rdac(), kept),
    }
    results = {name: [] for name in variants}
    for _ in range(reps):
        for name, (make, uncertainty) in variants.items():  # interleaved
            gc.collect()
            log = simulate_closed_loop(
                setup.robot.true_url, make(), setup.trajectory,
                duration=duration, time_step=1e-3,
                uncertainty=(uncertainty or setup.make_uncertainty)(),
                initial_error=setup.initial_error, log_period=LOG_PERIOD)
            results[name].append(_Result(
                log.cpu_time, log.num_steps, log.num_derivative_evaluations,
                _rms_second_half(log, duration)))
    table_ = _Table("Sampled controller on the 1 kHz discrete plant (iiwa "
                    "14, logs every 10 ms)",
                    ["loop", "CPU (s, median)", "ratio to IDC loop",
                     "µs per sample", "derivative evals",
                     "RMS ‖e‖, 2nd half (rad)"])
    idc = statistics.median(
        r.cpu for r in results["IDC loop (Drake's IDC, continuous PID "
                               "state)"])
    for name, runs in results.items():
        cpu = statistics.median(r.cpu for r in runs)
        first = runs[0]
        table_.row(name, f"{cpu:.3f}", f"{cpu / idc:.2f}",
                   f"{1e6 * cpu / first.steps:.0f}",
                   first.derivative_evaluations, f"{first.rms:.2e}")
        measured[f"sampled discrete: {name}"] = cpu / idc
    sample_pieces_table(setup, params, nominal)
    return table_


def _best_per_call(function, count=2000, blocks=5):
    """µs per call of ``function(k)``, the best of ``blocks`` blocks of
    ``count`` calls (the least disturbed by other load)."""
    best = float("inf")
    for _ in range(blocks):
        gc.collect()
        start = time.process_time()
        for k in range(count):
            function(k)
        best = min(best, 1e6 * (time.process_time() - start) / count)
    return best


def sample_pieces_table(setup, params, nominal):
    """The pieces of one sample of the sampled RDAC (iiwa 14, online,
    remedy on), each timed alone in this process: the best of 5 blocks of
    2000 calls, inputs changed before every call where a cache would
    otherwise answer (the cost of changing them subtracted). The update
    callback is the sum of the rest, plus the law's own Python (eq. 9's
    gain, φ̂, the drive and the checks) and the writes of the held values
    and of [â, b̂]."""
    from rsdac_drake.control.dynamics import ManipulatorDynamics
    from rsdac_drake.control.law import sampled_robust_torque
    from rsdac_drake.control.robust_term import symmetric_eigen
    n = nominal.num_velocities()
    controller = RobustAdaptiveController(nominal, params,
                                          sample_period=1e-3)
    context = controller.CreateDefaultContext()
    leaf = controller.robust_term
    leaf_context = leaf.GetMyContextFromRoot(context)
    ports = [controller.GetInputPort(name) for name in (
        "estimated_state", "desired_state", "desired_acceleration")]
    rng = np.random.default_rng(0)
    samples = []
    for k in range(100):
        q_d, v_d, a_d = setup.trajectory.eval(1e-3 * k)
        x_d = np.concatenate([q_d, v_d])
        samples.append((1e-3 * k, x_d + rng.normal(0.0, 0.01, 2 * n), x_d,
                        a_d))
    # Bounds as the demo's run has them (the remedy raises ξ).
    controller.set_adaptive_state(context, [8.0, 4.0, 1.0], [8.0, 4.0, 1.0])

    def set_inputs(k):
        t, x, x_d, a_d = samples[k % 100]
        context.SetTime(t)
        for port, value in zip(ports, (x, x_d, a_d)):
            port.FixValue(context, value)
    checked, signals = (leaf.GetInputPort(name) for name in ("checked",
                                                             "signals"))
    dynamics = ManipulatorDynamics(nominal)
    M0 = dynamics.mass_matrix(samples[0][2][:n])
    eigen = np.linalg.eigh(M0)
    set_inputs(0)
    e_s = np.array(controller.GetOutputPort("sliding_variable").Eval(context))
    e_s = e_s + 0.01
    change = _best_per_call(set_inputs)
    update = leaf.AllocateDiscreteVariables()
    pieces = {
        # The leaf's own update callback, as the simulator calls it (the
        # System's EvalUniquePeriodicDiscreteUpdate from Python would add
        # the allocation and copy of a whole DiscreteValues, which the
        # simulator does not pay).
        "the update callback (RobustTerm._sample), inputs changed":
            lambda k: (set_inputs(k), leaf._sample(leaf_context, update)),
        "the inputs and the C++ blocks (checked, signals), inputs changed":
            lambda k: (set_inputs(k), checked.Eval(leaf_context),
                       signals.Eval(leaf_context)),
        "M₀(q_d) through ManipulatorDynamics (SetPositions, "
        "CalcMassMatrix)": lambda k: dynamics.mass_matrix(
            samples[k % 100][2][:n]),
        "np.linalg.eigh(M₀)": lambda k: np.linalg.eigh(M0),
        "symmetric_eigen(M₀) (LAPACK dsyev)": lambda k: symmetric_eigen(M0),
        "np.linalg.eigvalsh(M₀)": lambda k: np.linalg.eigvalsh(M0),
        "symmetric_eigen(M₀, vectors=False)":
            lambda k: symmetric_eigen(M0, False),
        "sampled_robust_torque, decomposition given": lambda k:
            sampled_robust_torque(12.0, 12.0, e_s, float(np.linalg.norm(
                e_s)), params.xi_alpha, 1e-3, 50.0, None, 1.0, eigen=eigen),
    }
    table = _Table("One sample's pieces (iiwa 14, online, remedy; best of "
                   "5 blocks)", ["piece", "µs per call"])
    for name, function in pieces.items():
        cost = _best_per_call(function)
        if "inputs changed" in name:
            cost -= change
        table.row(name, f"{cost:.1f}")
    return table


def targets_table(measured):
    """The speed targets against this run's ratios (rows for what was
    measured)."""
    table = _Table("Against the targets (iiwa 14, boundary-layer ξ)",
                   ["target", "measured", "met"])
    checks = (
        ("project's IDC loop ≤ 1.3 × floor (logs every 10 ms)",
         "harness: IDC loop, logs every 10 ms", TARGETS["harness"]),
        ("project's IDC loop ≤ 1.3 × floor (logs every 10 ms, dense)",
         "harness: IDC loop, logs every 10 ms, dense", TARGETS["harness"]),
        ("project's IDC loop ≤ 1.3 × floor (no logs)",
         "harness: IDC loop, no logs (log period > duration)",
         TARGETS["harness"]),
        ("RDAC loop, table ≤ 2.3 × floor (logs every 10 ms)",
         "iiwa14 continuous rdac_table / floor", TARGETS["rdac_table_loop"]),
        ("RDAC loop, table ≤ 2.3 × floor (no logs)",
         "harness: RDAC loop (table), no logs", TARGETS["rdac_table_loop"]),
        ("RDAC loop, online ≤ 2.8 × floor (logs every 10 ms)",
         "iiwa14 continuous rdac / floor", TARGETS["rdac_loop"]),
        ("RDAC loop, online ≤ 2.8 × floor (no logs)",
         "harness: RDAC loop (online), no logs", TARGETS["rdac_loop"]),
        ("sampled RDAC ≤ 1.0 × IDC loop, 1 kHz discrete plant",
         "iiwa14 discrete 1 kHz rdac_1khz / idc",
         TARGETS["rdac_1khz_discrete"]),
        ("controller alone, table ≤ 2.0 × IDC (7 joints)",
         "iiwa14 eval rdac_table / idc", TARGETS["rdac_table_eval"]),
        ("controller alone, online ≤ 3.0 × IDC (7 joints)",
         "iiwa14 eval rdac / idc", TARGETS["rdac_eval"]),
    )
    for label, key, target in checks:
        if key in measured:
            value = measured[key]
            table.row(label, f"{value:.2f}",
                      "yes" if value <= target else "no")
    return table


# ---------------------------------------------------------------------------
# Stiff loops: integration_scheme auto against today's RK3
# ---------------------------------------------------------------------------
RK3_TODAY = SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-4,
                            max_step_size=0.01)
RK3_REFERENCE = SimulatorConfig(integration_scheme="runge_kutta3",
                                accuracy=1e-7, max_step_size=0.01)
STIFF_TARGETS = {"speed_up": 10.0, "rms": 0.005, "shipped": 1.1}


def _timed(function):
    """(result, this process's CPU seconds of the whole call: the
    integrator's choice and the diagram's construction included)."""
    gc.collect()
    start = time.process_time()
    result = function()
    return result, time.process_time() - start


def _stiff_arm_run(kind, duration, config):
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__))), "tests"))
    from stiff_arm import stiff_arm_trajectory, write_stiff_arm
    import tempfile
    folder = tempfile.mkdtemp(prefix="stiff_arm-")
    nominal_url, true_url = write_stiff_arm(folder)
    trajectory = stiff_arm_trajectory()
    nominal = load_plant(nominal_url)
    controller = (make_idc(nominal, RdacParams(), trajectory.eval(0.0)[0])
                  if kind == "idc" else RobustAdaptiveController(
                      nominal, RdacParams()))
    return simulate_closed_loop(
        true_url, controller, trajectory, duration=duration,
        uncertainty=UnstructuredUncertainty(4, viscous=0.5, coulomb=1.0),
        initial_error=np.full(4, 0.02), simulator_config=config,
        log_period=LOG_PERIOD)


def stiff_table(duration, scenario_duration, measured):
    """``auto`` (the default) against today's RK3 at 1e-4 and an accurate
    RK3 at 1e-7: on the stiff light-wrist arm of tests/stiff_arm.py, then
    on every shipped scenario (at most ``scenario_duration`` simulated
    seconds each, all its controllers) and the two demos. CPU seconds of
    the whole call, one run each, interleaved."""
    stiff_arm_table(duration, measured)
    return shipped_table(duration, scenario_duration, measured)


def stiff_arm_table(duration, measured):
    """The stiff arm's rows of :func:`stiff_table`."""
    table = _Table(f"Stiff loops: auto against RK3 ({duration:g} s, the "
                   "stiff arm of tests/stiff_arm.py)",
                   ["loop", "auto ran", "auto (s)", "steps",
                    "RK3 1e-4 (s)", "steps", "RK3 / auto",
                    "RMS ‖e‖ auto", "RMS ‖e‖ RK3 1e-7", "RMS off by",
                    "met"])
    for kind in ("rdac", "idc"):
        auto, t_auto = _timed(lambda: _stiff_arm_run(kind, duration, None))
        rk3, t_rk3 = _timed(lambda: _stiff_arm_run(kind, duration,
                                                   RK3_TODAY))
        ref = _stiff_arm_run(kind, duration, RK3_REFERENCE)
        rms, rms_ref = (_rms_second_half(log, duration) for log in
                        (auto, ref))
        off = abs(rms / rms_ref - 1.0)
        ratio = t_rk3 / t_auto
        met = off <= STIFF_TARGETS["rms"] and (
            kind != "rdac" or ratio >= STIFF_TARGETS["speed_up"])
        measured[f"stiff arm {kind} RK3 / auto"] = ratio
        table.row(f"stiff arm, {kind}", auto.integrator.scheme,
                  f"{t_auto:.2f}", auto.num_steps, f"{t_rk3:.2f}",
                  rk3.num_steps, f"{ratio:.1f}", f"{rms:.6g}",
                  f"{rms_ref:.6g}", f"{100 * off:.3f} %",
                  "yes" if met else "no")
    return table


def shipped_table(duration, scenario_duration, measured):
    """The shipped scenarios' and the demos' rows of :func:`stiff_table`."""
    from rsdac_drake.study.scenarios import (list_scenarios, load_scenario,
                                       run_scenario, scenarios_path)
    table = _Table(f"Stiff loops: auto against today's RK3 on the shipped "
                   f"scenarios (at most {scenario_duration:g} s each) and "
                   f"the demos ({duration:g} s)",
                   ["set-up", "auto ran", "auto (s)", "RK3 1e-4 (s)",
                    "auto / RK3", "largest RMS ‖e‖ difference", "met"])

    def scenario_runs(name, config):
        scenario = load_scenario(scenarios_path() / f"{name}.yaml")
        if not scenario.events:  # events are placed in the full run
            scenario.duration = min(scenario.duration, scenario_duration)
        if config is not None:
            scenario.simulator = config
        return run_scenario(scenario, warn=lambda message: None)

    def demo_runs(robot, config):
        setup, params = _cases()[robot]
        nominal = load_plant(setup.robot.nominal_url)
        logs = {}
        for kind in ("rdac", "idc"):
            logs[kind] = simulate_closed_loop(
                setup.robot.true_url,
                _make(kind, nominal, params, setup, duration),
                setup.trajectory, duration=duration,
                uncertainty=setup.make_uncertainty(),
                initial_error=setup.initial_error, simulator_config=config)
        return logs

    cases = [(f"demo {robot}", lambda config, robot=robot:
              demo_runs(robot, config)) for robot in ("two_link", "iiwa14")]
    cases += [(name, lambda config, name=name: scenario_runs(name, config))
              for name, _ in list_scenarios()]
    worst = 0.0
    for label, runs in cases:
        auto, t_auto = _timed(lambda: runs(None))
        rk3, t_rk3 = _timed(lambda: runs(RK3_TODAY))
        span = {key: float(log.t[-1]) for key, log in rk3.items()}
        off = max(abs(_rms_second_half(auto[key], span[key])
                      / _rms_second_half(rk3[key], span[key]) - 1.0)
                  for key in rk3)
        ratio = t_auto / t_rk3
        worst = max(worst, ratio)
        schemes = sorted({log.integrator.scheme for log in auto.values()})
        table.row(label, ", ".join(schemes), f"{t_auto:.2f}", f"{t_rk3:.2f}",
                  f"{ratio:.2f}", f"{100 * off:.3g} %",
                  "yes" if ratio <= STIFF_TARGETS["shipped"]
                  and off <= STIFF_TARGETS["rms"] else "no")
    measured["shipped auto / RK3, worst"] = worst
    return table


def campaign_section(quick: bool) -> str:
    """The campaign benchmark (scripts/benchmark_campaign.py)."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from benchmark_campaign import section
    return section(quick)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--quick", action="store_true",
                        help="one repetition, 2 s, iiwa only")
    parser.add_argument("--tables", nargs="+", choices=TABLES,
                        default=list(TABLES),
                        help="the tables to measure (default: all); the "
                        "targets table follows from them")
    parser.add_argument("--scenario-duration", type=float, default=3.0,
                        help="the stiff table runs each shipped scenario "
                        "for at most this many simulated seconds")
    parser.add_argument("--campaign", action="store_true",
                        help="also run the campaign section "
                        "(scripts/benchmark_campaign.py)")
    args = parser.parse_args(argv)
    reps, duration, robots = args.reps, args.duration, ("two_link", "iiwa14")
    durations = (2.0, 4.0, 8.0)
    if args.quick:
        reps, duration, robots, durations = 1, 2.0, ("iiwa14",), (1.0, 2.0)
    from importlib.metadata import version
    print(f"drake {version('drake')}, Python {platform.python_version()}, "
          f"{platform.machine()}, {os.cpu_count()} cores; {reps} "
          f"repetitions, {duration:g} s simulated", flush=True)
    start, cpu_start = time.perf_counter(), time.process_time()
    measured = {}
    if "harness" in args.tables:
        harness_table(reps, duration, measured)
    if "closed_loop" in args.tables:
        closed_loop_table(reps, duration, robots, measured)
    if "evaluation" in args.tables:
        evaluation_table(500 if not args.quick else 200, measured)
    if "duration" in args.tables:
        duration_table(reps, durations)
    if "sampled" in args.tables:
        sampled_table(reps, (2.0, 8.0) if args.quick else (2.0, 8.0, 32.0))
    if "anatomy" in args.tables:
        anatomy_table(500 if not args.quick else 200, measured)
    if "sampled_discrete" in args.tables:
        sampled_discrete_table(reps, duration, measured)
    if "stiff" in args.tables:
        stiff_table(duration, 2.0 if args.quick else args.scenario_duration,
                    measured)
    targets_table(measured)
    if args.campaign:
        print("\n## Campaigns\n")
        print(campaign_section(args.quick))
    print(f"\n(benchmark took {time.perf_counter() - start:.0f} s of wall "
          f"time, {time.process_time() - cpu_start:.0f} s of CPU)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
