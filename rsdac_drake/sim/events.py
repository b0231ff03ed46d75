"""Events mid-run: payload pick-up and drop, sensor dropout, actuator
derating, impacts and controller restarts.

A run with events is simulated in segments between the event times. At
each boundary the simulator stops exactly there (``AdvanceTo``), the
change is made in the context (the true plant's parameters, a held sensor
value, an effort limit, a torque pulse, the controller's state), and the
simulator is re-initialized (without initialization events) so the
integrator never steps across a discontinuity. Up to an event's ``at`` a
run is bit for bit the run without the event logged the same way
(``log_mode="periodic"``, which a run with events always uses); the
default mode's run without events is logged densely and agrees within the
integrator's accuracy (docs/scenarios.md).

- :class:`Payload`: from ``at`` on, ``link`` of the true robot carries a
  solid sphere of ``mass`` kg (radius ``radius``) at ``offset`` (link
  frame); it replaces what that link carried before, and ``mass: 0`` drops
  it. The controller is not told.
- :class:`SensorDropout`: for ``duration`` s the controller's
  ``estimated_state`` holds its last value on ``joints`` (default all), both
  q_i and q̇_i; ``mode: zero`` or ``mode: nan`` send zeros or NaN instead.
  A controller refuses a NaN: the run ends as a reported fault, with its
  logs up to the fault.
- :class:`Derate`: from ``at`` on, the effort limits of ``joints`` (default
  all) are ``factor`` times the rated ones (the scenario's torque limits,
  or the true URDF's effort limits when the scenario has none).
- :class:`Impact`: a torque pulse ``torque`` (N m per joint, one value or
  one per joint) on the true robot's joints for ``duration`` s, like a
  collision; it is part of T_u.
- :class:`Restart`: the controller's state goes back to its initial value,
  as after a reboot: [â, b̂] for RDAC (``set_adaptive_state``), and every
  other state of the controller (an integrator, θ̂) to its default; held
  torques of zero-order holds are kept.

Joints are numbered 1 to n, as in the plots (q_1 ... q_n), in Drake's
joint order of the model (:func:`joint_names`), or named.
"""


import copy
import dataclasses
import math
from typing import List, Union

import numpy as np
from pydrake.multibody.tree import JointIndex, SpatialInertia
from pydrake.systems.analysis import InitializeParams
from pydrake.systems.framework import BasicVector, Diagram, LeafSystem
from pydrake.systems.primitives import ZeroOrderHold

from ..analysis.certificate import certify_run
from ..control.controller import ControllerPorts
from ..analysis.metrics import peak_torque, settling_time, torque_energy


# ---- the events (also the scenario schema: the YAML tags) -------------------
@dataclasses.dataclass
class Payload:
    """From ``at`` (s) on, ``link`` (default: the robot's last link) carries
    a solid sphere of ``mass`` kg and ``radius`` m at ``offset`` (m, link
    frame), replacing what it carried; ``mass: 0`` drops the load."""

    at: float = 0.0
    mass: float = 0.0
    radius: float = 0.05
    offset: List[float] = dataclasses.field(
        default_factory=lambda: [0.0, 0.0, 0.0])
    link: str = ""


@dataclasses.dataclass
class SensorDropout:
    """For ``duration`` s from ``at``, the controller's ``estimated_state``
    holds its last value on ``joints`` (numbers 1..n or joint names;
    empty: all). ``mode``:
    ``hold`` (default), ``zero`` or ``nan``."""

    at: float = 0.0
    duration: float = 0.0
    joints: List[Union[int, str]] = dataclasses.field(default_factory=list)
    mode: str = "hold"


@dataclasses.dataclass
class Derate:
    """From ``at`` on, the effort limits of ``joints`` (numbers 1..n or
    joint names; empty: all) are ``factor`` (0 < factor <= 1) times the rated ones."""

    at: float = 0.0
    factor: float = 1.0
    joints: List[Union[int, str]] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class Impact:
    """A torque pulse ``torque`` (N m; one value for every joint or one per
    joint) on the true robot for ``duration`` s from ``at``."""

    at: float = 0.0
    torque: List[float] = dataclasses.field(default_factory=list)
    duration: float = 0.01


@dataclasses.dataclass
class Restart:
    """At ``at`` the controller's state is reset to its initial value."""

    at: float = 0.0


EVENT_TYPES = (Payload, SensorDropout, Derate, Impact, Restart)
"""The event classes (their names are the scenario tags)."""

DROPOUT_MODES = ("hold", "zero", "nan")


class EventError(ValueError):
    """An event that cannot be used; the message names it."""


