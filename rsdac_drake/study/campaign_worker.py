"""What a campaign worker does with one task: one (draw, controller) run.

A task is plain data (a dict: the base scenario as YAML text, the draw's
sampled values by dimension name, the controller's label, the limits), so it
pickles and travels to any Dask worker; the Drake systems are built here, in
the worker process. :func:`run_task` returns one row of the campaign's table
(a dict of numbers and strings) and never raises: a run that raises, diverges
or passes the time limit (:func:`time_limit_reason`) is a row with its
status and reason.

Diagram reuse. A draw's values split in two:

- *context values*, which a Drake context carries: the true robot's link
  masses, rotational inertias and centres of mass (``robot.mismatch.
  mass_scale``, ``com_offset``, their per-link forms, ``payload_mass``) and the
  initial error. They are set on a fresh context of a diagram built once, as
  :meth:`~rsdac_drake.sim.robots.Mismatch.apply` does;
- *structural values*, everything else (gains, which are baked into the
  controller; friction and disturbance amplitudes, which
  :class:`~rsdac_drake.sim.uncertainty.UnstructuredUncertainty` takes at
  construction; a sample period; the joint damping, a default the
  certificate reads). A change of one of them builds a new diagram.

Each worker keeps the last few diagrams (:data:`CACHE_SIZE`) keyed by the
scenario, the controller and the structural values, so draws that differ only
in context values share one diagram. A draw's result does not depend on
whether its diagram was new or reused: every run starts from a new default
context and a new simulator.
"""

from __future__ import annotations

import collections
import copy
import hashlib
import math
import os
import time
import traceback

import numpy as np
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.tree import ModelInstanceIndex, SpatialInertia, \
    UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (Adder, ConstantVectorSource,
                                       LogVectorOutput)

from ..analysis.certificate import certify_run
from ..sim.closed_loop import (ClosedLoopLog, hold_period_of, hold_samples,
                               logged_ports, step_counting_monitor,
                               uncertainty_in_loop, with_final_sample)
from ..sim.integrator_choice import (apply_simulator_config, inertia_ratio,
                               is_auto, predicted_rate, with_step_limit)
from ..sim.logs import make_logs
from ..analysis.metrics import METRIC_KEYS
from .post_run import score_run
from ..sim.robots import Mismatch, add_plant, load_plant, load_true_plant
from .scenarios import (Scenario, _per_joint, make_scenario_controller,
                        make_trajectory, make_uncertainty, model_location,
                        model_packages)
from ..sim.trajectories import DesiredTrajectorySource
from ..sim.uncertainty import SensorNoise, TorqueLimiter, effort_limits_of

CACHE_SIZE = 4
"""Diagrams a worker keeps (least recently used goes first)."""

PAYLOAD_PLACEHOLDER = 1.0
"""kg: the payload a reused diagram is built with when the payload mass is a
context value; each run sets the draw's own mass (0 included) on its
context."""

_MISMATCH = "robot.mismatch."
CONTEXT_FIELDS = ("mass_scale", "com_offset", "payload_mass")
"""Mismatch fields a context carries (with their per-link forms)."""


# ---- dimension names ---------------------------------------------------------
def parse_path(name: str) -> list:
    """``a.b[2].c[x]`` -> ["a", "b", 2, "c", "x"] (an index is an int when
    it is all digits)."""
    tokens = []
    for part in name.split("."):
        head, _, rest = part.partition("[")
        if not head:
            raise ValueError(f"'{name}': empty name before '.' or '['")
        tokens.append(head)
        while rest:
            inner, sep, rest = rest.partition("]")
            if not sep or not inner:
                raise ValueError(f"'{name}': unbalanced or empty [ ]")
            tokens.append(int(inner) if inner.isdigit() else inner)
            if rest:
                if not rest.startswith("["):
                    raise ValueError(f"'{name}': expected '[' or '.' after "
                                     f"']'")
                rest = rest[1:]
    return tokens


def is_context_dimension(name: str) -> bool:
    """True for the dimensions a context carries (see the module doc)."""
    if name == "initial_error" or name.startswith("initial_error["):
        return True
    if name.startswith(_MISMATCH):
        field = parse_path(name)[2]
        return field in CONTEXT_FIELDS
    return False


