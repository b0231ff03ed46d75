"""Build one closed-loop diagram, simulate it, and return its logs as arrays.

The diagram (true plant, continuous time by default):

    DesiredTrajectorySource ──desired_state, desired_acceleration──┐
                                                                   ▼
    true plant ──state──► controller (RDAC, IDC, any system with Drake's
        ▲                  controller port names) ──generalized_force──┐
        │                                                              ▼
        └── applied_generalized_force ◄── Adder ◄── -T_u ◄── UnstructuredUncertainty

The plant's ``actuation`` input is held at zero: every torque arrives as a
generalized force, so a controller's output has the meaning of Drake's
InverseDynamicsController ``generalized_force``.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from typing import Callable

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.analysis import Simulator, SimulatorConfig
from pydrake.geometry import MeshcatVisualizer
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus
from pydrake.systems.primitives import (Adder, ConstantVectorSource,
                                        LogVectorOutput, ZeroOrderHold)

from ..baselines.classical import make_idc
from ..control.controller import RobustAdaptiveController
from .events import EventSchedule
from ..control.finite import SIMULATOR_RULES, check_fields, check_numbers
from .integrator_choice import (AUTO, IntegratorChoice, with_step_limit,
                               apply_simulator_config, inertia_ratio,
                               predicted_rate)
from .logs import check_log_mode, evaluate_ports, make_logs
from ..analysis.metrics import TorqueSamples
from ..control.params import RdacParams
from .robots import Mismatch, add_plant, check_same_joints, load_plant
from ..baselines.slotine_li import SlotineLiController, SlotineLiGains
from .trajectories import DesiredTrajectorySource
from .uncertainty import (SensorNoise, TorqueLimiter, UnstructuredUncertainty,
                          effort_limits_of)

CONTROLLERS = ("rdac", "rdac_nominal", "idc", "slotine_li",
               "slotine_li_desired")
"""Controller kinds :func:`make_controller` builds."""

MONITOR_STEPS = 16
"""The divergence cap and the progress callback of
:func:`simulate_closed_loop` are checked every this many simulator steps
and once at the end of the run. The simulator's monitor (a Python call
after every step) only counts between checks (docs/simulation.md, "The
monitor")."""


def step_counting_monitor(diagram, check, reason, every_step=None):
    """A Simulator monitor that calls ``check(root_context)`` every
    :data:`MONITOR_STEPS` steps and ends the run with ``reason()`` when it
    returns True. Counting is all a step pays for, so a run that blows up
    (steps shrinking in a stiff divergence) still stops soon after the
    check first fails. Call ``check`` once more after the run for the steps
    since the last check. ``every_step(root_context)``, if given, is called
    after every step (:class:`~rsdac_drake.sim.logs.DenseLogs` records the
    step's end)."""
    did_nothing = EventStatus.DidNothing()
    steps = [0]

    def monitor(root_context):
        steps[0] += 1
        if steps[0] < MONITOR_STEPS:
            return did_nothing
        steps[0] = 0
        if check(root_context):
            return EventStatus.ReachedTermination(diagram, reason())
        return did_nothing

    if every_step is None:
        return monitor

    def recording_monitor(root_context):
        every_step(root_context)
        return monitor(root_context)
    return recording_monitor

_DIAGNOSTICS = ("sliding_variable", "nominal_torque", "robust_torque",
                "bound_estimates", "adaptive_state", "parameter_estimates")


def uncertainty_in_loop(uncertainty, plant, controller):
    """The T_u block to put in a closed loop of ``plant`` and
    ``controller``: ``uncertainty`` itself, or, when neither has continuous
    state (a discrete plant under a sampled controller), the same
    :class:`UnstructuredUncertainty` without the Coulomb block's constant
    state, which would otherwise be the diagram's only continuous state and
    make the simulator integrate it (3 derivative evaluations per step,
    about 30 µs per sample on the iiwa; docs/performance.md, "Sampled
    controller"). Another system is returned as it is."""
    if (isinstance(uncertainty, UnstructuredUncertainty)
            and plant.num_continuous_states() == 0
            and controller.num_continuous_states() == 0):
        return uncertainty.without_coulomb_state()
    return uncertainty


def logged_ports(state, source, torque, uncertainty) -> dict:
    """The ports every closed loop logs, by log name: the plant's state,
    the desired state and acceleration, the controller's torque and T_u."""
    return {
        "state": state,
        "desired": source.GetOutputPort("desired_state"),
        "a_d": source.GetOutputPort("desired_acceleration"),
        "tau": torque,
        "tau_u": uncertainty.GetOutputPort("uncertainty"),
    }


def default_simulator_config() -> SimulatorConfig:
    """Error-controlled integration at accuracy 1e-4, max step 10 ms, the
    scheme chosen from the loop's stiffness (``auto``: RK3 where the loop
    is not stiff, Radau3 where it is; :mod:`rsdac_drake.sim.integrator_choice`,
    docs/performance.md "Stiff loops").

    docs/simulation.md shows the tracking metrics of the demo set-ups are
    the same to 4 significant digits at accuracy 1e-5, at about half the
    cost."""
    return SimulatorConfig(integration_scheme=AUTO, accuracy=1e-4,
                           max_step_size=0.01)


def make_controller(kind: str, nominal_plant: MultibodyPlant,
                    params: RdacParams, q_ref=None, feedforward=None,
                    sample_period: float | None = None,
                    computation_delay: bool = False,
                    sampling_remedy: bool = True,
                    slotine_li: SlotineLiGains | None = None,
                    effort_limits=None):
    """A controller system by name: ``rdac`` (eqs. 2, 7-9), ``rdac_nominal``
    (T^n only, robust term off), ``idc`` (Drake's
    InverseDynamicsController on the nominal plant, poles matched to
    ``params`` at ``q_ref``, see :mod:`rsdac_drake.baselines.classical`),
    ``slotine_li`` or ``slotine_li_desired`` (:class:`SlotineLiController`,
    plain or desired-compensation, with ``slotine_li`` gains; their μ and
    K_D are always RDAC's μ and k_a).
    ``sample_period``, ``computation_delay`` and ``sampling_remedy`` make the
    RDAC kinds sampled (see :class:`RobustAdaptiveController`); IDC and
    Slotine-Li are always continuous. ``effort_limits`` are RDAC's (its
    anti-windup, :class:`RobustAdaptiveController`). ``feedforward`` is a
    NominalFeedforwardTable for RDAC, a DesiredRegressorTable for
    ``slotine_li_desired``."""
    if kind in ("rdac", "rdac_nominal"):
        return RobustAdaptiveController(
            nominal_plant, params, feedforward=feedforward,
            use_robust_term=(kind == "rdac"), sample_period=sample_period,
            computation_delay=computation_delay,
            sampling_remedy=sampling_remedy, effort_limits=effort_limits)
    if kind == "idc":
        if q_ref is None:
            q_ref = np.zeros(nominal_plant.num_positions())
        return make_idc(nominal_plant, params, q_ref)
    if kind in ("slotine_li", "slotine_li_desired"):
        gains = dataclasses.replace(slotine_li or SlotineLiGains(),
                                    mu=params.mu, k_d=params.k_a)
        return SlotineLiController(
            nominal_plant, gains,
            desired_compensation=(kind == "slotine_li_desired"),
            regressor_table=feedforward)
    raise ValueError(f"unknown controller {kind!r}; valid names: "
                     f"{', '.join(CONTROLLERS)}")


@dataclasses.dataclass
class ClosedLoopLog:
    """Logs of one run, sampled every ``log_period`` (K samples, n joints).

    ``q_d``, ``v_d``, ``a_d`` are the desired trajectory as the controller
    saw it. ``tau`` is the controller's generalized force T, ``tau_u`` the
    output of the T_u block (the true plant's joint damping D q̇, also part
    of the paper's T_u, is not included: see ``certificate.joint_damping``);
    ``diagnostics`` holds RDAC's diagnostic outputs by port name (empty for
    other controllers). A run that stopped between two samples (diverged:
    the error cap, a non-finite state) ends with one more sample at the
    time it stopped, where the state crossed the cap. A sampled
    controller's torque (``hold_period`` h) is also logged once per hold,
    exactly: ``tau_holds[j]`` is applied over [``t_holds[j]``,
    ``t_holds[j+1]``), the last one up to ``hold_end``; ``tau`` at the
    log's times sees one hold in every log period / h. ``wall_time`` and
    ``cpu_time`` (this process's CPU seconds, which another program's load on the machine affects less) are
    measured around the simulation and its logs, not the diagram's
    construction. ``log_mode`` says how the logs were made (``dense``:
    interpolated from the integrator's steps and evaluated at the sample
    times, every 1024 steps and after the run, which took ``log_cpu_time``
    of the ``cpu_time``; ``periodic``: Drake's periodic loggers, whose cost
    is inside the run, ``log_cpu_time`` 0; :mod:`rsdac_drake.sim.logs`).
    ``integrator`` says which integration scheme ran and why
    (:class:`~rsdac_drake.sim.integrator_choice.IntegratorChoice`).
    """

    name: str
    t: np.ndarray          # (K,)
    q: np.ndarray          # (K, n)
    v: np.ndarray          # (K, n)
    q_d: np.ndarray        # (K, n)
    v_d: np.ndarray        # (K, n)
    a_d: np.ndarray        # (K, n)
    tau: np.ndarray        # (K, n)
    tau_u: np.ndarray      # (K, n)
    diagnostics: dict
    wall_time: float
    num_steps: int
    num_derivative_evaluations: int = 0
    diverged: bool = False
    divergence_reason: str = ""
    cpu_time: float = 0.0
    events: list = dataclasses.field(default_factory=list)
    fault: str = ""
    log_mode: str = "periodic"
    log_cpu_time: float = 0.0
    hold_period: float | None = None
    t_holds: np.ndarray | None = None     # (H,) start of each hold
    tau_holds: np.ndarray | None = None   # (H, n) each hold once
    hold_end: float | None = None         # where the last hold ends
    end_time: float | None = None         # the simulated time it ended at
    integrator: IntegratorChoice | None = None

    @property
    def status(self) -> str:
        """How the run ended: ``finished`` (it reached its duration),
        ``diverged`` (stopped at the error cap, a non-finite state or a
        failed integration) or ``faulted`` (stopped by a refused NaN)."""
        if self.fault:
            return "faulted"
        return "diverged" if self.diverged else "finished"

    def torque_samples(self) -> TorqueSamples:
        """The torque the run's torque metrics are computed from: a sampled
        controller's holds, each exactly once (``t_holds``, ``tau_holds``,
        up to ``hold_end``), or else the logged samples (``t``, ``tau``)."""
        if self.tau_holds is not None and self.tau_holds.shape[0]:
            return TorqueSamples(self.t_holds, self.tau_holds, self.hold_end)
        return TorqueSamples(self.t, self.tau)

    @property
    def e(self) -> np.ndarray:
        """e = q - q_d, (K, n)."""
        return self.q - self.q_d

    @property
    def e_dot(self) -> np.ndarray:
        """ė = q̇ - q̇_d, (K, n)."""
        return self.v - self.v_d


def simulate_closed_loop(true_url: str, controller, trajectory, *,
                         duration: float, uncertainty=None,
                         initial_error=None, time_step: float = 0.0,
                         simulator_config: SimulatorConfig | None = None,
                         log_period: float = 2e-3,
                         name: str = "",
                         mismatch: Mismatch | None = None,
                         sensor_noise: SensorNoise | None = None,
                         torque_limits=None,
                         error_cap: float | None = None,
                         progress: Callable[[float], None] | None = None,
                         meshcat=None,
                         record_meshcat: bool = False,
                         events=None,
                         log_mode: str = "auto",
                         packages=()) -> ClosedLoopLog:
    """Simulates ``controller`` on the true plant at ``true_url``.

    Args:
        true_url: the simulated robot's model (e.g.
            ``ROBOTS["two_link"].true_url``).
        controller: a system with input ports ``estimated_state``,
            ``desired_state``, ``desired_acceleration`` and an output port
            ``generalized_force`` (RDAC, Drake's IDC, ...). A system belongs
            to one diagram: build a new one per run.
        trajectory: the desired trajectory (``eval(t) -> (q_d, q̇_d, q̈_d)``).
        duration: simulated seconds.
        uncertainty: an :class:`UnstructuredUncertainty` (T_u) or None.
        initial_error: e(0) = q(0) - q_d(0); ė(0) = 0. Default zero.
        time_step: 0 for a continuous plant, > 0 for a discrete one.
        simulator_config: integrator settings; default
            :func:`default_simulator_config`. ``integration_scheme:
            auto`` chooses the scheme from the loop's stiffness at the
            initial state and, for the continuous RDAC law, at the bounds
            the run can reach (:mod:`rsdac_drake.sim.integrator_choice`); a
            named scheme is used as named.
        log_period: sampling period of the logs (s).
        log_mode: ``auto`` (default): where every state of the diagram is
            continuous and there are no ``events``, the logs are
            interpolated from the integrator's own steps and the logged
            ports evaluated at the sample times after the run, so logging
            does not end a step at every sample; otherwise (a discrete
            plant, a sampled controller, events) Drake's periodic loggers,
            which do. ``dense`` insists on the first (ValueError where the
            diagram does not allow it), ``periodic`` forces the second.
            The values agree within the integrator's accuracy
            (:mod:`rsdac_drake.sim.logs`, docs/simulation.md "The logs").
        mismatch: a :class:`~rsdac_drake.sim.robots.Mismatch` applied to the
            model at ``true_url`` (e.g. a nominal URDF plus a recipe).
        packages: folders of ROS packages the model refers to
            (:func:`~rsdac_drake.sim.robots.add_packages`).
        sensor_noise: a :class:`~rsdac_drake.sim.uncertainty.SensorNoise` between
            the plant's state and the controller's ``estimated_state``.
        torque_limits: per-joint effort limits (N m); the commanded torque
            is clipped to them before it reaches the plant. ``tau`` logs the
            commanded torque, ``diagnostics["saturated"]`` where it clipped.
        error_cap: stop the run, marked diverged, once ‖e‖ exceeds this (rad)
            or the state is not finite. Checked every :data:`MONITOR_STEPS`
            simulator steps and at the end of the run, so a run stops at
            most that many steps after ‖e‖ first exceeds the cap (a run
            that ends above the cap is always marked). A controller that
            raises on a non-finite input, or an integrator that fails, also
            ends the run as diverged. The logs up to that point are
            returned.
        progress: called with the simulated time every
            :data:`MONITOR_STEPS` simulator steps, the last call with the
            final time.
        meshcat: a ``pydrake.geometry.Meshcat`` to draw the true robot in.
        record_meshcat: with ``meshcat``, record the run and publish the
            recording at the end (``meshcat.StaticHtml()`` then saves a
            self-contained replay).
        events: events mid-run (:mod:`rsdac_drake.sim.events`); the run is
            simulated in segments between them. A controller that refuses a
            NaN from a ``mode: nan`` dropout ends the run as a ``fault``
            (logs kept up to it). ``diagnostics["impact"]`` logs the pulses,
            ``diagnostics["applied_torque"]`` the torque after the derated
            limits and the pulses.
    """
    _check_arguments(duration, log_period, log_mode, time_step,
                     simulator_config, error_cap)
    nominal = nominal_plant_of(controller)
    if nominal is not None:  # the same robot, before Drake builds anything
        check_same_joints(nominal, load_plant(true_url, packages=packages),
                          "the controller's nominal plant", true_url)
    schedule = None if not events else EventSchedule(events, duration)
    loop = _build_loop(true_url, controller, trajectory, schedule=schedule,
                       uncertainty=uncertainty, time_step=time_step,
                       mismatch=mismatch, sensor_noise=sensor_noise,
                       torque_limits=torque_limits, meshcat=meshcat,
                       log_period=log_period, log_mode=log_mode,
                       packages=packages)
    simulator = Simulator(loop.diagram)
    _set_initial_state(loop, simulator.get_mutable_context(), trajectory,
                       initial_error, mismatch, true_url)
    integrator = _choose_integrator(
        simulator_config or default_simulator_config(), simulator, loop,
        trajectory, duration)
    status = _RunStatus()
    check = _divergence_check(loop, error_cap, progress, status)
    clock = _run(loop, simulator, duration, check, status, error_cap,
                 monitored=error_cap is not None or progress is not None,
                 scheme=integrator.scheme,
                 record_meshcat=record_meshcat)
    return _harvest(loop, simulator, status, clock, integrator,
                    error_cap=error_cap, name=name, events=events,
                    record_meshcat=record_meshcat)


def _check_arguments(duration, log_period, log_mode, time_step,
                     simulator_config, error_cap) -> None:
    """The checks of :func:`simulate_closed_loop`'s numbers and settings,
    before anything is built."""
    if not (np.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration must be finite and > 0; got {duration!r}")
    if not (np.isfinite(log_period) and log_period > 0.0):
        raise ValueError(f"log_period must be finite and > 0; got "
                         f"{log_period!r}")
    check_log_mode(log_mode)
    check_numbers(time_step, "time_step", ">= 0")
    if simulator_config is not None:
        check_fields(simulator_config, SIMULATOR_RULES, "simulator_config.")
    if error_cap is not None and not (np.isfinite(error_cap)
                                      and error_cap > 0.0):
        raise ValueError(f"error_cap must be finite and > 0, or None; got "
                         f"{error_cap!r}")


@dataclasses.dataclass
class _Loop:
    """A built closed loop: the diagram, the systems and ports the run and
    its logs read, and the logging it carries."""

    diagram: Diagram
    plant: MultibodyPlant
    controller: object
    source: DesiredTrajectorySource
    uncertainty: object
    schedule: EventSchedule | None
    torque: object                 # the controller's generalized_force
    logged: dict                   # log name -> port
    diagnostics: list              # the logged names that are diagnostics
    logs: object                   # DenseLogs or PeriodicLogs
    hold_period: float | None
    hold_logger: object | None     # the torque once per hold, or None
    visualizer: object | None

    @property
    def n(self) -> int:
        return self.plant.num_velocities()


def _build_loop(true_url, controller, trajectory, *, schedule, uncertainty,
                time_step, mismatch, sensor_noise, torque_limits, meshcat,
                log_period, log_mode, packages) -> _Loop:
    """The diagram of the module's drawing, with the optional blocks (sensor
    noise, the events' sensor and torque paths, the torque limiter,
    Meshcat) and the loggers."""
    builder = DiagramBuilder()
    plant, scene_graph = add_plant(builder, true_url, time_step, mismatch,
                                   packages)
    n = plant.num_velocities()
    if schedule is not None:
        schedule.check_plant(
            plant, ModelInstanceIndex(plant.num_model_instances() - 1))
    if trajectory.num_joints != n:
        raise ValueError(f"the trajectory has {trajectory.num_joints} joints,"
                         f" the plant at {true_url} has {n}")
    builder.AddSystem(controller)
    source = builder.AddSystem(DesiredTrajectorySource(trajectory))
    if uncertainty is None:
        uncertainty = UnstructuredUncertainty(n)
    uncertainty = uncertainty_in_loop(uncertainty, plant, controller)
    builder.AddSystem(uncertainty)
    adder = builder.AddSystem(Adder(2, n))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(
        plant.num_actuated_dofs())))

    state = plant.get_state_output_port()
    builder.Connect(_sensor_path(builder, state, sensor_noise, schedule,
                                 controller),
                    controller.GetInputPort("estimated_state"))
    builder.Connect(source.GetOutputPort("desired_state"),
                    controller.GetInputPort("desired_state"))
    builder.Connect(source.GetOutputPort("desired_acceleration"),
                    controller.GetInputPort("desired_acceleration"))
    builder.Connect(state, uncertainty.GetInputPort("state"))
    torque = controller.GetOutputPort("generalized_force")
    applied, extra = _torque_path(builder, torque, plant, torque_limits,
                                  schedule)
    builder.Connect(applied, adder.get_input_port(0))
    builder.Connect(uncertainty.GetOutputPort("generalized_force"),
                    adder.get_input_port(1))
    builder.Connect(adder.get_output_port(),
                    plant.get_applied_generalized_force_input_port())
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port())
    visualizer = (None if meshcat is None else
                  MeshcatVisualizer.AddToBuilder(builder, scene_graph,
                                                 meshcat))

    logged = logged_ports(state, source, torque, uncertainty)
    diagnostics = [port_name for port_name in _DIAGNOSTICS
                   if controller.HasOutputPort(port_name)]
    for port_name in diagnostics:
        logged[port_name] = controller.GetOutputPort(port_name)
    logged.update(extra)
    diagnostics += list(extra)
    logs = make_logs(builder, logged, log_period, plant=plant,
                     log_mode=log_mode,
                     blocker=("events split the run into segments"
                              if schedule is not None else ""))
    hold_period = hold_period_of(controller)
    hold_logger = (None if hold_period is None
                   else LogVectorOutput(torque, builder, hold_period))
    return _Loop(diagram=builder.Build(), plant=plant, controller=controller,
                 source=source, uncertainty=uncertainty, schedule=schedule,
                 torque=torque, logged=logged, diagnostics=diagnostics,
                 logs=logs, hold_period=hold_period, hold_logger=hold_logger,
                 visualizer=visualizer)


