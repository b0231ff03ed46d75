"""Experiments described in YAML files, loaded into dataclasses with Drake's
``yaml_load_typed`` and turned into closed loops.

A scenario names the robot (true and nominal models, or a nominal model
plus a :class:`~rsdac_drake.sim.robots.Mismatch` recipe), the desired
trajectory, the unstructured uncertainty T_u, the controllers and their
gains, the duration, the integrator and the seed. docs/scenarios.md lists
every key; the shipped library lives in ``models/scenarios/`` (installed as
``rsdac_drake/models/scenarios``).

Loading is strict: an unknown key, a wrong type or a missing file raises
:class:`ScenarioError` (a ValueError) that names the key or the path and
lists what is valid, before anything runs.
"""


import dataclasses
import functools
import math
import re
import sys
import typing
import warnings
from pathlib import Path
from typing import List, Optional, Union

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.analysis import SimulatorConfig

from ..baselines.classical import (PdGravityController, SlidingModeController,
                        baseline_gains, make_idc)
from ..sim.events import (Derate, EventSchedule, Impact, Payload, Restart,
                     SensorDropout, validate_events)
from ..sim.closed_loop import (ClosedLoopLog, default_simulator_config,
                          make_controller, simulate_closed_loop)
from ..control.feedforward import NominalFeedforwardTable
from ..control.finite import SIMULATOR_RULES, check_fields
from ..control.law import sampling_remedy_mode
from ..sim.logs import LOG_MODES
from ..control.params import RdacParams
from ..sim.robots import (Mismatch, ModelNotFoundError, check_package_folder,
                     check_same_joints, load_plant, load_true_plant,
                     models_path, resolve_model, validate_model)
from ..control.sampling import sample_and_hold
from ..sim.integrator_choice import check_simulator_config, design_note, is_auto
from ..analysis.sampling_check import (PD_RATE_LIMIT, check_sampling,
                             check_stiffness)
from ..baselines.slotine_li import DesiredRegressorTable, SlotineLiGains
from ..sim.trajectories import (MinimumJerkTrajectory, SinusoidalTrajectory,
                           TabulatedTrajectory)