def set_value(scenario: Scenario, name: str, value) -> None:
    """Sets the scenario field ``name`` (a dimension name) to ``value``.

    A bare per-joint list (``uncertainty.friction.viscous``) gets one value
    for every joint; ``[k]`` sets element k of a list (padding a one-value
    list to ``size`` first is the caller's job, see
    :func:`rsdac_drake.study.campaign.check_dimension`); ``controllers[label]``
    picks a controller by label. Raises ValueError/KeyError/IndexError when
    the path does not exist.
    """
    tokens = parse_path(name)
    target = scenario
    for i, token in enumerate(tokens[:-1]):
        target = _step(target, token, tokens[i + 1])
    last = tokens[-1]
    if isinstance(last, int):
        target[last] = value
        return
    if isinstance(target, list):
        raise KeyError(f"'{name}': '{last}' is not an index")
    current = getattr(target, last)
    if isinstance(current, list):
        setattr(target, last, [value])
    elif isinstance(current, bool):
        setattr(target, last, bool(value))
    elif isinstance(current, int):
        setattr(target, last, int(round(value)))
    else:
        setattr(target, last, float(value))


def _step(target, token, following):
    if isinstance(target, list):
        if isinstance(token, int):
            return target[token]
        for item in target:  # a controller by label
            if getattr(item, "label", None) == token:
                return item
        raise KeyError(f"no item labelled '{token}'")
    if isinstance(token, int):
        raise KeyError(f"[{token}] on a non-list")
    value = getattr(target, token)
    if value is None and token == "mismatch":
        value = Mismatch()
        setattr(target, token, value)
    if value is None and token == "gains" and hasattr(target, "kind"):
        raise KeyError("this controller has no gains of its own (vary "
                       "gains.FIELD, the scenario's gains, instead)")
    return value


# ---- the true robot of a draw -----------------------------------------------
class TrueRobotDraw:
    """The context part of a draw: per-link mass scale and centre-of-mass
    offset, payload mass, initial error (None: the scenario's)."""

    def __init__(self, mismatch: Mismatch | None, values: dict):
        self.base = mismatch
        self.mass_scale = None if mismatch is None else mismatch.mass_scale
        self.com_offset = None if mismatch is None else np.asarray(
            mismatch.com_offset, dtype=float).copy()
        self.payload_mass = None if mismatch is None else \
            mismatch.payload_mass
        self.link_scale = {}
        self.link_com = {}
        self.initial_error = {}
        for name, value in values.items():
            tokens = parse_path(name)
            if tokens[0] == "initial_error":
                self.initial_error[tokens[1] if len(tokens) > 1
                                   else None] = float(value)
                continue
            field = tokens[2]
            if self.base is None:
                self.base = Mismatch()
                self.mass_scale = 1.0
                self.com_offset = np.zeros(3)
                self.payload_mass = 0.0
            rest = tokens[3:]
            if field == "mass_scale":
                if rest:
                    self.link_scale[rest[0]] = float(value)
                else:
                    self.mass_scale = float(value)
            elif field == "payload_mass":
                self.payload_mass = float(value)
            else:  # com_offset[k] or com_offset[link][k]
                if len(rest) == 2:
                    self.link_com.setdefault(rest[0], {})[rest[1]] = float(
                        value)
                else:
                    self.com_offset[rest[0]] = float(value)

    def structural_mismatch(self, payload_varies: bool) -> Mismatch | None:
        """The mismatch a diagram is built with (its payload a placeholder
        when the payload mass is a context value)."""
        if self.base is None:
            return None
        build = copy.deepcopy(self.base)
        if payload_varies:
            build.payload_mass = PAYLOAD_PLACEHOLDER
        return build

    def apply(self, plant, context, model_instance) -> None:
        """Sets the draw's masses, inertias and centres of mass on
        ``context`` (each link from its URDF defaults, as
        :meth:`Mismatch.apply`), and the payload's mass."""
        if self.base is None:
            return
        for index in plant.GetBodyIndices(model_instance):
            body = plant.get_body(index)
            if plant.IsAnchored(body):
                continue
            if body.name() == "mismatch_payload":
                radius = self.base.payload_radius
                body.SetSpatialInertiaInBodyFrame(context, SpatialInertia(
                    self.payload_mass, np.zeros(3),
                    UnitInertia.SolidSphere(radius)))
                continue
            mass = body.default_mass()
            if mass == 0.0:
                continue
            scale = self.link_scale.get(body.name(), self.mass_scale)
            offset = self.com_offset.copy()
            for axis, value in self.link_com.get(body.name(), {}).items():
                offset[axis] = value
            p_com = body.default_com()
            central = body.default_spatial_inertia().Shift(
                p_com).CalcRotationalInertia()
            body.SetSpatialInertiaInBodyFrame(
                context, SpatialInertia.MakeFromCentralInertia(
                    mass * scale, p_com + offset, central * scale))

    def initial_error_of(self, scenario: Scenario, n: int) -> np.ndarray:
        e0 = (np.zeros(n) if not scenario.initial_error else
              _per_joint(scenario.initial_error, n, "initial_error").copy())
        for index, value in self.initial_error.items():
            if index is None:
                e0[:] = value
            else:
                e0[index] = value
        return e0