def _sensor_path(builder, state, sensor_noise, schedule, controller):
    """What the controller measures of the plant's ``state``: through the
    sensor noise and the events' sensor hold, where there are."""
    measured = state
    if sensor_noise is not None:
        builder.AddSystem(sensor_noise)
        builder.Connect(state, sensor_noise.GetInputPort("state"))
        measured = sensor_noise.GetOutputPort("noisy_state")
    if schedule is not None:
        measured = schedule.add_sensor_path(builder, measured,
                                            controller)
    return measured


def _torque_path(builder, torque, plant, torque_limits, schedule):
    """What the plant gets of the controller's ``torque``: through the
    torque limiter and the events' derated limits and pulses, where there
    are. Returns (that port, the diagnostics they add: log name -> port)."""
    applied = torque
    extra = {}
    if torque_limits is not None:
        limiter = builder.AddSystem(TorqueLimiter(torque_limits))
        builder.Connect(torque, limiter.GetInputPort("generalized_force"))
        applied = limiter.GetOutputPort("generalized_force")
        extra["saturated"] = limiter.GetOutputPort("saturated")
    if schedule is not None:
        applied, impact = schedule.add_torque_path(
            builder, applied, effort_limits_of(plant)
            if torque_limits is None else torque_limits)
        extra["impact"] = impact
        extra["applied_torque"] = applied
    return applied, extra