from ..sim.uncertainty import (RandomDisturbance, SensorNoise,
                          SinusoidalDisturbance, StepDisturbance,
                          SumOfDisturbances, UnstructuredUncertainty,
                          effort_limits_of)


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message says why."""


# ---- the schema -------------------------------------------------------------
@dataclasses.dataclass
class RobotConfig:
    """``nominal_model``: the controller's model. ``true_model``: the
    simulated model (default: the nominal one). ``mismatch``: a recipe
    applied to the true model (e.g. nominal + heavier links + payload).
    ``packages``: folders of ROS packages the models refer to
    (``package://NAME/...``), each holding its package.xml, relative to the
    scenario file's folder.
    (YAML reads a bare key ``true`` as a boolean, hence the ``_model``.)"""

    nominal_model: str = (
        "package://rsdac_drake/two_link/two_link_nominal.urdf")
    true_model: str = ""
    mismatch: Optional[Mismatch] = None
    time_step: float = 0.0
    packages: List[str] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class Sinusoids:
    """q_d = q0 + amplitude ⊙ sin(2π frequency t + phase), per joint."""

    q0: List[float] = dataclasses.field(default_factory=list)
    amplitude: List[float] = dataclasses.field(default_factory=list)
    frequency: List[float] = dataclasses.field(default_factory=list)
    phase: List[float] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class MinimumJerk:
    """Rest-to-rest minimum-jerk segments through ``waypoints`` (one list of
    n positions each), segment k lasting ``durations[k]`` s."""

    waypoints: list[list[float]] = dataclasses.field(default_factory=list)
    durations: List[float] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class CsvTable:
    """A table t, q1..qn (``path`` relative to the scenario file), joined by
    a C² cubic spline."""

    path: str = ""


@dataclasses.dataclass
class Friction:
    """Viscous F_v and smooth Coulomb F_c tanh(q̇ / v_c) friction; one value
    for every joint, or one per joint."""

    viscous: List[float] = dataclasses.field(default_factory=lambda: [0.0])
    coulomb: List[float] = dataclasses.field(default_factory=lambda: [0.0])
    coulomb_velocity: float = 0.05


@dataclasses.dataclass
class StepTorque:
    """A disturbance torque that switches on at ``time``."""

    time: float = 0.0
    torque: List[float] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class SinusoidalTorque:
    """offset + amplitude ⊙ sin(2π frequency t + phase)."""

    amplitude: List[float] = dataclasses.field(default_factory=list)
    frequency: List[float] = dataclasses.field(default_factory=list)
    phase: List[float] = dataclasses.field(default_factory=lambda: [0.0])
    offset: List[float] = dataclasses.field(default_factory=lambda: [0.0])


@dataclasses.dataclass
class RandomTorque:
    """Piecewise-constant zero-mean normal torque, a new value every
    ``period`` s (seeded by the scenario's ``seed``)."""

    std: List[float] = dataclasses.field(default_factory=list)
    period: float = 0.05


@dataclasses.dataclass
class Noise:
    """Sensor noise on the controller's ``estimated_state``."""

    position_std: float = 0.0
    velocity_std: float = 0.0
    period: float = 1e-3


@dataclasses.dataclass
class UncertaintyConfig:
    """T_u and the other imperfections of the true robot."""

    friction: Friction = dataclasses.field(default_factory=Friction)
    steps: List[StepTorque] = dataclasses.field(default_factory=list)
    sinusoids: List[SinusoidalTorque] = dataclasses.field(
        default_factory=list)
    random: Optional[RandomTorque] = None
    sensor_noise: Optional[Noise] = None
    torque_limits: bool = False


@dataclasses.dataclass
class Gains:
    """The scalar :class:`~rsdac_drake.control.params.RdacParams` (per-joint gains
    are available from Python). ``b_hat0`` empty means zeros."""

    mu: float = 10.0
    k_a: float = 20.0
    lambda_r: float = 100.0
    lambda_u: float = 100.0
    omega_r: float = 0.005
    omega_u: float = 0.005
    p: int = 2
    xi_alpha: float = 0.1
    xi_beta: float = 0.0
    a_hat0: List[float] = dataclasses.field(
        default_factory=lambda: [0.0, 0.0, 0.0])
    b_hat0: List[float] = dataclasses.field(default_factory=list)
    anti_windup: Optional[bool] = None

    def to_params(self) -> RdacParams:
        fields = dataclasses.asdict(self)
        fields["b_hat0"] = fields["b_hat0"] or None
        # One value stands for all of â(0) (3) or b̂(0) (p + 1).
        for name, size in (("a_hat0", 3), ("b_hat0", self.p + 1)):
            if fields[name] is not None and len(fields[name]) == 1:
                fields[name] = list(fields[name]) * size
        return RdacParams(**fields)


CONTROLLER_KINDS = ("rdac", "rdac_nominal", "idc", "pd_gravity",
                    "sliding_mode", "slotine_li", "slotine_li_desired")
"""``rdac``: eqs. (2), (7)-(9); ``rdac_nominal``: T^n only; ``idc``: Drake's
InverseDynamicsController on the nominal plant; ``pd_gravity``: PD plus
nominal gravity; ``sliding_mode``: T^n plus a discontinuous term with a fixed
bound; ``slotine_li``, ``slotine_li_desired``: parameter-adaptive control
(docs/comparison.md; run only when listed). Baseline gains give the same
nominal poles as RDAC's PD part (Slotine-Li: K_D = k_a, the same μ)."""


@dataclasses.dataclass
class SlotineLiConfig:
    """The adaptation of the ``slotine_li`` kinds (their μ and K_D = k_a
    come from the gains): ``gamma`` γ of Γ = diag(γ s²); ``sigma`` σ-leak
    toward θ₀ (0: off); ``box`` r of the projection box θ₀ ± r s (0:
    off)."""

    gamma: float = 10.0
    sigma: float = 0.0
    box: float = 0.0

    def to_gains(self):
        return SlotineLiGains(gamma=self.gamma, sigma=self.sigma,
                              box=self.box or None)


@dataclasses.dataclass
class ControllerConfig:
    """One controller of a scenario. ``gains`` overrides the scenario's;
    ``sample_period`` > 0 samples an RDAC kind at that period (0:
    continuous); ``sliding_bound`` is ρ(‖x_e‖) = Σ_j ρ_j ‖x_e‖^j of the
    sliding-mode baseline and ``sliding_boundary_layer`` its ε (0: the
    discontinuous law, stiff in continuous time). ``sampling_remedy``
    (sampled RDAC): true (the default remedy), false (the paper's law), or
    a name of :data:`rsdac_drake.control.law.SAMPLING_REMEDIES`. ``kp``,
    ``kd`` (``idc`` and ``pd_gravity`` only; one value for every joint or
    one per joint): the baseline's own gains, idc's per unit of nominal
    inertia (1/s², 1/s) as Drake's InverseDynamicsController takes them,
    pd_gravity's in N m/rad and N m s/rad; empty: matched to the gains'
    poles (:func:`~rsdac_drake.baselines.classical.baseline_gains`)."""

    kind: str = "rdac"
    name: str = ""
    gains: Optional[Gains] = None
    sample_period: float = 0.0
    computation_delay: bool = False
    sampling_remedy: Union[bool, str] = True
    feedforward_table: bool = False
    sliding_bound: List[float] = dataclasses.field(
        default_factory=lambda: [30.0])
    sliding_boundary_layer: float = 0.0
    slotine_li: SlotineLiConfig = dataclasses.field(
        default_factory=SlotineLiConfig)
    kp: List[float] = dataclasses.field(default_factory=list)
    kd: List[float] = dataclasses.field(default_factory=list)

    @property
    def label(self) -> str:
        return self.name or self.kind


def _default_controllers() -> List[ControllerConfig]:
    # The discontinuous sliding-mode law is stiff in continuous time: by
    # default it runs sampled at 1 kHz, as it would on a robot.
    return [ControllerConfig(kind=kind, sample_period=(
        1e-3 if kind == "sliding_mode" else 0.0))
        for kind in CONTROLLER_KINDS if not kind.startswith("slotine_li")]


@dataclasses.dataclass
class Scenario:
    """One experiment: robot, trajectory, uncertainty, controllers, run."""

    description: str = ""
    robot: RobotConfig = dataclasses.field(default_factory=RobotConfig)
    trajectory: Union[Sinusoids, MinimumJerk, CsvTable] = dataclasses.field(
        default_factory=Sinusoids)
    uncertainty: UncertaintyConfig = dataclasses.field(
        default_factory=UncertaintyConfig)
    gains: Gains = dataclasses.field(default_factory=Gains)
    controllers: List[ControllerConfig] = dataclasses.field(
        default_factory=_default_controllers)
    duration: float = 10.0
    initial_error: List[float] = dataclasses.field(default_factory=list)
    settle_time: float = 2.0
    ball_radius: float = 0.01
    error_cap: float = 3.0
    log_period: float = 2e-3
    log_mode: str = "auto"
    seed: int = 0
    simulator: SimulatorConfig = dataclasses.field(
        default_factory=default_simulator_config)
    events: List[Union[Payload, SensorDropout, Derate, Impact, Restart]] = (
        dataclasses.field(default_factory=list))
    strict: bool = False

    @property
    def folder(self) -> str:
        """Where the scenario's relative paths start (its file's folder,
        set by :func:`load_scenario`; else the working directory)."""
        return getattr(self, "_folder", "")


# ---- loading ----------------------------------------------------------------
def scenarios_path() -> Path:
    """The folder of the shipped scenario library."""
    return models_path() / "scenarios"


def list_scenarios() -> list[tuple[str, str]]:
    """(name, description) of every shipped scenario, sorted by name."""
    out = []
    for path in sorted(scenarios_path().glob("*.yaml")):
        out.append((path.stem, load_scenario(path).description))
    return out


class _TagLoader(yaml.SafeLoader):
    """Reads ``!Tag {...}`` mappings as {"__tag__": "Tag", ...}, and 1e-5
    (an exponent without a dot, a string to YAML 1.1) as a number, as
    Drake's own YAML reader does."""


def _tagged(loader, tag_suffix, node):
    value = (loader.construct_mapping(node, deep=True)
             if isinstance(node, yaml.MappingNode) else {})
    return {"__tag__": tag_suffix, **value}


_TagLoader.add_multi_constructor("!", _tagged)
_TagLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def _schema_fields(schema) -> dict:
    hints = typing.get_type_hints(schema)
    return {f.name: hints[f.name] for f in dataclasses.fields(schema)}


_TYPE_NAMES = {float: "a number", int: "an integer", bool: "true or false",
               str: "a string"}


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _type_error(key, expected, value):
    raise ScenarioError(
        f"'{key}' must be {expected}; got {value!r} "
        f"({type(value).__name__})")


def _check_scalar(value, hint, key):
    """Checks one YAML scalar against a float/int/bool/str hint."""
    if hint is float:
        ok = _is_number(value)
    elif hint is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif hint is bool:
        ok = isinstance(value, bool)
    elif hint is str:
        ok = isinstance(value, str)
    else:
        return value
    if not ok:
        _type_error(key, _TYPE_NAMES[hint], value)
    return value


def _simulator_fields() -> dict:
    fields = getattr(SimulatorConfig, "__fields__", None) or ()
    return {field.name: field.type for field in fields}


def _normalize(value, hint, key: str):
    """Checks ``value`` (raw YAML) against the schema type ``hint`` and
    returns it ready for yaml_load_typed: a single number where a list of
    numbers is expected becomes a list of one (one value for every joint).
    Raises ScenarioError naming the key and the expected type."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (Union, typing.Union):
        if value is None and type(None) in args:
            return None
        options = [a for a in args if a is not type(None)]
        if all(dataclasses.is_dataclass(o) for o in options):
            if not isinstance(value, dict):
                _type_error(key, "a mapping of keys" + (
                    " (optionally tagged " + ", ".join(
                        "!" + o.__name__ for o in options) + ")"
                    if len(options) > 1 else ""), value)
            chosen = options[0]
            tag = value.get("__tag__")
            if len(options) > 1 and tag is not None:
                # Untagged means the first option, as yaml_load_typed reads.
                names = [o.__name__ for o in options]
                if tag not in names:
                    raise ScenarioError(
                        f"'{key}' has the type tag !{tag}; valid tags: "
                        f"{', '.join('!' + n for n in names)}")
                chosen = options[names.index(tag)]
            return _normalize(value, chosen, key)
        if len(options) == 1:
            return _normalize(value, options[0], key)
        return value
    if origin in (list, List):
        (item,) = args
        if typing.get_origin(item) in (list, List):  # a list of lists
            if not isinstance(value, list):
                _type_error(key, "a list of lists of numbers", value)
            return [_normalize(v, item, f"{key}[{i}]")
                    for i, v in enumerate(value)]
        if item is float:
            if _is_number(value):
                return [value]
            if not isinstance(value, list) or not all(
                    _is_number(v) for v in value):
                _type_error(key, "a number or a list of numbers", value)
            return value
        if not isinstance(value, list):
            _type_error(key, "a list" + (
                " of mappings" if dataclasses.is_dataclass(item) else ""),
                value)
        return [_normalize(v, item, f"{key}[{i}]")
                for i, v in enumerate(value)]
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            _type_error(key, f"a mapping of keys ({hint.__name__})", value)
        return _normalize_mapping(value, _schema_fields(hint), hint.__name__,
                                  key + ".")
    if hint is SimulatorConfig:
        if not isinstance(value, dict):
            _type_error(key, "a mapping of keys (SimulatorConfig)", value)
        return _normalize_mapping(value, _simulator_fields(),
                                  "SimulatorConfig", key + ".")
    return _check_scalar(value, hint, key)


def _normalize_mapping(data: dict, fields: dict, name: str, where: str):
    out = {}
    for key, value in data.items():
        if key == "__tag__":
            out[key] = value
            continue
        if key not in fields:
            raise ScenarioError(
                f"unknown key '{where}{key}' ({name}); valid keys:"
                f" {', '.join(fields)}")
        out[key] = _normalize(value, fields[key], f"{where}{key}")
    return out


class _Tagged(dict):
    """A mapping dumped back with its ``!Tag``."""


class _TagDumper(yaml.SafeDumper):
    pass


def _represent_tagged(dumper, data):
    items = {k: v for k, v in data.items() if k != "__tag__"}
    return dumper.represent_mapping("!" + data["__tag__"], items)


_TagDumper.add_representer(_Tagged, _represent_tagged)


def _retag(value):
    if isinstance(value, dict):
        items = {k: _retag(v) for k, v in value.items()}
        return _Tagged(items) if "__tag__" in items else items
    if isinstance(value, list):
        return [_retag(v) for v in value]
    return value


def _check_event_tags(events) -> None:
    """Every ``events`` entry must carry its tag (!Payload, ...)."""
    if events is None:
        return
    if not isinstance(events, list):
        raise ScenarioError("'events' must be a list of tagged events "
                            "(!Payload, !SensorDropout, !Derate, !Impact, "
                            "!Restart)")
    payload_keys = set(_schema_fields(Payload))
    for index, item in enumerate(events):
        # Untagged reads as !Payload (the first option, as Drake writes it
        # back in scenario.yaml); anything else needs its tag.
        if not (isinstance(item, dict) and (
                "__tag__" in item or set(item) <= payload_keys)):
            raise ScenarioError(
                f"'events[{index}]' needs a type tag: !Payload, "
                "!SensorDropout, !Derate, !Impact or !Restart")


def load_scenario(source) -> Scenario:
    """Loads a scenario from a file path, or a shipped scenario by name.

    Raises ScenarioError (naming the key, the path and what is valid) on an
    unknown key, a wrong type, a bad value or a missing file.
    """
    path = Path(source)
    if not path.suffix and not path.exists():
        shipped = scenarios_path() / f"{source}.yaml"
        if not shipped.is_file():
            names = ", ".join(name for name, _ in list_scenarios())
            raise ScenarioError(
                f"no scenario named '{source}'; shipped scenarios: {names} "
                "(or give the path of a .yaml file)")
        path = shipped
    if not path.is_file():
        raise ScenarioError(f"scenario file not found: {path}")
    text = path.read_text(encoding="utf-8")
    try:
        raw = yaml.load(text, Loader=_TagLoader) or {}
    except yaml.YAMLError as error:
        raise ScenarioError(f"{path}: not valid YAML: {error}") from None
    if not isinstance(raw, dict):
        raise ScenarioError(f"{path}: the top level must be a mapping of "
                            f"keys; valid keys: "
                            f"{', '.join(_schema_fields(Scenario))}")
    try:
        _check_event_tags(raw.get("events"))
        normalized = _normalize_mapping(raw, _schema_fields(Scenario),
                                        "Scenario", "")
        text = yaml.dump(_retag(normalized), Dumper=_TagDumper,
                         sort_keys=False)
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except ScenarioError as error:
        raise ScenarioError(f"{path}: {error}") from None
    except (RuntimeError, ValueError, TypeError) as error:
        raise ScenarioError(f"{path}: {error}") from None
    scenario._folder = str(path.parent.resolve())
    scenario._source = str(path)
    try:
        validate_scenario(scenario)
        _resolve_models(scenario)
        check_joint_counts(scenario)
    except ValueError as error:
        raise ScenarioError(f"{path}: {error}") from None
    return scenario


def _resolve_models(scenario: Scenario) -> None:
    """Turns a model or CSV table given as a relative file path into an
    absolute one (relative to the scenario file's folder), so that the
    scenario runs from any working directory and its dump
    (results/scenario.yaml) reproduces it from anywhere."""
    scenario.robot.packages = model_packages(scenario)
    for key in ("nominal_model", "true_model"):
        value = getattr(scenario.robot, key)
        if value:
            kind, where = resolve_model(value, base=scenario.folder or None,
                                        key=f"robot.{key}",
                                        packages=scenario.robot.packages)
            if kind == "file":
                setattr(scenario.robot, key, where)
    if isinstance(scenario.trajectory, CsvTable):
        path = Path(scenario.trajectory.path)
        if not path.is_absolute():
            scenario.trajectory.path = str(
                (Path(scenario.folder or ".") / path).resolve())


FIELD_RULES = {
    ("Scenario", "duration"): "> 0",
    ("Scenario", "settle_time"): ">= 0",
    ("Scenario", "ball_radius"): "> 0",
    ("Scenario", "error_cap"): "> 0",
    ("Scenario", "log_period"): "> 0",
    ("Scenario", "seed"): ">= 0",
    ("RobotConfig", "time_step"): ">= 0",
    ("Sinusoids", "frequency"): ">= 0",
    ("MinimumJerk", "durations"): "> 0",
    ("Friction", "viscous"): ">= 0",
    ("Friction", "coulomb"): ">= 0",
    ("Friction", "coulomb_velocity"): "> 0",
    ("StepTorque", "time"): ">= 0",
    ("SinusoidalTorque", "frequency"): ">= 0",
    ("RandomTorque", "std"): ">= 0",
    ("RandomTorque", "period"): "> 0",
    ("Noise", "position_std"): ">= 0",
    ("Noise", "velocity_std"): ">= 0",
    ("Noise", "period"): "> 0",
    ("Gains", "mu"): "> 0",
    ("Gains", "k_a"): "> 0",
    ("Gains", "lambda_r"): "> 0",
    ("Gains", "lambda_u"): "> 0",
    ("Gains", "omega_r"): "> 0",
    ("Gains", "omega_u"): "> 0",
    ("Gains", "p"): ">= 0",
    ("Gains", "xi_alpha"): ">= 0",
    ("Gains", "xi_beta"): ">= 0",
    ("Gains", "a_hat0"): ">= 0",
    ("Gains", "b_hat0"): ">= 0",
    ("ControllerConfig", "sample_period"): ">= 0",
    ("ControllerConfig", "sliding_bound"): ">= 0",
    ("ControllerConfig", "sliding_boundary_layer"): ">= 0",
    ("ControllerConfig", "kp"): "> 0",
    ("ControllerConfig", "kd"): "> 0",
    ("SlotineLiConfig", "gamma"): "> 0",
    ("SlotineLiConfig", "sigma"): ">= 0",
    ("SlotineLiConfig", "box"): ">= 0",
    **SIMULATOR_RULES,
}
"""The range of every numeric scenario field that has one, by (class,
field); every other numeric field must be finite. A per-joint list obeys
its rule in every entry. (The robot's Mismatch and the events check their
own ranges, with their own messages, once every number is finite.)"""


def validate_scenario(scenario: Scenario) -> None:
    """Checks the values a schema cannot (ValueError names the key): every
    number finite and in its range (:data:`FIELD_RULES`), and the rules
    that tie fields together."""
    def fail(key, message):
        raise ValueError(f"'{key}' {message}")
    check_fields(scenario, FIELD_RULES)
    if scenario.log_mode not in LOG_MODES:
        fail("log_mode", f"must be one of {', '.join(LOG_MODES)}; got "
             f"{scenario.log_mode!r}")
    if isinstance(scenario.trajectory, CsvTable):
        path = Path(scenario.trajectory.path)
        if not path.is_absolute():
            path = Path(scenario.folder or ".") / path
        if not path.is_file():
            fail("trajectory.path", f"names a missing file: {path}")
    try:
        packages = model_packages(scenario)
        for key in ("nominal_model", "true_model"):
            value = getattr(scenario.robot, key)
            if value or key == "nominal_model":
                resolve_model(value, base=scenario.folder or None,
                              key=f"robot.{key}", packages=packages)
    except ModelNotFoundError as error:
        raise ScenarioError(str(error)) from None
    if scenario.robot.mismatch is not None:
        Mismatch(**dataclasses.asdict(scenario.robot.mismatch))
    scenario.gains.to_params()
    if not scenario.controllers:
        fail("controllers", "must list at least one controller")
    labels = [c.label for c in scenario.controllers]
    for index, config in enumerate(scenario.controllers):
        if config.kind not in CONTROLLER_KINDS:
            fail(f"controllers[{index}].kind",
                 f"must be one of {', '.join(CONTROLLER_KINDS)}; got "
                 f"'{config.kind}'")
        if config.gains is not None:
            config.gains.to_params()
        if labels.count(config.label) > 1:
            fail(f"controllers[{index}].name",
                 f"'{config.label}' names two controllers; give each a "
                 "unique name")
        _check_own_gains(config, index, fail)
        try:
            sampling_remedy_mode(config.sampling_remedy)
        except ValueError as error:
            fail(f"controllers[{index}].sampling_remedy",
                 "must be " + str(error).split(" must be ", 1)[1])
    check_simulator_config(scenario.simulator, "simulator")
    validate_events(scenario.events, scenario.duration)
    if scenario.settle_time >= scenario.duration:
        fail("settle_time", f"({scenario.settle_time:g} s) is at or past the "
             f"end of the run ('duration' {scenario.duration:g} s): the "
             "metrics after settling would come from the last sample alone; "
             "set settle_time below the duration, or run longer")


def _check_own_gains(config: ControllerConfig, index: int, fail) -> None:
    """A controller's ``kp``, ``kd``: for idc and pd_gravity only (their
    values are checked by :data:`FIELD_RULES`, their length by
    :func:`check_joint_counts`)."""
    given = [name for name in ("kp", "kd") if getattr(config, name)]
    if given and config.kind not in ("idc", "pd_gravity"):
        fail(f"controllers[{index}].{given[0]}", f"is read by idc and "
             f"pd_gravity only; {config.kind} takes its gains from 'gains' "
             "(mu, k_a, ...): remove it")


def own_gains(config: ControllerConfig, n: int, index=None):
    """(kp, kd) per joint of an idc / pd_gravity controller, each None when
    not given (the matched-pole one). ScenarioError names the key
    (``controllers[index].kp``) when a list has neither 1 nor n values."""
    key = f"controllers[{config.label if index is None else index}]"
    return tuple(_per_joint(values, n, f"{key}.{name}") if values else None
                 for name, values in (("kp", config.kp), ("kd", config.kd)))


def baseline_joint_gains(scenario: Scenario, config: ControllerConfig):
    """(kp, kd) per joint an idc / pd_gravity controller of ``scenario``
    runs with: its own, else matched to its gains' poles at q_d(0)."""
    nominal = load_plant(model_location(scenario),
                         packages=model_packages(scenario))
    n = nominal.num_velocities()
    q_ref = make_trajectory(scenario, n).eval(0.0)[0]
    params = (config.gains or scenario.gains).to_params()
    return baseline_gains(config.kind, nominal, params, q_ref,
                          *own_gains(config, n))


# ---- building ---------------------------------------------------------------
def _per_joint(values, n, key):
    array = np.asarray(values, dtype=float).reshape(-1)
    if array.size == 1:
        return np.full(n, float(array[0]))
    if array.size != n:
        raise ScenarioError(
            f"'{key}' needs 1 value (for every joint) or {n} (one per joint "
            f"of the robot); got {array.size}: {[float(x) for x in array]}")
    return array


def model_location(scenario: Scenario, key: str = "nominal_model") -> str:
    """Where the scenario's ``robot.<key>`` model is (``true_model`` falls
    back to ``nominal_model``): an absolute file path (a relative path
    starts at the scenario file's folder) or a package:// URL.
    ModelNotFoundError names the key when it is missing."""
    value = getattr(scenario.robot, key)
    if not value:
        key, value = "nominal_model", scenario.robot.nominal_model
    return resolve_model(value, base=scenario.folder or None,
                         key=f"robot.{key}",
                         packages=model_packages(scenario))[1]


def model_packages(scenario: Scenario) -> list[str]:
    """The absolute folders of the scenario's ``robot.packages`` (relative
    ones start at the scenario file's folder); ModelNotFoundError names the
    entry that holds no package.xml."""
    return [check_package_folder(folder, base=scenario.folder or None,
                                 key=f"robot.packages[{index}]")
            for index, folder in enumerate(scenario.robot.packages)]


def check_models(scenario: Scenario) -> int:
    """Parses the nominal and the true model (with the mismatch) exactly as
    the runs will, visuals included (:func:`~rsdac_drake.sim.robots.
    validate_model`), and checks that they are the same robot
    (:func:`~rsdac_drake.sim.robots.check_same_joints`); returns the number of
    joints. ModelError names the file, the element and the fix."""
    packages = model_packages(scenario)
    nominal = validate_model(model_location(scenario), packages=packages)
    true = validate_model(model_location(scenario, "true_model"),
                          scenario.robot.mismatch, packages)
    true_where = (f"'robot.true_model' ({scenario.robot.true_model})"
                  if scenario.robot.true_model
                  else "the nominal model with 'robot.mismatch'")
    check_same_joints(
        nominal, true,
        f"'robot.nominal_model' ({scenario.robot.nominal_model})",
        true_where)
    return nominal.num_velocities()


def check_joint_counts(scenario: Scenario) -> None:
    """Checks the models (:func:`check_models`), then every per-joint key
    against the nominal model's joint count (ScenarioError names the key and
    both counts)."""
    n = check_models(scenario)
    trajectory = make_trajectory(scenario, n)
    if trajectory.num_joints != n:
        key = ("trajectory.path" if isinstance(scenario.trajectory, CsvTable)
               else "trajectory.waypoints")
        raise ScenarioError(
            f"'{key}' gives {trajectory.num_joints} joints; the robot "
            f"('robot.nominal_model', {scenario.robot.nominal_model}) has {n}")
    make_uncertainty(scenario, n)
    for index, config in enumerate(scenario.controllers):
        own_gains(config, n, index)
    if scenario.initial_error:
        _per_joint(scenario.initial_error, n, "initial_error")
    if scenario.events:
        # Links, joints and torque sizes against the true robot, here (the
        # file named) rather than when the run is built.
        true_plant, _ = load_true_plant(model_location(scenario, "true_model"),
                                        scenario.robot.mismatch)
        EventSchedule(scenario.events, scenario.duration).check_plant(
            true_plant,
            ModelInstanceIndex(true_plant.num_model_instances() - 1))


def make_trajectory(scenario: Scenario, n: int):
    """The desired trajectory the scenario describes."""
    spec = scenario.trajectory
    if isinstance(spec, Sinusoids):
        return SinusoidalTrajectory(
            q0=_per_joint(spec.q0 or [0.0], n, "trajectory.q0"),
            amplitude=_per_joint(spec.amplitude or [0.0], n,
                                 "trajectory.amplitude"),
            frequency=_per_joint(spec.frequency or [0.0], n,
                                 "trajectory.frequency"),
            phase=_per_joint(spec.phase or [0.0], n, "trajectory.phase"))
    if isinstance(spec, MinimumJerk):
        for index, point in enumerate(spec.waypoints):
            if len(point) != n:
                raise ScenarioError(
                    f"'trajectory.waypoints[{index}]' has {len(point)} "
                    f"positions; the robot has {n} joints")
        try:
            return MinimumJerkTrajectory(spec.waypoints, spec.durations)
        except ValueError as error:
            raise ScenarioError(f"'trajectory' (!MinimumJerk): {error}"
                                ) from None
    path = Path(spec.path)
    if not path.is_absolute():
        path = Path(scenario.folder or ".") / path
    return TabulatedTrajectory.from_csv(path)


def make_uncertainty(scenario: Scenario, n: int) -> UnstructuredUncertainty:
    """The T_u block (friction and disturbance torques)."""
    spec = scenario.uncertainty
    key = "uncertainty."
    disturbances = [StepDisturbance(
        step.time, _per_joint(step.torque, n, f"{key}steps[{i}].torque"))
        for i, step in enumerate(spec.steps)]
    disturbances += [SinusoidalDisturbance(
        _per_joint(s.amplitude, n, f"{key}sinusoids[{i}].amplitude"),
        _per_joint(s.frequency, n, f"{key}sinusoids[{i}].frequency"),
        _per_joint(s.phase, n, f"{key}sinusoids[{i}].phase"),
        _per_joint(s.offset, n, f"{key}sinusoids[{i}].offset"))
        for i, s in enumerate(spec.sinusoids)]
    if spec.random is not None:
        disturbances.append(RandomDisturbance(
            _per_joint(spec.random.std, n, f"{key}random.std"), scenario.seed,
            spec.random.period, n))
    disturbance = (None if not disturbances else disturbances[0]
                   if len(disturbances) == 1
                   else SumOfDisturbances(*disturbances))
    return UnstructuredUncertainty(
        n, viscous=_per_joint(spec.friction.viscous, n,
                              f"{key}friction.viscous"),
        coulomb=_per_joint(spec.friction.coulomb, n,
                           f"{key}friction.coulomb"),
        coulomb_velocity=spec.friction.coulomb_velocity,
        disturbance=disturbance)


def make_scenario_controller(config: ControllerConfig, nominal, params,
                             trajectory, q_ref, duration,
                             effort_limits=None):
    """One controller system of a scenario. A ``sample_period`` samples the
    RDAC kinds with their own sampled mode and the baselines with a
    zero-order hold (:func:`~rsdac_drake.control.sampling.sample_and_hold`).
    ``effort_limits`` (the limits the actuators saturate at) go to RDAC's
    anti-windup."""
    if config.kind in ("rdac", "rdac_nominal"):
        table = None
        if config.feedforward_table:
            table = NominalFeedforwardTable.from_trajectory(
                nominal, trajectory,
                np.linspace(0.0, duration, int(round(duration * 2000)) + 1))
        return make_controller(
            config.kind, nominal, params, feedforward=table,
            sample_period=config.sample_period or None,
            computation_delay=config.computation_delay,
            sampling_remedy=config.sampling_remedy,
            effort_limits=effort_limits)
    if config.kind.startswith("slotine_li"):
        table = None
        if config.feedforward_table and config.kind == "slotine_li_desired":
            table = DesiredRegressorTable.from_trajectory(
                nominal, trajectory,
                np.linspace(0.0, duration, int(round(duration * 1000)) + 1))
        controller = make_controller(config.kind, nominal, params,
                                     feedforward=table,
                                     slotine_li=config.slotine_li.to_gains())
    elif config.kind == "idc":
        controller = make_idc(nominal, params, q_ref,
                              *own_gains(config, nominal.num_velocities()))
    elif config.kind == "pd_gravity":
        kp, kd = baseline_gains("pd_gravity", nominal, params, q_ref,
                                *own_gains(config, nominal.num_velocities()))
        controller = PdGravityController(nominal, kp, kd)
    else:
        controller = SlidingModeController(
            nominal, params, config.sliding_bound,
            boundary_layer=config.sliding_boundary_layer)
    if config.sample_period > 0.0:
        controller = sample_and_hold(controller, config.sample_period)
    return controller


@dataclasses.dataclass
class DesignCheck:
    """One finding of :func:`design_checks`: ``label`` the controller (None
    for the trajectory's own checks), ``check`` the data
    (:class:`~rsdac_drake.analysis.sampling_check.StiffnessCheck`,
    :class:`~rsdac_drake.analysis.sampling_check.SamplingCheck`,
    :class:`~rsdac_drake.analysis.prerun_checks.LoopCheck`,
    :class:`~rsdac_drake.analysis.prerun_checks.TorqueDemand` or
    :class:`~rsdac_drake.analysis.prerun_checks.LimitViolation`), ``message`` the
    warning (None: the check passed)."""

    label: Optional[str]
    check: object
    message: Optional[str]


def design_checks(scenario: Scenario, controllers=None) -> list[DesignCheck]:
    """The checks before the run (docs/sampled.md, docs/comparison.md,
    docs/warnings.md), for the scenario's controllers (or those labelled
    in ``controllers``), with the true robot and its T_u known:

    - RDAC: :func:`~rsdac_drake.analysis.sampling_check.check_sampling` when sampled,
      :func:`~rsdac_drake.analysis.sampling_check.check_stiffness` when continuous
      (and check_sampling at the plant's step, the paper's law, on a
      discrete plant: a discrete plant samples a continuous law);
    - every other kind: :func:`~rsdac_drake.analysis.prerun_checks.check_loop`
      (stiffness, stability on the true arm, the sampled loop at its
      sample_period or at a discrete plant's step);
    - every kind: :func:`~rsdac_drake.analysis.prerun_checks.check_torque_demand`;
    - once: :func:`~rsdac_drake.analysis.prerun_checks.check_trajectory_limits`.

    Returns every check run, passed or not; with ``strict: true`` a
    trajectory outside the robot's limits raises ScenarioError instead."""
    from ..analysis.prerun_checks import (check_loop, check_torque_demand,
                                check_trajectory_limits)
    configs = [c for c in scenario.controllers
               if not controllers or c.label in controllers]
    packages = model_packages(scenario)
    nominal = load_plant(model_location(scenario), packages=packages)
    n = nominal.num_velocities()
    trajectory = make_trajectory(scenario, n)
    true_plant, true_context = load_true_plant(
        model_location(scenario, "true_model"), scenario.robot.mismatch,
        packages)
    if trajectory.num_joints != n or true_plant.num_velocities() != n:
        return []  # run_scenario names the mismatch
    found = []
    violations = check_trajectory_limits(trajectory, true_plant, nominal,
                                         scenario.duration)
    if violations and scenario.strict:
        source = getattr(scenario, "_source", "")
        raise ScenarioError(
            (f"{source}: " if source else "") +
            "the desired trajectory leaves the true robot's limits "
            "(strict: true): " + "; ".join(v.message for v in violations)
            + ". Change the trajectory, or remove 'strict' to run anyway")
    found += [DesignCheck(None, v, f"trajectory: {v.message}")
              for v in violations]
    common = dict(duration=scenario.duration, true_plant=true_plant,
                  true_context=true_context,
                  uncertainty=make_uncertainty(scenario, n))
    initial_error = (None if not scenario.initial_error else
                     _per_joint(scenario.initial_error, n, "initial_error"))
    q_ref = trajectory.eval(0.0)[0]
    step = float(scenario.robot.time_step)
    for config in configs:
        params = (config.gains or scenario.gains).to_params()
        label = config.label
        own = dict(zip(("kp", "kd"), own_gains(config, n)))
        if config.kind == "rdac":
            if config.sample_period > 0.0:
                result = check_sampling(
                    nominal, params, config.sample_period, trajectory,
                    computation_delay=config.computation_delay,
                    sampling_remedy=config.sampling_remedy, **common)
            else:
                result = check_stiffness(nominal, params, trajectory,
                                         **common)
                if result.warning and is_auto(scenario.simulator):
                    # What integration_scheme: auto does about it.
                    result.warning += "; " + design_note(
                        math.inf if params.xi_beta > 0.0
                        else result.stiffness,
                        result.pd_rate > PD_RATE_LIMIT)
            found.append(DesignCheck(label, result, None if not
                                     result.warning else
                                     f"{label}: {result.warning}"))
            if config.sample_period == 0.0 and step > 0.0:
                result = check_sampling(nominal, params, step, trajectory,
                                        sampling_remedy=False, **common)
                found.append(DesignCheck(label, result, (
                    f"{label}: a continuous law on a discrete plant "
                    f"(robot.time_step: {step:g}) is sampled at the plant's"
                    f" rate, as the paper's law without the sampled "
                    f"controller's remedy ({result.summary()}"
                    + (f"; {result.warning}" if result.warning else "")
                    + f"). Use 'sample_period: {step:g}' for the sampled "
                    "law (docs/sampled.md)")))
        else:
            result = check_loop(
                config.kind, nominal, params, trajectory,
                true_plant=true_plant, true_context=true_context,
                q_ref=q_ref, sample_period=config.sample_period or None,
                computation_delay=config.computation_delay,
                sliding_bound=config.sliding_bound,
                boundary_layer=config.sliding_boundary_layer,
                duration=scenario.duration, plant_time_step=step,
                **own)
            found.append(DesignCheck(label, result, None if not
                                     result.warning else
                                     f"{label}: {result.warning}"))
        demand = check_torque_demand(
            config.kind, nominal, params, trajectory, true_plant=true_plant,
            initial_error=initial_error, q_ref=q_ref,
            sliding_bound=config.sliding_bound,
            torque_limits=scenario.uncertainty.torque_limits, **own)
        found.append(DesignCheck(label, demand, None if not demand.warning
                                 else f"{label}: {demand.warning}"))
    return found


def design_warnings(scenario: Scenario, controllers=None) -> list[str]:
    """The messages of :func:`design_checks` that are warnings: one per
    check outside its safe region, each naming the controller (or the
    trajectory) and the remedy."""
    return [c.message for c in design_checks(scenario, controllers)
            if c.message]


def print_warning(message: str) -> None:
    """A warning of the checks before the runs (:func:`design_warnings`,
    ``campaign.campaign_warnings``) on stderr, as the CLI prints them."""
    print(f"rsdac-drake: warning: {message}", file=sys.stderr)


def _report(progress, label, duration, t):
    progress(label, t, duration)


def run_scenario(scenario: Scenario, controllers=None, *, progress=None,
                 meshcat=None, record_meshcat: bool = False,
                 warn=None) -> dict[str, ClosedLoopLog]:
    """Runs the scenario's controllers (or those labelled in
    ``controllers``); returns their logs by label. A diverged run is marked
    in its log (``diverged``) and the others still run.

    ``progress(label, t, duration)`` is called as each run advances.
    Before the runs, each message of :func:`design_warnings` goes to
    ``warn(message)`` (default: a Python ``RuntimeWarning``).
    """
    configs = scenario.controllers
    if controllers:
        labels = [c.label for c in configs]
        unknown = [name for name in controllers if name not in labels]
        if unknown:
            raise ScenarioError(
                f"no controller named {', '.join(unknown)} in this scenario;"
                f" its controllers: {', '.join(labels)}")
        configs = [c for c in configs if c.label in controllers]
    check_joint_counts(scenario)
    for message in design_warnings(scenario, [c.label for c in configs]):
        if warn is None:
            warnings.warn(message, RuntimeWarning, stacklevel=2)
        else:
            warn(message)
    packages = model_packages(scenario)
    nominal = load_plant(model_location(scenario), packages=packages)
    n = nominal.num_velocities()
    trajectory = make_trajectory(scenario, n)
    q_ref = trajectory.eval(0.0)[0]
    true_url = model_location(scenario, "true_model")
    initial_error = (None if not scenario.initial_error
                     else _per_joint(scenario.initial_error, n,
                                     "initial_error"))
    limits = None
    if scenario.uncertainty.torque_limits:
        limits = effort_limits_of(load_plant(true_url, packages=packages))
    # Where the actuators saturate (torque limits, or a drive derated by an
    # event), RDAC knows it: its anti-windup is on by default.
    saturating = limits
    if saturating is None and any(isinstance(event, Derate)
                                  for event in scenario.events or ()):
        saturating = np.full(n, np.inf)
    logs = {}
    for config in configs:
        params = (config.gains or scenario.gains).to_params()
        controller = make_scenario_controller(
            config, nominal, params, trajectory, q_ref, scenario.duration,
            effort_limits=saturating)
        noise = scenario.uncertainty.sensor_noise
        callback = (None if progress is None else functools.partial(
            _report, progress, config.label, scenario.duration))
        logs[config.label] = simulate_closed_loop(
            true_url, controller, trajectory, duration=scenario.duration,
            uncertainty=make_uncertainty(scenario, n),
            initial_error=initial_error,
            time_step=scenario.robot.time_step,
            simulator_config=scenario.simulator,
            log_period=scenario.log_period, name=config.label,
            mismatch=scenario.robot.mismatch,
            sensor_noise=None if noise is None else SensorNoise(
                n, noise.position_std, noise.velocity_std, noise.period,
                scenario.seed),
            torque_limits=limits, error_cap=scenario.error_cap,
            progress=callback, meshcat=meshcat,
            record_meshcat=record_meshcat, events=scenario.events,
            log_mode=scenario.log_mode, packages=packages)
    return logs