def event_label(index: int, event) -> str:
    """``events[i] (!Kind at T s)``, how errors and tables name an event."""
    return f"events[{index}] (!{type(event).__name__} at {event.at:g} s)"


def event_title(event) -> str:
    """A short description of an event, for tables and plots."""
    kind = type(event).__name__
    if isinstance(event, Payload):
        what = (f"{event.mass:g} kg on {event.link or 'last link'}"
                if event.mass > 0 else f"drop ({event.link or 'last link'})")
    elif isinstance(event, SensorDropout):
        what = (f"{event.duration:g} s, {event.mode}, joints "
                f"{_joints_text(event.joints)}")
    elif isinstance(event, Derate):
        what = f"x{event.factor:g}, joints {_joints_text(event.joints)}"
    elif isinstance(event, Impact):
        what = f"{list(event.torque)} N m for {event.duration:g} s"
    else:
        what = "controller state reset"
    return f"{kind} at {event.at:g} s: {what}"


def _joints_text(joints) -> str:
    return "all" if not joints else ",".join(str(j) for j in joints)


def _finite(value) -> bool:
    try:
        return (not isinstance(value, bool)) and math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def joint_names(plant) -> list[str]:
    """The names of ``plant``'s joints, one per velocity, in Drake's joint
    order of the model (the order of q, q̇, the plots' q_1 ... q_n and
    every per-joint list of a scenario); a joint with several velocities
    gives NAME[k]."""
    names = [""] * plant.num_velocities()
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        count = joint.num_velocities()
        for k in range(count):
            names[joint.velocity_start() + k] = (
                joint.name() if count == 1 else f"{joint.name()}[{k}]")
    return names


def select_joint(joint, names, key: str, *, first: int) -> int:
    """The 0-based row of ``joint``: a joint name of ``names``
    (:func:`joint_names`), or a number counted from ``first`` (1 for events
    and plots, 0 for a campaign's list indices). EventError names ``key``,
    the convention and the valid names."""
    n = len(names)
    if isinstance(joint, str) and not joint.isdigit():
        if joint in names:
            return names.index(joint)
        raise EventError(f"{key}: the robot has no joint {joint!r}; its "
                         f"joints: {', '.join(names)} (or a number "
                         f"{first}..{n - 1 + first})")
    number = int(joint)
    if not first <= number <= n - 1 + first:
        raise EventError(
            f"{key}: joint {number} does not exist; the robot has joints "
            f"{first}..{n - 1 + first} (counted from {first}) or by name: "
            f"{', '.join(names)}")
    return number - first


def validate_events(events, duration: float) -> None:
    """Checks what needs no plant: types, times inside the run, values, and
    that no two dropouts overlap on one joint. EventError names the event.
    """
    dropouts = []
    for index, event in enumerate(events):
        if not isinstance(event, EVENT_TYPES):
            raise EventError(
                f"events[{index}] is a {type(event).__name__}; valid events:"
                f" {', '.join('!' + t.__name__ for t in EVENT_TYPES)}")
        label = event_label(index, event) if _finite(event.at) else (
            f"events[{index}] (!{type(event).__name__})")

        def fail(rule):
            raise EventError(f"{label}: {rule}")
        if not (_finite(event.at) and 0.0 < event.at < duration):
            fail(f"'at' must be inside the run, 0 < at < {duration:g} s "
                 f"(the duration); got {event.at!r}")
        if isinstance(event, Payload):
            if not (_finite(event.mass) and event.mass >= 0.0):
                fail(f"mass must be finite and >= 0 kg (0 drops the load); "
                     f"got {event.mass!r}")
            if not (_finite(event.radius) and event.radius > 0.0):
                fail(f"radius must be finite and > 0 m; got {event.radius!r}")
            offset = np.asarray(event.offset, dtype=float)
            if offset.shape != (3,) or not np.all(np.isfinite(offset)):
                fail(f"offset must be 3 finite numbers (x, y, z in m, link "
                     f"frame); got {event.offset!r}")
        if isinstance(event, (SensorDropout, Impact)):
            if not (_finite(event.duration) and event.duration > 0.0):
                fail(f"duration must be finite and > 0 s; got "
                     f"{event.duration!r}")
        if isinstance(event, (SensorDropout, Derate)):
            joints = list(event.joints)
            if any(isinstance(j, bool) or not (
                    (isinstance(j, int) and j >= 1)
                    or (isinstance(j, str) and j)) for j in joints) or len(
                        set(joints)) != len(joints):
                fail(f"joints must be distinct joint numbers 1..n or joint "
                     f"names (empty: all joints); got {joints!r}")
        if isinstance(event, SensorDropout):
            if event.mode not in DROPOUT_MODES:
                fail(f"mode must be one of {', '.join(DROPOUT_MODES)}; got "
                     f"{event.mode!r}")
            for other_index, other in dropouts:
                overlap_in_time = (event.at < other.at + other.duration
                                   and other.at < event.at + event.duration)
                shared = (not event.joints or not other.joints
                          or set(event.joints) & set(other.joints))
                if overlap_in_time and shared:
                    fail(f"overlaps {event_label(other_index, other)} on "
                         f"joint(s) "
                         f"{_joints_text(sorted(set(event.joints) & set(other.joints)) if event.joints and other.joints else (event.joints or other.joints))};"
                         " one joint's sensor drops out once at a time: "
                         "merge them or move one")
            dropouts.append((index, event))
        if isinstance(event, Derate):
            if not (_finite(event.factor) and 0.0 < event.factor <= 1.0):
                fail(f"factor must be in (0, 1] (a fraction of the rated "
                     f"effort limits); got {event.factor!r}")
        if isinstance(event, Impact):
            torque = np.asarray(event.torque, dtype=float).reshape(-1)
            if torque.size == 0 or not np.all(np.isfinite(torque)):
                fail(f"torque must be one finite value (every joint) or one "
                     f"per joint (N m); got {event.torque!r}")