# ---- one reusable closed loop -------------------------------------------------
class ReusableLoop:
    """The closed loop of :func:`~rsdac_drake.sim.closed_loop.
    simulate_closed_loop` (true plant, controller, desired trajectory, T_u,
    optional sensor noise and torque limits), built once and run on fresh
    contexts."""

    def __init__(self, scenario: Scenario, label: str,
                 mismatch: Mismatch | None, certify: bool):
        config = next(c for c in scenario.controllers if c.label == label)
        self.config = config
        self.scenario = scenario
        self.packages = model_packages(scenario)
        self.nominal = load_plant(model_location(scenario),
                                  packages=self.packages)
        n = self.nominal.num_velocities()
        self.n = n
        self.trajectory = make_trajectory(scenario, n)
        if self.trajectory.num_joints != n:
            raise ValueError(f"the trajectory has "
                             f"{self.trajectory.num_joints} joints, the "
                             f"robot {n}")
        self.params = (config.gains or scenario.gains).to_params()
        q_ref = self.trajectory.eval(0.0)[0]
        self.true_url = model_location(scenario, "true_model")
        # The true robot's effort limits: the metrics' T̄ (as `run` and
        # `compare` report them), and the limiter's and RDAC's anti-windup's
        # (as in run and compare) when torques are limited.
        self.effort_limits = effort_limits_of(load_plant(
            self.true_url, packages=self.packages))
        self.limits = (self.effort_limits if scenario.uncertainty.torque_limits
                       else None)
        controller = make_scenario_controller(
            config, self.nominal, self.params, self.trajectory, q_ref,
            scenario.duration, effort_limits=self.limits)
        self.mismatch = mismatch
        builder = DiagramBuilder()
        plant, _ = add_plant(builder, self.true_url,
                             scenario.robot.time_step, mismatch,
                             self.packages)
        self.plant = plant
        self.model_instance = ModelInstanceIndex(
            plant.num_model_instances() - 1)
        if plant.num_velocities() != n:
            raise ValueError(f"the true model has {plant.num_velocities()} "
                             f"joints, the nominal {n}")
        builder.AddSystem(controller)
        source = builder.AddSystem(DesiredTrajectorySource(self.trajectory))
        self.source = source
        uncertainty = builder.AddSystem(uncertainty_in_loop(
            make_uncertainty(scenario, n), plant, controller))
        adder = builder.AddSystem(Adder(2, n))
        zero = builder.AddSystem(ConstantVectorSource(np.zeros(
            plant.num_actuated_dofs())))
        state = plant.get_state_output_port()
        measured = state
        noise = scenario.uncertainty.sensor_noise
        if noise is not None:
            sensor = builder.AddSystem(SensorNoise(
                n, noise.position_std, noise.velocity_std, noise.period,
                scenario.seed))
            builder.Connect(state, sensor.GetInputPort("state"))
            measured = sensor.GetOutputPort("noisy_state")
        builder.Connect(measured, controller.GetInputPort("estimated_state"))
        builder.Connect(source.GetOutputPort("desired_state"),
                        controller.GetInputPort("desired_state"))
        builder.Connect(source.GetOutputPort("desired_acceleration"),
                        controller.GetInputPort("desired_acceleration"))
        builder.Connect(state, uncertainty.GetInputPort("state"))
        torque = controller.GetOutputPort("generalized_force")
        applied = torque
        if self.limits is not None:
            limiter = builder.AddSystem(TorqueLimiter(self.limits))
            builder.Connect(torque, limiter.GetInputPort("generalized_force"))
            applied = limiter.GetOutputPort("generalized_force")
        builder.Connect(applied, adder.get_input_port(0))
        builder.Connect(uncertainty.GetOutputPort("generalized_force"),
                        adder.get_input_port(1))
        builder.Connect(adder.get_output_port(),
                        plant.get_applied_generalized_force_input_port())
        builder.Connect(zero.get_output_port(),
                        plant.get_actuation_input_port())
        logged = logged_ports(state, source, torque, uncertainty)
        # Theorem 1 is for the continuous law: a sampled RDAC run is "not
        # applicable" without computing anything (as certify_run says).
        self.not_applicable = (certify and config.kind == "rdac"
                               and bool(config.sample_period))
        self.certify = (certify and config.kind == "rdac"
                        and not config.sample_period
                        and controller.HasOutputPort("adaptive_state"))
        if self.certify:
            logged["adaptive_state"] = controller.GetOutputPort(
                "adaptive_state")
            self.true_plant, _ = load_true_plant(self.true_url, mismatch,
                                                 self.packages)
        # The logs of simulate_closed_loop: interpolated from the steps
        # where the diagram allows it (rsdac_drake.sim.logs).
        self.logs = make_logs(builder, logged, scenario.log_period,
                              plant=plant, log_mode=scenario.log_mode)
        self.logged = logged
        # A sampled controller's holds, each once (as simulate_closed_loop).
        self.hold_period = hold_period_of(controller)
        self.hold_logger = (None if self.hold_period is None else
                            LogVectorOutput(torque, builder,
                                            self.hold_period))
        self.torque = torque
        self.diagram = builder.Build()
        self.controller = controller
        self.uncertainty = uncertainty

    def run(self, draw: TrueRobotDraw, time_limit: float) -> dict:
        """Simulates one draw on a fresh context; returns its row fields."""
        scenario, n = self.scenario, self.n
        diagram, plant = self.diagram, self.plant
        context = diagram.CreateDefaultContext()
        simulator = Simulator(diagram, context)
        plant_context = plant.GetMyMutableContextFromRoot(context)
        draw.apply(plant, plant_context, self.model_instance)
        q_d0, v_d0, _ = self.trajectory.eval(0.0)
        e0 = draw.initial_error_of(scenario, n)
        plant.SetPositions(plant_context, q_d0 + e0)
        plant.SetVelocities(plant_context, v_d0)
        # This draw's robot decides the loop's rates (auto).
        auto = is_auto(scenario.simulator)
        integrator = apply_simulator_config(
            scenario.simulator, simulator,
            robust=(predicted_rate(self.controller, self.trajectory,
                                   scenario.duration, plant, plant_context,
                                   self.uncertainty)
                    if auto else math.nan),
            scale=(inertia_ratio(plant, plant_context, self.trajectory,
                                 scenario.duration) if auto else 1.0),
            plant=plant)

        status = {"status": "ok", "reason": ""}
        cap = scenario.error_cap
        source = self.source
        start = time.perf_counter()
        clocks = (start, time.process_time())

        source_port = source.GetOutputPort("desired_state")

        def check(root_context) -> bool:
            """The divergence cap and the time limit
            (:func:`time_limit_reason`), as simulate_closed_loop checks the
            cap (True: stop)."""
            t = root_context.get_time()
            # The state read from the context (cheaper than its port).
            x = plant.GetPositionsAndVelocities(
                plant.GetMyContextFromRoot(root_context))
            x_d = source_port.Eval(source.GetMyContextFromRoot(root_context))
            e_norm = float(np.linalg.norm(x[:n] - x_d[:n]))
            if not (np.all(np.isfinite(x)) and e_norm <= cap):
                status["status"] = "diverged"
                status["reason"] = (
                    f"‖e‖ = {e_norm:.3g} rad exceeded the cap {cap:g} at "
                    f"t = {t:.4g} s" if np.isfinite(e_norm) else
                    f"non-finite state at t = {t:.4g} s")
                return True
            reason = time_limit_reason(clocks, time_limit)
            if reason:
                status["status"] = "timeout"
                status["reason"] = f"{reason} at t = {t:.4g} s"
                return True
            return False

        logs = self.logs
        dense = logs.mode == "dense"

        def check_and_log(root_context) -> bool:
            logs.check(root_context)
            return check(root_context)

        # Checked every MONITOR_STEPS steps, as simulate_closed_loop.
        simulator.set_monitor(step_counting_monitor(
            diagram, check_and_log if dense else check,
            lambda: status["reason"],
            every_step=with_step_limit(simulator, integrator.scheme,
                                       logs.record if dense else None)))
        try:
            simulator.Initialize()
            logs.start(simulator)
            simulator.AdvanceTo(scenario.duration)
            if status["status"] == "ok":
                check(context)  # the steps since the last check
        except RuntimeError as error:
            status["status"] = "diverged"
            status["reason"] = f"simulation stopped: {error}"
        t, logged = logs.finish(simulator)
        if status["status"] == "diverged":
            t, logged = with_final_sample(t, logged, self.logged, context,
                                           plant)
        holds = ((None, None, None) if self.hold_logger is None else
                 hold_samples(self.hold_logger.FindLog(context), self.torque,
                              context))
        if dense and logs.error is not None and status["status"] == "ok":
            status["status"] = "diverged"
            status["reason"] = (f"simulation stopped: {logs.error} (logging "
                                f"t = {logs.error_time:.6g} s)")
        wall = time.perf_counter() - start

        def data(key):
            return logged[key]

        x, x_d = data("state"), data("desired")
        row = {"status": status["status"], "reason": status["reason"],
               "wall_time": wall,
               "steps": int(simulator.get_num_steps_taken()),
               "integrator": integrator.scheme,
               "simulated_time": float(t[-1]) if t.size else 0.0}
        log = ClosedLoopLog(
            name=self.config.label, t=t, q=x[:, :n], v=x[:, n:],
            q_d=x_d[:, :n], v_d=x_d[:, n:], a_d=data("a_d"), tau=data("tau"),
            tau_u=data("tau_u"),
            diagnostics=({"adaptive_state": data("adaptive_state")}
                         if self.certify else {}),
            wall_time=wall, num_steps=row["steps"],
            diverged=status["status"] == "diverged",
            divergence_reason=status["reason"], log_mode=logs.mode,
            integrator=integrator, hold_period=self.hold_period,
            t_holds=holds[0], tau_holds=holds[1], hold_end=holds[2],
            end_time=float(context.get_time()))
        row.update(_metrics(log, scenario, self.effort_limits))
        if row["diverged"] and row["status"] == "ok":
            row["status"] = "diverged"
            row["reason"] = "a metric crossed the divergence cap"
        if self.not_applicable:
            row["certificate_verdict"] = "not applicable"
            row["certificate_holds"] = False
        if self.certify and row["status"] == "ok" and t.size >= 3:
            true_context = self.true_plant.CreateDefaultContext()
            draw.apply(self.true_plant, true_context,
                       ModelInstanceIndex(
                           self.true_plant.num_model_instances() - 1))
            noise = scenario.uncertainty.sensor_noise
            noisy = noise is not None and (noise.position_std > 0.0
                                           or noise.velocity_std > 0.0)
            cert = certify_run(log, self.true_plant, self.nominal,
                               self.params, true_context=true_context,
                               torque_limits=self.limits,
                               sensor_noise=noisy,
                               plant_time_step=scenario.robot.time_step)
            row["certificate_verdict"] = cert.verdict
            row["certificate_holds"] = bool(cert.holds)
            row["certificate_max_ratio"] = float(cert.max_ratio)
            row["certificate_e_ball"] = float(cert.e_ball)
        return row