def _set_initial_state(loop: _Loop, context, trajectory, initial_error,
                       mismatch, true_url) -> None:
    """The true plant's parameters (``mismatch``) and its state at t = 0:
    q(0) = q_d(0) + e(0), q̇(0) = q̇_d(0)."""
    plant, n = loop.plant, loop.n
    plant_context = plant.GetMyMutableContextFromRoot(context)
    if mismatch is not None:
        # The robot is the last model instance add_plant added.
        mismatch.apply(plant, plant_context,
                       ModelInstanceIndex(plant.num_model_instances() - 1))
    q_d0, v_d0, _ = trajectory.eval(0.0)
    e0 = (np.zeros(n) if initial_error is None
          else np.asarray(initial_error, dtype=float))
    if e0.shape != (n,) or not np.all(np.isfinite(e0)):
        raise ValueError(f"initial_error must be {n} finite values (one per "
                         f"joint of {true_url}); got {initial_error!r}")
    q0 = q_d0 + e0
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v_d0)


def _choose_integrator(config: SimulatorConfig, simulator, loop: _Loop,
                       trajectory, duration) -> IntegratorChoice:
    """Applies ``config`` to ``simulator``; ``auto`` picks the scheme from
    the loop's stiffness at its initial state
    (:mod:`rsdac_drake.sim.integrator_choice`)."""
    plant = loop.plant
    plant_context = plant.GetMyMutableContextFromRoot(
        simulator.get_mutable_context())
    auto = config.integration_scheme == AUTO
    return apply_simulator_config(
        config, simulator,
        robust=(predicted_rate(loop.controller, trajectory, duration, plant,
                               plant_context, loop.uncertainty) if auto
                else math.nan),
        scale=(inertia_ratio(plant, plant_context, trajectory, duration)
               if auto else 1.0), plant=plant)