def _default_link(plant, model_instance):
    """The robot's last moving link (skipping a mismatch payload)."""
    bodies = [plant.get_body(i) for i in plant.GetBodyIndices(model_instance)]
    bodies = [b for b in bodies if not plant.IsAnchored(b)
              and b.name() != "mismatch_payload"]
    return bodies[-1]


def _payload_link(plant, model_instance, event, label):
    """The body a :class:`Payload` loads: its ``link``, which must exist
    and move, or the robot's last moving link."""
    if not event.link:
        return _default_link(plant, model_instance)
    if not plant.HasBodyNamed(event.link, model_instance):
        names = [plant.get_body(i).name() for i in
                 plant.GetBodyIndices(model_instance)]
        raise EventError(
            f"{label}: the robot has no link "
            f"{event.link!r}; its links: {', '.join(names)}")
    body = plant.GetBodyByName(event.link, model_instance)
    if plant.IsAnchored(body):
        raise EventError(
            f"{label}: link {event.link!r} is welded to the "
            "world; a payload there changes nothing")
    return body


def _event_rows(event, names, label) -> np.ndarray:
    """The 0-based rows of the joints ``event`` names (numbers from 1 or
    names of ``names``), each once."""
    rows = [select_joint(j, names, f"{label}: joints", first=1)
            for j in event.joints]
    if len(set(rows)) != len(rows):
        raise EventError(
            f"{label}: joints {list(event.joints)} name one joint"
            " twice")
    return np.asarray(rows, dtype=int)


def _payload_inertia(base, event):
    """The spatial inertia (body frame) of a link that carries ``event``'s
    load: its own, ``base``, plus the solid sphere at ``offset``; ``base``
    alone for ``mass: 0``."""
    inertia = copy.copy(base)
    if event.mass > 0.0:
        inertia += SpatialInertia.SolidSphereWithMass(
            event.mass, event.radius).Shift(
                -np.asarray(event.offset, dtype=float))
    return inertia