def _metrics(log, scenario, limits) -> dict:
    """A draw's metric columns: :func:`~rsdac_drake.study.post_run.
    score_run`, as ``run`` and ``compare`` score a run (None, "n/a", is NaN
    in the table)."""
    if log.t.size < 2:
        return {key: float("nan") for key in METRIC_KEYS
                if key != "diverged"} | {"diverged": True}
    values = score_run(log, scenario, limits)
    return {key: (bool(value) if key == "diverged" else
                  float("nan") if value is None else float(value))
            for key, value in values.items()}


# ---- the task ---------------------------------------------------------------
_SCENARIOS: dict = {}
_LOOPS: "collections.OrderedDict" = collections.OrderedDict()
STATS = {"built": 0, "reused": 0, "build_time": 0.0}
"""This process's diagram cache counters (builds, reuses, seconds spent
building)."""


def _scenario(text: str, folder: str) -> Scenario:
    key = hashlib.sha256((folder + "\n" + text).encode()).hexdigest()
    if key not in _SCENARIOS:
        scenario = yaml_load_typed(schema=Scenario, data=text)
        scenario._folder = folder
        _SCENARIOS.clear()
        _SCENARIOS[key] = scenario
    return key, _SCENARIOS[key]


def _loop(task: dict):
    key, base = _scenario(task["scenario"], task["folder"])
    values = task["values"]
    structural = {k: v for k, v in values.items()
                  if not is_context_dimension(k)}
    context = {k: v for k, v in values.items() if is_context_dimension(k)}
    scenario = copy.deepcopy(base)
    scenario._folder = base.folder
    for name, value in sorted(structural.items()):
        set_value(scenario, name, value)
    draw = TrueRobotDraw(scenario.robot.mismatch, context)
    payload_varies = any(k.startswith(_MISMATCH + "payload_mass")
                         for k in task["context_dimensions"])
    mismatch = draw.structural_mismatch(payload_varies)
    cache_key = (key, task["controller"], task["certify"],
                 tuple(sorted(structural.items())),
                 None if mismatch is None else repr(mismatch))
    loop = _LOOPS.get(cache_key)
    if loop is None or not task.get("reuse", True):
        start = time.perf_counter()
        loop = ReusableLoop(scenario, task["controller"], mismatch,
                            task["certify"])
        STATS["built"] += 1
        STATS["build_time"] += time.perf_counter() - start
        _LOOPS[cache_key] = loop
        while len(_LOOPS) > CACHE_SIZE:
            _LOOPS.popitem(last=False)
    else:
        STATS["reused"] += 1
        _LOOPS.move_to_end(cache_key)
    return loop, draw