@dataclasses.dataclass
class _RunStatus:
    """How a run is ending: diverged (and why) or faulted."""

    diverged: bool = False
    reason: str = ""
    fault: str = ""


def _divergence_check(loop: _Loop, error_cap, progress,
                      status: _RunStatus) -> Callable:
    """The monitor's work, ``check(root_context)``: progress, then the
    divergence test (True, with ``status`` marked, when the run must
    stop)."""
    plant, n = loop.plant, loop.n
    source_port = loop.source.GetOutputPort("desired_state")
    plant_sub = plant.GetMyContextFromRoot
    source_sub = loop.source.GetMyContextFromRoot
    reported = [None]

    def check(root_context):
        t = root_context.get_time()
        if progress is not None and t != reported[0]:
            reported[0] = t
            progress(t)
        if error_cap is None:
            return False
        # The plant's state read from the context (its state output port
        # costs far more here: measured 300 µs against 9 µs).
        x = plant.GetPositionsAndVelocities(plant_sub(root_context))
        x_d = source_port.Eval(source_sub(root_context))
        e = x[:n] - x_d[:n]
        e_norm = math.sqrt(float(e @ e))
        # A NaN or inf anywhere in x makes the sum non-finite.
        if math.isfinite(float(x.sum())) and e_norm <= error_cap:
            return False
        e_norm = float(np.linalg.norm(e))
        status.diverged = True
        status.reason = (
            f"‖e‖ = {e_norm:.3g} rad exceeded the cap {error_cap:g} at "
            f"t = {t:.4g} s" if np.isfinite(e_norm) else
            f"non-finite state at t = {t:.4g} s")
        return True
    return check