# ---- systems in the loop ------------------------------------------------------
class SensorHold(LeafSystem):
    """Between the measured state and the controller: passes the state
    through, except on the joints a dropout holds.

    @system
    name: SensorHold
    input_ports:
    - state       (q, q̇; 2n)
    output_ports:
    - held_state  (q, q̇ with held entries; 2n)
    @endsystem

    Numeric parameters: 0 = the mask (1 where held, 2n), 1 = the held values
    (2n). The output is exactly the input where the mask is 0. With
    ``refuse_nan`` a NaN output raises RuntimeError instead (for controllers
    that do not check their input: Drake's C++ systems abort the process on
    a NaN state)."""

    def __init__(self, num_joints: int, refuse_nan: bool = False):
        super().__init__()
        n = int(num_joints)
        self._n = n
        self._refuse_nan = bool(refuse_nan)
        self._input = self.DeclareVectorInputPort("state", BasicVector(2 * n))
        self._mask = self.DeclareNumericParameter(BasicVector(np.zeros(2 * n)))
        self._value = self.DeclareNumericParameter(
            BasicVector(np.zeros(2 * n)))
        self.DeclareVectorOutputPort("held_state", BasicVector(2 * n),
                                     self._calc)

    def _calc(self, context, output):
        x = self._input.Eval(context)
        mask = context.get_numeric_parameter(self._mask).value()
        if not mask.any():
            output.SetFromVector(x)
            return
        value = context.get_numeric_parameter(self._value).value()
        held = np.where(mask > 0.5, value, x)
        if self._refuse_nan and not math.isfinite(held.sum()):
            raise RuntimeError(
                f"SensorHold: the controller's estimated_state would be "
                f"{held} at t = {context.get_time():.6g} s (a NaN sensor "
                "dropout); refused before it reaches a controller that does "
                "not check its input")
        output.SetFromVector(held)

    def hold(self, context, joints, mode: str) -> None:
        """Holds ``joints`` (0-based) from now: their last input value, or
        zeros or NaN."""
        n = self._n
        rows = np.concatenate([joints, np.asarray(joints) + n])
        x = self._input.Eval(context)
        mask = context.get_mutable_numeric_parameter(self._mask)
        value = context.get_mutable_numeric_parameter(self._value)
        held = value.CopyToVector()
        held[rows] = {"hold": x[rows], "zero": 0.0, "nan": np.nan}[mode]
        value.SetFromVector(held)
        m = mask.CopyToVector()
        m[rows] = 1.0
        mask.SetFromVector(m)

    def release(self, context, joints) -> None:
        rows = np.concatenate([joints, np.asarray(joints) + self._n])
        mask = context.get_mutable_numeric_parameter(self._mask)
        m = mask.CopyToVector()
        m[rows] = 0.0
        mask.SetFromVector(m)


class EventTorque(LeafSystem):
    """Between the controller's torque and the plant: refuses a non-finite
    torque, clips it at the (derated) effort limits and adds the impact
    pulses.

    @system
    name: EventTorque
    input_ports:
    - generalized_force  (T; n)
    output_ports:
    - generalized_force  (clip(T, ±T̄_derated) + τ_impact; n)
    - impact             (τ_impact; n)
    @endsystem

    Numeric parameters: 0 = the effort limits now (n, +inf: none), 1 = the
    impact torque now (n). With no limit and no impact the output is exactly
    the input."""

    def __init__(self, num_joints: int):
        super().__init__()
        n = int(num_joints)
        self._input = self.DeclareVectorInputPort("generalized_force",
                                                  BasicVector(n))
        self._limits = self.DeclareNumericParameter(
            BasicVector(np.full(n, np.inf)))
        self._impact = self.DeclareNumericParameter(BasicVector(np.zeros(n)))
        self.DeclareVectorOutputPort("generalized_force", BasicVector(n),
                                     self._calc)
        self.DeclareVectorOutputPort(
            "impact", BasicVector(n),
            lambda context, output: output.SetFromVector(
                context.get_numeric_parameter(self._impact).value()),
            prerequisites_of_calc={self.all_parameters_ticket()})

    def _calc(self, context, output):
        tau = self._input.Eval(context)
        if not math.isfinite(tau.sum()):
            raise RuntimeError(
                f"EventTorque: the controller's torque {tau} is not finite "
                "at t = {:.6g} s; it is refused (a NaN never becomes a "
                "torque)".format(context.get_time()))
        limits = context.get_numeric_parameter(self._limits).value()
        impact = context.get_numeric_parameter(self._impact).value()
        if np.all(np.isinf(limits)):
            out = tau
        else:
            out = np.clip(tau, -limits, limits)
        if impact.any():
            out = out + impact
        output.SetFromVector(out)

    def set_limits(self, context, limits) -> None:
        context.get_mutable_numeric_parameter(self._limits).SetFromVector(
            limits)

    def set_impact(self, context, torque) -> None:
        context.get_mutable_numeric_parameter(self._impact).SetFromVector(
            torque)


# ---- controller restart --------------------------------------------------------
def reset_controller(controller, root_context) -> None:
    """Resets ``controller``'s state in ``root_context`` to its initial
    value: [â, b̂] = (â(0), b̂(0)) through ``set_adaptive_state`` for RDAC,
    the default continuous and discrete state for any other leaf system;
    zero-order holds keep their held torque."""
    context = controller.GetMyMutableContextFromRoot(root_context)
    if hasattr(controller, "set_adaptive_state") and hasattr(controller,
                                                             "params"):
        params = controller.params
        controller.set_adaptive_state(context, params.a_hat_initial,
                                      params.b_hat_initial)
        return
    if isinstance(controller, Diagram):
        for system in controller.GetSystems():
            reset_controller(system, root_context)
        return
    if isinstance(controller, ZeroOrderHold):
        return
    if context.num_continuous_states() + context.num_discrete_state_groups():
        fresh = controller.CreateDefaultContext()
        if context.num_continuous_states():
            context.get_mutable_continuous_state_vector().SetFromVector(
                fresh.get_continuous_state_vector().CopyToVector())
        for group in range(context.num_discrete_state_groups()):
            context.get_mutable_discrete_state(group).SetFromVector(
                fresh.get_discrete_state(group).value())