WALL_BACKSTOP = 10.0
"""A run is also stopped after this many times its ``draw_time_limit`` of
wall time (a worker that is hung or starved gets no CPU)."""


def time_limit_reason(clocks, time_limit: float) -> str:
    """Why a run started at ``clocks`` (``time.perf_counter()``,
    ``time.process_time()``) must stop, or "": its worker's CPU time
    passed ``time_limit`` (s), so the machine's load does not decide which
    runs are stopped, or its wall time passed :data:`WALL_BACKSTOP` times
    ``time_limit``."""
    cpu = time.process_time() - clocks[1]
    if cpu > time_limit:
        return (f"CPU time {cpu:.3g} s passed the draw_time_limit "
                f"{time_limit:g} s")
    wall = time.perf_counter() - clocks[0]
    if wall > WALL_BACKSTOP * time_limit:
        return (f"wall time {wall:.3g} s passed {WALL_BACKSTOP:g} x the "
                f"draw_time_limit {time_limit:g} s (a hung or starved "
                "worker)")
    return ""


def run_task(task: dict) -> dict:
    """Runs one (draw, controller) task; returns its row (never raises).

    ``task`` keys: ``scenario`` (YAML text of the base scenario), ``folder``
    (where its relative paths start), ``draw``, ``values`` ({dimension
    name: value}), ``context_dimensions`` (the campaign's context
    dimensions), ``controller`` (a label), ``certify``, ``time_limit`` (s),
    and optionally ``reuse`` (False: build a new diagram).
    """
    row = {"draw": task["draw"], "controller": task["controller"]}
    row.update(task["values"])
    start, cpu = time.perf_counter(), time.process_time()
    try:
        loop, draw = _loop(task)
        row.update(loop.run(draw, task["time_limit"]))
    except Exception as error:  # a row with the reason; the campaign goes on
        row.update(status="error", reason=f"{type(error).__name__}: {error}",
                   error=traceback.format_exc(limit=3))
    row["task_time"] = time.perf_counter() - start
    row["cpu_time"] = time.process_time() - cpu
    row["worker_pid"] = os.getpid()
    return row