def _run(loop: _Loop, simulator, duration, check, status: _RunStatus,
         error_cap, *, monitored: bool, record_meshcat: bool,
         scheme: str):
    """Sets the monitor (with an implicit ``scheme``, its
    :class:`~rsdac_drake.sim.integrator_choice.NewtonStepLimit` every step),
    then initializes and advances ``simulator`` to ``duration`` (in
    segments between events), marking ``status`` where it stops early.
    Returns the clocks at the start, (wall, CPU)."""
    diagram, logs, schedule = loop.diagram, loop.logs, loop.schedule
    context = simulator.get_mutable_context()

    def check_and_log(root_context):
        logs.check(root_context)
        return check(root_context)

    dense = logs.mode == "dense"
    every_step = with_step_limit(simulator, scheme,
                                 logs.record if dense else None)
    if dense or monitored or every_step is not None:
        simulator.set_monitor(step_counting_monitor(
            diagram, check_and_log if dense else check,
            lambda: status.reason, every_step=every_step))

    if loop.visualizer is not None and record_meshcat:
        loop.visualizer.StartRecording()
    clock = (_time.perf_counter(), _time.process_time())
    try:
        simulator.Initialize()
        logs.start(simulator)
        if schedule is None:
            simulator.AdvanceTo(duration)
        else:
            schedule.advance(simulator, loop.plant, loop.controller,
                             duration)
        if monitored and not status.diverged:
            check(context)  # the steps since the last check
    except RuntimeError as error:
        if schedule is not None and schedule.nan_dropout_active(
                context.get_time()):
            status.fault = (f"fault at t = {context.get_time():.6g} s "
                            f"(a NaN sensor dropout): {error}")
        elif error_cap is None:
            raise
        else:
            status.diverged = True
            status.reason = f"simulation stopped: {error}"
    return clock