# ---- the schedule ---------------------------------------------------------------
class EventSchedule:
    """The events of one run, checked, and the machinery that applies them.

    ``simulate_closed_loop(events=...)`` builds one: it calls
    :meth:`check_plant`, :meth:`add_sensor_path`, :meth:`add_torque_path`
    while building the diagram and :meth:`advance` instead of one
    ``AdvanceTo``."""

    def __init__(self, events, duration: float):
        self.events = list(events)
        validate_events(self.events, duration)
        self.numbered_events = list(self.events)  # Derate joints as numbers
        self.duration = float(duration)
        self._hold = None
        self._torque = None
        self._plant = None
        self._n = None
        # Steps and derivative evaluations of the segments before the last.
        self.steps_before = self.evaluations_before = 0

    # -- checks against the robot
    def check_plant(self, plant, model_instance) -> None:
        """Checks links, joint numbers and torque sizes against the true
        plant (EventError names the event)."""
        n = plant.num_velocities()
        self._n = n
        self._plant = plant
        self._links = {}
        self._rows = {}
        names = joint_names(plant)
        for index, event in enumerate(self.events):
            label = event_label(index, event)
            if isinstance(event, Payload):
                self._links[index] = _payload_link(plant, model_instance,
                                                   event, label)
            if getattr(event, "joints", None):
                self._rows[index] = _event_rows(event, names, label)
                if isinstance(event, Derate):
                    # Numbered from 1, as derate_factors and the log read
                    # them (a joint may be named in the scenario).
                    self.numbered_events[index] = dataclasses.replace(
                        event, joints=[int(r) + 1 for r in self._rows[index]])
            if isinstance(event, Impact):
                torque = np.asarray(event.torque, dtype=float).reshape(-1)
                if torque.size not in (1, n):
                    raise EventError(
                        f"{label}: torque needs 1 or {n} values (N m); got "
                        f"{list(event.torque)}")
        self._check_dropouts_apart()

    def _check_dropouts_apart(self) -> None:
        """No two dropouts overlap on one joint named two ways (a number
        and a name), which :func:`validate_events` cannot see."""
        n = self._n
        dropouts = [(i, e) for i, e in enumerate(self.events)
                    if isinstance(e, SensorDropout)]
        for k, (i, event) in enumerate(dropouts):
            for j, other in dropouts[:k]:
                shared = set(self._rows.get(i, range(n))) & set(
                    self._rows.get(j, range(n)))
                if shared and event.at < other.at + other.duration and (
                        other.at < event.at + event.duration):
                    raise EventError(
                        f"{event_label(i, event)}: overlaps "
                        f"{event_label(j, other)} on joint(s) "
                        f"{_joints_text(sorted(r + 1 for r in shared))}; "
                        "one joint's sensor drops out once at a time")

    def _joints(self, event) -> np.ndarray:
        """The 0-based rows of ``event``'s joints (all when it names none)."""
        index = next(i for i, e in enumerate(self.events) if e is event)
        return self._rows.get(index, np.arange(self._n))

    @property
    def has_dropouts(self) -> bool:
        return any(isinstance(e, SensorDropout) for e in self.events)

    # -- wiring
    def add_sensor_path(self, builder, measured_port, controller):
        """Inserts a :class:`SensorHold` after ``measured_port`` when there
        are dropouts; returns the port the controller should read. A NaN
        reaches only a controller that refuses it itself (this package's
        leaf systems); for others the hold refuses it."""
        if not self.has_dropouts:
            return measured_port
        checks = (isinstance(controller, LeafSystem)
                  and isinstance(controller, ControllerPorts))
        self._hold = builder.AddSystem(SensorHold(self._n,
                                                  refuse_nan=not checks))
        self._hold.set_name("event_sensor_hold")
        builder.Connect(measured_port, self._hold.get_input_port())
        return self._hold.GetOutputPort("held_state")

    def add_torque_path(self, builder, torque_port, rated_limits):
        """Inserts an :class:`EventTorque` after ``torque_port``; returns
        (the port for the plant, the impact port to log). ``rated_limits``
        are the limits a Derate scales."""
        self._torque = builder.AddSystem(EventTorque(self._n))
        self._torque.set_name("event_torque")
        self._rated = np.asarray(rated_limits, dtype=float)
        for index, event in enumerate(self.events):
            if isinstance(event, Derate):
                unlimited = [j + 1 for j in self._joints(event)
                             if not np.isfinite(self._rated[j])]
                if unlimited:
                    raise EventError(
                        f"{event_label(index, event)}: joint(s) "
                        f"{_joints_text(unlimited)} have no effort limit to "
                        "derate (the URDF gives none); set one or name other"
                        " joints")
        builder.Connect(torque_port, self._torque.get_input_port())
        return (self._torque.GetOutputPort("generalized_force"),
                self._torque.GetOutputPort("impact"))

    # -- running
    def boundaries(self) -> list[float]:
        """The segment boundaries inside the run: every ``at`` and the end
        of every dropout and impact (those ending after the run are
        dropped), sorted."""
        times = set()
        for event in self.events:
            times.add(float(event.at))
            if isinstance(event, (SensorDropout, Impact)):
                end = float(event.at) + float(event.duration)
                if end < self.duration:
                    times.add(end)
        return sorted(times)

    def nan_dropout_active(self, t: float) -> bool:
        return any(isinstance(e, SensorDropout) and e.mode == "nan"
                   and e.at <= t for e in self.events)

    def advance(self, simulator, plant, controller, duration: float) -> None:
        """Advances ``simulator`` (already initialized) to ``duration``,
        applying the events at their boundaries."""
        root = simulator.get_mutable_context()
        plant_context = plant.GetMyMutableContextFromRoot(root)
        base = {body.index(): body.CalcSpatialInertiaInBodyFrame(
            plant_context) for body in self._links.values()}
        hold_context = (None if self._hold is None else
                        self._hold.GetMyMutableContextFromRoot(root))
        impacts = {}
        self.steps_before = self.evaluations_before = 0
        for tb in self.boundaries():
            simulator.AdvanceTo(tb)
            # Ends first: a dropout or pulse ending at tb is over from tb.
            self._end_events(tb, hold_context, impacts)
            self._start_events(tb, root, plant_context, base, hold_context,
                               controller, impacts)
            self._set_torque_path(tb, root, controller, impacts)
            self._reinitialize(simulator)
        simulator.AdvanceTo(duration)

    def _end_events(self, tb: float, hold_context, impacts: dict) -> None:
        """Releases the dropouts and drops the pulses that end at ``tb``."""
        for index, event in enumerate(self.events):
            if (isinstance(event, (SensorDropout, Impact))
                    and float(event.at) + float(event.duration) == tb):
                if isinstance(event, SensorDropout):
                    self._hold.release(hold_context, self._joints(event))
                else:
                    impacts.pop(index, None)

    def _start_events(self, tb: float, root, plant_context, base: dict,
                      hold_context, controller, impacts: dict) -> None:
        """Makes the change of every event at ``tb``: a payload on its link
        (on the link's own inertia ``base``), a dropout's hold, an impact's
        pulse into ``impacts``, a restart (a derate is
        :meth:`_set_torque_path`'s)."""
        for index, event in enumerate(self.events):
            if event.at != tb:
                continue
            if isinstance(event, Payload):
                body = self._links[index]
                body.SetSpatialInertiaInBodyFrame(
                    plant_context, _payload_inertia(base[body.index()], event))
            elif isinstance(event, SensorDropout):
                self._hold.hold(hold_context, self._joints(event),
                                event.mode)
            elif isinstance(event, Derate):
                pass  # derate_factors in _set_torque_path
            elif isinstance(event, Impact):
                impacts[index] = np.broadcast_to(
                    np.asarray(event.torque, dtype=float).reshape(-1),
                    (self._n,))
            else:
                reset_controller(controller, root)

    def _set_torque_path(self, tb: float, root, controller,
                         impacts: dict) -> None:
        """The effort limits and the pulse in force from ``tb``, in the
        :class:`EventTorque` and in RDAC's anti-windup."""
        torque_context = self._torque.GetMyMutableContextFromRoot(root)
        # A derated joint is limited at factor x rated; the others keep
        # what they had (the scenario's TorqueLimiter, if any).
        factors = derate_factors(self.numbered_events, tb, self._n)
        derated = np.where(factors < 1.0, self._rated * factors, np.inf)
        self._torque.set_limits(torque_context, derated)
        if hasattr(controller, "apply_effort_limits"):
            # RDAC's anti-windup follows the limit in force.
            controller.apply_effort_limits(
                controller.GetMyMutableContextFromRoot(root), derated)
        self._torque.set_impact(
            torque_context,
            sum(impacts.values()) if impacts else np.zeros(self._n))

    def _reinitialize(self, simulator) -> None:
        """Re-initializes at the discontinuity: the integrator restarts from
        the new context; initialization events do not run again.
        (Initialize resets the statistics: the counts are kept.)"""
        self.steps_before += simulator.get_num_steps_taken()
        self.evaluations_before += (
            simulator.get_integrator().get_num_derivative_evaluations())
        simulator.Initialize(InitializeParams(
            suppress_initialization_events=True))


