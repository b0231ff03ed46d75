"""What every benchmark table shares: the demo set-ups, the floor, one
timed closed-loop run of a controller kind, the loop's wiring without a
logger, and a Markdown table printed as it is measured.

Times are this process's CPU seconds (``time.process_time``); a table runs
its variants interleaved in one process, so that its ratios (against the
floor, against Drake's InverseDynamicsController) compare runs under the
same load.
"""

from __future__ import annotations

import dataclasses
import gc
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (Adder, ConstantVectorSource,
                                        Demultiplexer, TrajectorySource)
from pydrake.trajectories import PiecewisePolynomial

from rsdac_drake import (NominalFeedforwardTable, RobustAdaptiveController,
                         make_idc, simulate_closed_loop)
from rsdac_drake.control.params import RdacParams
from rsdac_drake.sim.closed_loop import default_simulator_config
from rsdac_drake.sim.integrator_choice import EXPLICIT, with_scheme
from rsdac_drake.sim.robots import add_plant
from rsdac_drake.sim.trajectories import DesiredTrajectorySource
from rsdac_drake.study.demo import iiwa_params, iiwa_setup, two_link_setup

CONTROLLERS = ("rdac", "rdac_table", "rdac_1khz", "idc")
LOG_PERIOD = 0.01
SCRIPTS = Path(__file__).resolve().parents[1]  # benchmark_campaign.py
TESTS = SCRIPTS.parent / "tests"  # the unseen arms (stiff_arm.py)


class Table:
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


def demo_cases():
    """The demo set-ups: the mismatched two-link arm and iiwa 14, each with
    its RDAC parameters."""
    return {
        "two_link": (two_link_setup(), RdacParams()),
        "iiwa14": (iiwa_setup(), iiwa_params()),
    }


def rms_second_half(log, duration):
    """RMS ‖e‖ over the second half of the run (t ≥ duration / 2): many
    samples for a short run too."""
    norms = np.linalg.norm(log.e[log.t >= 0.5 * duration], axis=1)
    return float(np.sqrt(np.mean(norms ** 2))) if norms.size else float("nan")


@dataclasses.dataclass
class Result:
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


def timed(function):
    """(result, this process's CPU seconds of the whole call: the
    integrator's choice and the diagram's construction included)."""
    gc.collect()
    start = time.process_time()
    result = function()
    return result, time.process_time() - start


def best_per_call(function, count=2000, blocks=5):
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


# ---------------------------------------------------------------------------
# The floor: no project system, no Python, no logger
# ---------------------------------------------------------------------------
def floor_run(setup, params, nominal, duration, time_step):
    """CPU time, steps and evaluations of the floor diagram: the true plant
    with its own joint damping (no other T_u), Drake's
    InverseDynamicsController, the trajectory as a C++ TrajectorySource (a
    C² cubic spline through samples every 1 ms), no Python system and no
    logger."""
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
    return Result(cpu, simulator.get_num_steps_taken(),
                  simulator.get_integrator()
                  .get_num_derivative_evaluations(), float("nan"))


# ---------------------------------------------------------------------------
# The project's harness
# ---------------------------------------------------------------------------
def make(kind, nominal, params, setup, duration):
    """The controller of one kind (CONTROLLERS): ``rdac`` (online nominal
    model), ``rdac_table`` (the off-line feedforward table over
    ``duration``, sampled every 1 ms), ``rdac_1khz`` (sampled at 1 kHz),
    ``idc`` (Drake's InverseDynamicsController with matched gains)."""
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


def run(kind, setup, params, nominal, duration, time_step, **options):
    """One timed closed loop of ``kind`` (CONTROLLERS or ``floor``) through
    ``simulate_closed_loop`` (logs every LOG_PERIOD unless ``options`` say
    otherwise)."""
    # Free the previous runs' diagrams now, not inside the timed window.
    gc.collect()
    if kind == "floor":
        return floor_run(setup, params, nominal, duration, time_step)
    controller = make(kind, nominal, params, setup, duration)
    trajectory = options.pop("trajectory", setup.trajectory)
    uncertainty = options.pop("uncertainty", None) or setup.make_uncertainty()
    log = simulate_closed_loop(
        setup.robot.true_url, controller, trajectory,
        duration=duration, uncertainty=uncertainty,
        initial_error=setup.initial_error, time_step=time_step,
        **{"log_period": LOG_PERIOD, **options})
    return Result(log.cpu_time, log.num_steps,
                  log.num_derivative_evaluations,
                  rms_second_half(log, duration), log.log_mode,
                  log.log_cpu_time, log.t.size)


def loop_diagram(setup, controller, extra=None):
    """The continuous closed loop of ``simulate_closed_loop`` without its
    logger and monitor: the true plant, ``controller``, the project's C++
    trajectory source and the set-up's T_u, their torques summed into the
    plant's applied generalized force (plus ``extra``'s output, a system
    reading the plant's state, when given). Returns (diagram, plant)."""
    builder = DiagramBuilder()
    plant, _ = add_plant(builder, setup.robot.true_url, 0.0)
    n = plant.num_velocities()
    builder.AddSystem(controller)
    source = builder.AddSystem(DesiredTrajectorySource(setup.trajectory))
    uncertainty = builder.AddSystem(setup.make_uncertainty())
    adder = builder.AddSystem(Adder(2 if extra is None else 3, n))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(n)))
    state = plant.get_state_output_port()
    builder.Connect(state, controller.GetInputPort("estimated_state"))
    builder.Connect(source.GetOutputPort("desired_state"),
                    controller.GetInputPort("desired_state"))
    builder.Connect(source.GetOutputPort("desired_acceleration"),
                    controller.GetInputPort("desired_acceleration"))
    builder.Connect(state, uncertainty.GetInputPort("state"))
    builder.Connect(controller.GetOutputPort("generalized_force"),
                    adder.get_input_port(0))
    builder.Connect(uncertainty.GetOutputPort("generalized_force"),
                    adder.get_input_port(1))
    if extra is not None:
        builder.AddSystem(extra)
        builder.Connect(state, extra.get_input_port())
        builder.Connect(extra.get_output_port(), adder.get_input_port(2))
    builder.Connect(adder.get_output_port(),
                    plant.get_applied_generalized_force_input_port())
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port())
    return builder.Build(), plant