def _harvest(loop: _Loop, simulator, status: _RunStatus, clock, integrator,
             *, error_cap, name, events, record_meshcat) -> ClosedLoopLog:
    """The run's logs as a :class:`ClosedLoopLog`: the samples (with the
    state where a diverged run stopped between two), the holds of a sampled
    controller, the clocks read from ``clock`` (the run's start) once the
    logs are in, and the counts."""
    logs, schedule, plant, n = loop.logs, loop.schedule, loop.plant, loop.n
    context = simulator.get_mutable_context()
    t, data = logs.finish(simulator)
    if status.diverged:
        t, data = with_final_sample(t, data, loop.logged, context, plant)
    holds = (None, None, None) if loop.hold_logger is None else hold_samples(
        loop.hold_logger.FindLog(context), loop.torque, context)
    if logs.mode == "dense" and logs.error is not None and not (
            status.diverged or status.fault):
        # A sample's ports raised where a periodic logger's publish would
        # have: the same outcome as that run.
        if error_cap is None:
            raise logs.error
        status.diverged = True
        status.reason = (f"simulation stopped: {logs.error} (logging "
                         f"t = {logs.error_time:.6g} s)")
    wall_time = _time.perf_counter() - clock[0]
    cpu_time = _time.process_time() - clock[1]
    integrator.record_statistics(simulator.get_integrator())
    if loop.visualizer is not None and record_meshcat:
        loop.visualizer.StopRecording()
        loop.visualizer.PublishRecording()

    x, x_d = data["state"], data["desired"]
    return ClosedLoopLog(
        name=name or type(loop.controller).__name__, t=t,
        q=x[:, :n], v=x[:, n:], q_d=x_d[:, :n], v_d=x_d[:, n:],
        a_d=data["a_d"],
        tau=data["tau"], tau_u=data["tau_u"],
        diagnostics={k: data[k] for k in loop.diagnostics},
        wall_time=wall_time, cpu_time=cpu_time,
        num_steps=simulator.get_num_steps_taken() + (
            0 if schedule is None else schedule.steps_before),
        num_derivative_evaluations=(
            simulator.get_integrator().get_num_derivative_evaluations() + (
                0 if schedule is None else schedule.evaluations_before)),
        diverged=status.diverged, divergence_reason=status.reason,
        events=[] if schedule is None else list(schedule.numbered_events),
        fault=status.fault,
        log_mode=logs.mode, log_cpu_time=logs.cpu_time,
        hold_period=loop.hold_period, t_holds=holds[0], tau_holds=holds[1],
        hold_end=holds[2], end_time=float(context.get_time()),
        integrator=integrator)