# ---- per-event metrics ----------------------------------------------------------
def derate_factors(events, t: float, num_joints: int) -> np.ndarray:
    """The factor each joint's effort limit is derated by at time ``t``
    (n,): 1 for a joint no :class:`Derate` with ``at <= t`` names, else the
    factor of the latest such (at the same ``at``, the later in the list).
    The run applies exactly these (:meth:`EventSchedule.advance`)."""
    factors = np.ones(int(num_joints))
    for event in sorted((e for e in events if isinstance(e, Derate)),
                        key=lambda e: e.at):
        if event.at > t:
            break
        joints = (np.arange(factors.size) if not event.joints
                  else np.asarray(event.joints, dtype=int) - 1)
        factors[joints] = event.factor
    return factors


def limits_in_force(events, times, rated_limits) -> np.ndarray:
    """The effort limit in force at each of ``times`` (K, n): the rated
    limits (n,) times :func:`derate_factors` there. At an event time the
    limit is the one after the change (as the log's sample there is)."""
    rated = np.asarray(rated_limits, dtype=float).reshape(-1)
    times = np.asarray(times, dtype=float).reshape(-1)
    if not any(isinstance(e, Derate) for e in events or ()):
        return np.broadcast_to(rated, (times.size, rated.size)).copy()
    return np.array([rated * derate_factors(events, float(t), rated.size)
                     for t in times]).reshape(times.size, rated.size)


def event_windows(events, t_end: float) -> list:
    """(index, event, t0, t1) per event, in time order: its recovery window
    runs from its ``at`` to the next later event's ``at`` (or ``t_end``)."""
    order = sorted(range(len(events)), key=lambda i: events[i].at)
    starts = sorted({float(e.at) for e in events})
    windows = []
    for index in order:
        t0 = float(events[index].at)
        later = [s for s in starts if s > t0]
        windows.append((index, events[index], t0,
                        later[0] if later else float(t_end)))
    return windows


def event_metrics(log, ball_radius: float) -> list[dict]:
    """Per event of ``log.events`` (docs/metrics.md, Events), over its
    recovery window [at, next event) of the logged samples:

    - ``peak_error``: max ‖e‖;
    - ``time_to_ball``: the time after ``at`` from which ‖e‖ ≤
      ``ball_radius`` at every sample to the window's end (0 if it never
      left), or "never" if the window's last sample is outside (a return
      late in the window counts: no minimum stay);
    - ``torque_energy``: ∫‖T‖² dt; ``peak_torque``: max |T_i| (for a
      sampled controller, of its holds: exact, :func:`_window_of_holds`);
    - ``peak_phi_hat``: max (φ̂_r + φ̂_u) for RDAC runs, else None.

    A window the run did not reach (a fault before it) has None values.
    """
    t = np.asarray(log.t, dtype=float)
    e_norm = np.linalg.norm(log.e, axis=1) if t.size else np.zeros(0)
    phi = log.diagnostics.get("bound_estimates")
    holds = None
    if getattr(log, "torque_samples", None) is not None:
        holds = log.torque_samples()
        holds = None if holds.hold_end is None else holds
    out = []
    windows = event_windows(log.events, float(t[-1]) if t.size else 0.0)
    for position, (index, event, t0, t1) in enumerate(windows):
        last = position == len(windows) - 1 or t1 >= t[-1]
        inside = (t >= t0) & ((t <= t1) if last else (t < t1))
        row = {"event": index, "kind": type(event).__name__,
               "title": event_title(event), "at": t0, "window_end": t1,
               "peak_error": None, "time_to_ball": None,
               "torque_energy": None, "peak_torque": None,
               "peak_phi_hat": None}
        if np.count_nonzero(inside) >= 2:
            tw, tau = t[inside], log.tau[inside]
            row["peak_error"] = float(e_norm[inside].max())
            settle = settling_time(tw, log.e[inside], ball_radius,
                                   min_stay=0.0)
            row["time_to_ball"] = ("never" if settle is None
                                   else float(settle - t0) if settle > t0
                                   else 0.0)
            if holds is None:
                row["torque_energy"] = torque_energy(tw, tau)
                row["peak_torque"] = peak_torque(tau)
            else:
                row["torque_energy"], row["peak_torque"] = _window_of_holds(
                    holds, t0, min(t1, float(t[-1])) if last else t1)
            if phi is not None:
                row["peak_phi_hat"] = float(phi[inside].sum(axis=1).max())
        out.append(row)
    return out