def nominal_plant_of(controller) -> MultibodyPlant | None:
    """The nominal plant ``controller`` computes with, where it says: its
    ``nominal_plant`` (RDAC, the baselines), Drake's
    InverseDynamicsController's plant for control, or the one such system
    inside a diagram (a sampled baseline); else None."""
    plant = getattr(controller, "nominal_plant", None)
    if plant is None and isinstance(controller, InverseDynamicsController):
        plant = controller.get_multibody_plant_for_control()
    elif plant is None and isinstance(controller, Diagram):
        inside = [p for p in map(nominal_plant_of, controller.GetSystems())
                  if p is not None]
        plant = inside[0] if len(inside) == 1 else None
    return plant if isinstance(plant, MultibodyPlant) else None


def hold_period_of(controller) -> float | None:
    """The period h over which ``controller`` holds its torque: a sampled
    RDAC's ``sample_period``, or the period of the zero-order hold(s)
    inside a diagram (:func:`~rsdac_drake.control.sampling.sample_and_hold`);
    None for a continuous controller."""
    period = getattr(controller, "sample_period", None)
    if isinstance(period, (int, float)) and period > 0.0:
        return float(period)
    if isinstance(controller, Diagram):
        periods = {float(system.period()) for system in controller.GetSystems()
                   if isinstance(system, ZeroOrderHold)}
        if len(periods) == 1:
            return periods.pop()
    return None