def _window_of_holds(holds, t0: float, t1: float):
    """(∫‖T‖² dt, max |T_i|) over [t0, t1] of a sampled controller's holds
    (a :class:`~rsdac_drake.analysis.metrics.TorqueSamples` with ``hold_end``): each
    hold weighted by the part of it inside the window."""
    starts = np.asarray(holds.t, dtype=float)
    ends = np.append(starts[1:], holds.hold_end)
    weights = np.clip(ends, t0, t1) - np.clip(starts, t0, t1)
    tau = np.asarray(holds.tau, dtype=float)
    inside = weights > 0.0
    if not np.any(inside):
        return None, None
    return (float(np.sum(np.sum(tau ** 2, axis=1) * weights)),
            peak_torque(tau[inside]))


# ---- certificates per segment -----------------------------------------------------
def apply_payloads(events, plant, context, until: float,
                   model_instance=None) -> None:
    """Applies every :class:`Payload` with ``at <= until`` to ``context`` of
    ``plant`` (a standalone true plant, e.g. from ``load_true_plant``), as
    the run did: what the true robot was from ``until`` on."""
    if model_instance is None:
        from pydrake.multibody.tree import ModelInstanceIndex
        model_instance = ModelInstanceIndex(plant.num_model_instances() - 1)
    base = {}
    for event in sorted((e for e in events if isinstance(e, Payload)),
                        key=lambda e: e.at):
        if event.at > until:
            break
        body = (plant.GetBodyByName(event.link, model_instance) if event.link
                else _default_link(plant, model_instance))
        if body.index() not in base:
            base[body.index()] = body.CalcSpatialInertiaInBodyFrame(context)
        body.SetSpatialInertiaInBodyFrame(
            context, _payload_inertia(base[body.index()], event))


def segment_boundaries(events, t_end: float) -> list[float]:
    """0, every event boundary inside (0, t_end), t_end."""
    times = {0.0, float(t_end)}
    for event in events:
        for tb in (event.at, event.at + getattr(event, "duration", 0.0)):
            if 0.0 < tb < t_end:
                times.add(float(tb))
    return sorted(times)


def certify_segments(log, true_plant, nominal_plant, params, *,
                     true_context=None) -> list[dict]:
    """Theorem 1 assumes fixed parameters: each segment between events is
    certified on its own with :func:`~rsdac_drake.analysis.certificate.certify_run`,
    on the true plant as it was in that segment (payloads applied) and with
    what the plant got instead of T (impact pulses, derated or saturated
    torque) counted in T_u. A segment during a sensor dropout is
    skipped (the controller did not see the state the theorem is about), as
    is one with fewer than 3 samples.

    Returns one dict per segment: ``t0``, ``t1``, ``certificate`` (a
    RunCertificate or None) and ``skipped`` (the reason, or "")."""
    t = np.asarray(log.t, dtype=float)
    if t.size == 0:
        return []
    base_context = (true_context if true_context is not None
                    else true_plant.CreateDefaultContext())
    applied = log.diagnostics.get("applied_torque")
    out = []
    bounds = segment_boundaries(log.events, float(t[-1]))
    for t0, t1 in zip(bounds[:-1], bounds[1:]):
        entry = {"t0": t0, "t1": t1, "certificate": None, "skipped": ""}
        out.append(entry)
        dropping = [e for e in log.events if isinstance(e, SensorDropout)
                    and e.at <= t0 < e.at + e.duration]
        if dropping:
            entry["skipped"] = "sensor dropout (the controller saw held values)"
            continue
        # The sample at a boundary is the one after the change (the log keeps
        # the later of the two): it starts the next segment.
        rows = (t >= t0) & ((t < t1) if t1 < t[-1] else (t <= t1))
        if np.count_nonzero(rows) < 3:
            entry["skipped"] = "fewer than 3 logged samples"
            continue
        part = copy.copy(log)
        for key in ("t", "q", "v", "q_d", "v_d", "a_d", "tau", "tau_u"):
            setattr(part, key, getattr(log, key)[rows])
        part.diagnostics = {k: v[rows] for k, v in log.diagnostics.items()}
        if applied is not None:
            # The plant got the applied torque (clipped, plus the pulses), not
            # T: the difference is a disturbance, T_u' = T_u + T - applied.
            part.tau_u = part.tau_u + part.tau - applied[rows]
        context = base_context.Clone()
        apply_payloads(log.events, true_plant, context, t0)
        entry["certificate"] = certify_run(part, true_plant, nominal_plant,
                                           params, true_context=context)
    return out