def with_final_sample(t, data, logged, root_context, plant):
    """(t, data) of a run that stopped as diverged, ending with the state
    that crossed the cap where the run stopped between two samples (the
    divergence message's time). ``logged``: the ports of ``data``'s keys. A
    non-finite state is not evaluated (Drake may abort on it)."""
    if not (t.size and root_context.get_time() > t[-1] and np.all(
            np.isfinite(plant.GetPositionsAndVelocities(
                plant.GetMyContextFromRoot(root_context))))):
        return t, data
    final = evaluate_ports(logged, root_context)
    if final is None:
        return t, data
    return (np.append(t, root_context.get_time()),
            {key: np.vstack([data[key], final[key]]) for key in data})


def hold_samples(log, torque, root_context):
    """(start times (H,), holds (H, n), end of the last hold) from a logger
    of ``torque`` at the hold period h. The value published at t_k = k h is
    the hold applied over [t_{k-1}, t_k) (a publish sees the discrete state
    before that time's update), so sample k ≥ 1 is hold k - 1; the hold in
    force when the run ended between two publishes is the torque in the
    final context."""
    times = log.sample_times().copy()
    values = log.data().T.copy()
    if times.size:
        # A re-initialization at an event boundary publishes again, after
        # the event's change (a restart may reset a held torque): the first
        # of two samples at one time is the hold that ended there.
        keep = np.insert(np.diff(times) > 0.0, 0, True)
        times, values = times[keep], values[keep]
    if times.size < 1:
        return None, None, None
    starts, holds, end = times[:-1], values[1:], float(times[-1])
    t_end = root_context.get_time()
    if t_end > end:
        final = evaluate_ports({"tau": torque}, root_context)
        if final is not None:
            starts = np.append(starts, end)
            holds = np.vstack([holds, final["tau"]])
            end = t_end
    return starts, holds, end
