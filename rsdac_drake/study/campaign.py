"""Campaigns: a scenario run over many draws of its uncertain parameters and
gains, on a Dask cluster (docs/campaigns.md).

A campaign file (YAML, loaded strictly with Drake's ``yaml_load_typed`` into
:class:`Campaign`) names a base scenario, ``draws`` and ``seed``, a sampler
(``sobol`` or ``lhs`` from ``scipy.stats.qmc``, or ``random``), the
dimensions to vary (each a ``range`` or a list of ``choices``) and the
controllers to run on every draw. :func:`run_campaign` ships one task per
(draw, controller) as plain data to Dask workers
(:func:`rsdac_drake.study.campaign_worker.run_task` builds the diagrams there) and
writes the results folder:

- ``runs.parquet`` and ``runs.csv``: one row per (draw, controller), written
  atomically after every batch;
- ``campaign.yaml`` and ``scenario.yaml``: the campaign as resolved (it runs
  again as ``rsdac-drake campaign DIR/campaign.yaml``);
- ``summary.md``, ``ratios.csv`` and plots
  (:mod:`rsdac_drake.study.campaign_report`);
- ``campaign-manifest.json``: the marker that makes the folder a campaign
  results folder (``--force`` replaces nothing else; ``--resume`` checks the
  campaign is the same).

Draw i's values depend only on (seed, i) (and, for ``lhs``, on ``draws``,
which a Latin hypercube stratifies over), so a table does not depend on how
many workers ran it or in which order.
"""


import contextlib
import copy
import dataclasses
import hashlib
import logging
import math
import os
import re
import signal
import sys
import threading
import time
import uuid
import warnings
from pathlib import Path
from typing import List, Optional

import numpy as np
import yaml
from tqdm import tqdm
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex

from .campaign_worker import (is_context_dimension, parse_path, run_task,
                              set_value)
from ..sim.events import joint_names, select_joint
from .folders import (CAMPAIGN_FOLDER, OutputFolderError, atomic_text,
                      atomic_write, check_output_folder, read_manifest,
                      register_files, remove_our_files, umask,
                      write_manifest)
from ..control.finite import check_fields
from ..analysis.metrics import METRIC_KEYS
from ..sim.robots import Mismatch, add_models_package, load_plant, resolve_model
from .scenarios import (CsvTable, ScenarioError, Scenario,
                        _normalize_mapping, _schema_fields, _TagLoader,
                        design_checks, load_scenario, model_location,
                        model_packages, print_warning, scenarios_path,
                        validate_scenario)


class CampaignError(ScenarioError):
    """A campaign file or results folder that cannot be used; the message
    says why and what is valid."""


SAMPLERS = ("sobol", "lhs", "random")
MANIFEST = CAMPAIGN_FOLDER.manifest
VOLATILE_COLUMNS = ("wall_time", "task_time", "cpu_time", "worker_pid")
"""Columns that differ from one run of a campaign to the next (timings,
which process ran the row); every other column is bit-identical."""


# ---- the schema ---------------------------------------------------------------
@dataclasses.dataclass
class Dimension:
    """One varied quantity. ``name`` is a scenario key path (e.g.
    ``gains.mu``, ``uncertainty.friction.viscous[1]``,
    ``robot.mismatch.mass_scale[iiwa_link_3]``); give either ``range: [lo,
    hi]`` (``log: true`` samples it log-uniformly) or ``choices: [...]``."""

    name: str = ""
    range: List[float] = dataclasses.field(default_factory=list)
    choices: List[float] = dataclasses.field(default_factory=list)
    log: bool = False


@dataclasses.dataclass
class Campaign:
    """A Monte Carlo campaign over a base scenario (docs/campaigns.md)."""

    description: str = ""
    scenario: str = ""
    draws: int = 0
    seed: int = 0
    sampler: str = "sobol"
    dimensions: List[Dimension] = dataclasses.field(default_factory=list)
    controllers: List[str] = dataclasses.field(default_factory=list)
    duration: float = 0.0
    settle_time: Optional[float] = None
    log_period: float = 0.0
    draw_time_limit: float = 600.0
    certify: bool = True

    @property
    def folder(self) -> str:
        return getattr(self, "_folder", "")


CAMPAIGN_RULES = {
    ("Campaign", "draws"): "> 0",
    ("Campaign", "seed"): ">= 0",
    ("Campaign", "duration"): ">= 0",  # 0: the scenario's
    ("Campaign", "log_period"): ">= 0",  # 0: the scenario's
    ("Campaign", "settle_time"): ">= 0",  # None: the scenario's
    ("Campaign", "draw_time_limit"): "> 0",  # s of CPU time per run
}
"""The ranges of the campaign's numeric fields (every other number, e.g. a
dimension's range or choices, must be finite)."""


UNQUOTED_BRACKETS = re.compile(r"\bname:\s*[^\s\"'][^,}\n]*\[")
"""A ``name:`` whose value has brackets and no quotes (the usual cause of a
YAML error in a campaign file)."""


def campaigns_path() -> Path:
    """The folder of the shipped campaigns."""
    return scenarios_path().parent / "campaigns"


# ---- loading -------------------------------------------------------------------
def load_strict(source, schema, shipped_folder: Path, noun: str, error):
    """Reads a YAML file strictly into ``schema`` (unknown keys, types: the
    scenario loader's checks, then ``yaml_load_typed``): (path, object).
    ``source`` is a path or the name of a file in ``shipped_folder``;
    raises ``error`` naming the file on anything wrong."""
    path = Path(source)
    if not path.suffix and not path.exists():
        shipped = shipped_folder / f"{source}.yaml"
        if not shipped.is_file():
            names = ", ".join(p.stem for p in
                              sorted(shipped_folder.glob("*.yaml")))
            raise error(f"no {noun} named '{source}'; shipped "
                        f"{noun}s: {names} (or give a .yaml path)")
        path = shipped
    if not path.is_file():
        raise error(f"{noun} file not found: {path}")
    text = path.read_text(encoding="utf-8")
    try:
        raw = yaml.load(text, Loader=_TagLoader) or {}
    except yaml.YAMLError as problem:
        hint = ""
        if UNQUOTED_BRACKETS.search(text):
            hint = (" (quote a dimension name with brackets in a flow "
                    'mapping, {name: "robot.mismatch.mass_scale[link]", '
                    "...}: unquoted, '[' starts a YAML list)")
        raise error(f"{path}: not valid YAML: {problem}{hint}") from None
    if not isinstance(raw, dict):
        raise error(f"{path}: the top level must be a mapping; valid "
                    f"keys: {', '.join(_schema_fields(schema))}")
    try:
        # The scenario loader's checks: unknown keys, types (a number
        # where a list of numbers is expected becomes a list of one).
        normalized = _normalize_mapping(raw, _schema_fields(schema),
                                        schema.__name__, "")
        loaded = yaml_load_typed(schema=schema,
                                 data=yaml.safe_dump(normalized))
    except (RuntimeError, ValueError, TypeError) as problem:
        raise error(f"{path}: {problem}") from None
    return path, loaded


def load_campaign(source) -> tuple[Campaign, Scenario]:
    """Loads a campaign file (a path, or a shipped campaign's name) and its
    resolved base scenario: (campaign, scenario).

    Raises :class:`CampaignError` naming the key and what is valid on an
    unknown key, a wrong type, a bad value (``draws`` ≤ 0, lo > hi, an
    unknown sampler or controller), or a dimension the base scenario cannot
    vary, before anything runs.
    """
    path, campaign = load_strict(source, Campaign, campaigns_path(),
                                 "campaign", CampaignError)
    campaign._folder = str(path.parent.resolve())
    try:
        scenario = resolve(campaign)
    except CampaignError as error:
        raise CampaignError(f"{path}: {error}") from None
    except ValueError as error:
        raise CampaignError(f"{path}: {error}") from None
    return campaign, scenario


def campaign_scenarios_path() -> Path:
    """The folder of the scenarios the shipped campaigns run (found by name
    like the shipped scenarios, but not listed with them)."""
    return campaigns_path() / "scenarios"


def list_campaigns() -> list[tuple[str, str]]:
    """(name, description) of every shipped campaign, sorted by name."""
    out = []
    for path in sorted(campaigns_path().glob("*.yaml")):
        raw = yaml.load(path.read_text(encoding="utf-8"), Loader=_TagLoader)
        out.append((path.stem, str((raw or {}).get("description", ""))))
    return out


def _scenario_source(campaign: Campaign):
    """Where the campaign's ``scenario`` is: a shipped scenario's name, a
    shipped campaign scenario's name, a package:// or file:// URL, or a
    path (relative to the campaign file's folder)."""
    value = campaign.scenario.strip()
    if value.startswith(("package://", "file://")):
        kind, where = resolve_model(value, key="scenario")
        if kind == "file":
            return Path(where)
        package, _, inner = value[len("package://"):].partition("/")
        parser = Parser(MultibodyPlant(0.0))
        add_models_package(parser)
        path = Path(parser.package_map().GetPath(package)) / inner
        if not path.is_file():
            raise CampaignError(f"'scenario': {value}: no such file ({path})")
        return path
    source = Path(value)
    if source.suffix:
        return source if source.is_absolute() else (
            Path(campaign.folder or ".") / source)
    if (scenarios_path() / f"{value}.yaml").is_file():
        return value
    shipped = campaign_scenarios_path() / f"{value}.yaml"
    if shipped.is_file():
        return shipped
    names = sorted({p.stem for folder in (scenarios_path(),
                                          campaign_scenarios_path())
                    for p in folder.glob("*.yaml")})
    raise CampaignError(
        f"'scenario': no scenario named '{value}'; shipped scenarios: "
        f"{', '.join(names)} (or give the path of a .yaml file, relative to "
        "the campaign file, or a package:// URL)")


def _base_scenario(campaign: Campaign) -> Scenario:
    if not campaign.scenario:
        raise CampaignError("'scenario' must name the base scenario (a "
                            "shipped scenario's name or a .yaml path)")
    source = _scenario_source(campaign)
    try:
        return load_scenario(source)
    except ScenarioError as error:
        raise CampaignError(f"'scenario': {error}") from None


def resolve(campaign: Campaign) -> Scenario:
    """Checks ``campaign`` and returns its base scenario as the campaign
    runs it (duration override, the campaign's controllers, per-joint lists
    expanded where a dimension names one joint, CSV paths absolute)."""
    def fail(key, message):
        raise CampaignError(f"'{key}' {message}")
    if not isinstance(campaign.draws, int) or campaign.draws <= 0:
        fail("draws", f"must be a whole number > 0; got {campaign.draws}")
    check_fields(campaign, CAMPAIGN_RULES, error=CampaignError)
    if campaign.sampler not in SAMPLERS:
        fail("sampler", f"must be one of {', '.join(SAMPLERS)}; got "
             f"'{campaign.sampler}'")
    if not campaign.dimensions:
        fail("dimensions", "must list at least one dimension to vary")
    scenario = _base_scenario(campaign)
    if scenario.events:
        fail("scenario", f"'{campaign.scenario}' has events "
             f"({', '.join(type(e).__name__ for e in scenario.events)}); "
             "campaigns do not run events: remove the 'events' key from a "
             "copy of the scenario for the campaign, or run the scenario "
             "itself with `rsdac-drake run`")
    if campaign.duration:
        scenario.duration = campaign.duration
    if campaign.log_period:
        scenario.log_period = campaign.log_period
    if campaign.settle_time is not None:
        scenario.settle_time = campaign.settle_time
    try:
        validate_scenario(scenario)
    except ValueError as error:
        raise CampaignError(
            f"the base scenario '{campaign.scenario}' as the campaign runs "
            f"it (duration {scenario.duration:g} s, settle_time "
            f"{scenario.settle_time:g} s): {error} (the campaign's "
            "'duration' and 'settle_time' keys set them)") from None
    labels = [c.label for c in scenario.controllers]
    if campaign.controllers:
        unknown = [c for c in campaign.controllers if c not in labels]
        if unknown:
            fail("controllers", f"names {', '.join(unknown)}, not in the "
                 f"base scenario; its controllers: {', '.join(labels)}")
        if len(set(campaign.controllers)) != len(campaign.controllers):
            fail("controllers", "lists a controller twice")
        scenario.controllers = [c for c in scenario.controllers
                                if c.label in campaign.controllers]
        scenario.controllers.sort(
            key=lambda c: campaign.controllers.index(c.label))
    if isinstance(scenario.trajectory, CsvTable):
        path = Path(scenario.trajectory.path)
        if not path.is_absolute():
            scenario.trajectory.path = str(Path(scenario.folder) / path)
    packages = model_packages(scenario)
    nominal = load_plant(model_location(scenario), packages=packages)
    true_plant = load_plant(model_location(scenario, "true_model"),
                            packages=packages) \
        if scenario.robot.true_model else nominal
    joints = joint_names(nominal)
    for index, dim in enumerate(campaign.dimensions):
        _joint_by_index(dim, f"dimensions[{index}]", joints)
    names = [d.name for d in campaign.dimensions]
    for index, dim in enumerate(campaign.dimensions):
        key = f"dimensions[{index}]"
        if names.count(dim.name) > 1:
            fail(f"{key}.name", f"'{dim.name}' is varied twice")
        check_dimension(scenario, dim, key, nominal.num_velocities(),
                        true_plant)
        _check_extremes(scenario, dim, key)
    return scenario


PER_JOINT_KEYS = re.compile(
    r"^(initial_error|trajectory\.(q0|amplitude|frequency|phase)|"
    r"uncertainty\.(friction\.(viscous|coulomb)|random\.std|"
    r"steps\[\d+\]\.torque|sinusoids\[\d+\]\.(amplitude|frequency|phase|"
    r"offset)))$")
"""The scenario's per-joint lists (one value per joint, in Drake's joint
order): a dimension may select one entry by joint name."""


def _joint_by_index(dim: Dimension, key: str, joints: list[str]) -> None:
    """Rewrites a dimension that selects one joint of a per-joint list by
    name (``initial_error[shoulder]``) to its 0-based index
    (``initial_error[0]``), and checks an index of ``initial_error``;
    CampaignError lists the valid names and says how joints are counted."""
    head, bracket, last = dim.name.rpartition("[")
    if not bracket or not last.endswith("]") or not PER_JOINT_KEYS.match(
            head):
        return
    token = last[:-1]
    try:
        row = select_joint(token, joints, f"'{key}' ({dim.name})", first=0)
    except ValueError as error:
        raise CampaignError(
            f"{error}; a campaign dimension counts joints from 0, like "
            "every list index of a scenario key (events and plots count "
            "from 1)") from None
    dim.name = f"{head}[{row}]"


def _check_extremes(scenario: Scenario, dim: Dimension, key: str) -> None:
    """The scenario's own rules (RdacParams, Mismatch, ...) at the ends of
    the range and at every choice."""
    tokens = parse_path(dim.name)
    if tokens[:2] == ["robot", "mismatch"] and len(tokens) > 3 and \
            isinstance(tokens[3], str):
        return  # per-link values: checked by check_dimension
    for value in (dim.range or dim.choices):
        trial = copy.deepcopy(scenario)
        trial._folder = scenario.folder
        try:
            set_value(trial, dim.name, value)
            validate_scenario(trial)
        except (ValueError, KeyError, IndexError, TypeError) as error:
            raise CampaignError(f"'{key}' ({dim.name}): the value {value:g} "
                                f"is not valid for the scenario: {error}"
                                ) from None


def campaign_warnings(campaign: Campaign, scenario: Scenario) -> list[str]:
    """The checks before the run (:func:`rsdac_drake.study.scenarios.design_checks`:
    every controller's stiffness, sampled-loop stability, stability on the
    true arm and torque demand, and the trajectory against the robot's
    limits) once for the whole campaign, not per draw: on the base
    scenario, then at each end of every dimension's range (every choice's
    smallest and largest), one dimension at a time. A check that fails at
    an end but not on the base scenario is reported once, naming the
    dimension and value."""
    def key(check):
        return (check.label, type(check.check).__name__,
                getattr(check.check, "failure", None))
    base = design_checks(scenario)
    messages = [c.message for c in base if c.message]
    seen = {key(c) for c in base if c.message}
    for dim in campaign.dimensions:
        ends = dim.range or [min(dim.choices), max(dim.choices)]
        for value in dict.fromkeys(ends):
            trial = copy.deepcopy(scenario)
            trial._folder = scenario.folder
            set_value(trial, dim.name, value)
            try:
                found = design_checks(trial)
            except ScenarioError as error:
                raise CampaignError(f"at {dim.name} = {value:g} (an end of"
                                    f" the campaign's range): {error}"
                                    ) from None
            for check in found:
                if check.message and key(check) not in seen:
                    seen.add(key(check))
                    messages.append(f"at {dim.name} = {value:g} (an end of "
                                    f"the campaign's range): "
                                    f"{check.message}")
    return messages


def _link_names(plant) -> list[str]:
    bodies = [plant.get_body(BodyIndex(i)) for i in range(plant.num_bodies())]
    return [body.name() for body in bodies if not plant.IsAnchored(body)]


def check_dimension(scenario: Scenario, dim: Dimension, key: str, n: int,
                    true_plant) -> None:
    """Raises CampaignError if ``dim`` is malformed or names something the
    scenario cannot vary; expands a one-value per-joint list of the
    scenario to n values when ``dim`` names one joint of it."""
    def fail(message):
        raise CampaignError(f"'{key}' ({dim.name or 'no name'}): {message}")
    if bool(dim.range) == bool(dim.choices):
        fail("give either 'range: [lo, hi]' or 'choices: [...]'")
    if dim.range:
        if len(dim.range) != 2 or not all(map(math.isfinite, dim.range)):
            fail(f"'range' must be two finite numbers [lo, hi]; got "
                 f"{dim.range}")
        lo, hi = dim.range
        if lo > hi:
            fail(f"lo > hi in range {dim.range}; write [lo, hi] with lo <= "
                 "hi")
        if dim.log and lo <= 0:
            fail(f"a log range needs lo > 0; got {dim.range}")
    elif not all(map(math.isfinite, dim.choices)):
        fail(f"'choices' must be finite numbers; got {dim.choices}")
    try:
        tokens = parse_path(dim.name)
    except ValueError as error:
        fail(str(error))
    if tokens[:2] == ["robot", "mismatch"]:
        _check_mismatch(tokens, dim, n, true_plant, fail)
        return
    if tokens[0] == "initial_error":
        if len(tokens) > 2 or (len(tokens) == 2 and not (
                isinstance(tokens[1], int) and tokens[1] < n)):
            fail(f"name one joint as initial_error[k] (k = 0..{n - 1}: a "
                 "campaign dimension counts joints from 0) or "
                 "initial_error[JOINT_NAME], or all as initial_error")
        if len(tokens) == 2:
            scenario.initial_error = list(_expand(scenario.initial_error or
                                                  [0.0], n, fail))
        return
    # Any other numeric scenario field.
    target = scenario
    where = ""
    for i, token in enumerate(tokens):
        last = i == len(tokens) - 1
        if isinstance(target, list):
            if isinstance(token, int):
                if last and all(isinstance(v, (int, float)) for v in target):
                    if len(target) == 1 and n > 1 and token < n:
                        target[:] = _expand(target, n, fail)
                    if token >= len(target):
                        fail(f"{where} has {len(target)} values; index "
                             f"{token} is out of range")
                    return
                if token >= len(target):
                    fail(f"{where} has {len(target)} entries; the base "
                         f"scenario cannot vary [{token}]")
                target = target[token]
            else:
                found = [c for c in target if getattr(c, "label", None)
                         == token]
                if not found:
                    fail(f"{where} has no entry labelled '{token}'")
                target = found[0]
            where += f"[{token}]"
            continue
        if dataclasses.is_dataclass(target):
            fields = [f.name for f in dataclasses.fields(target)]
        elif hasattr(type(target), "__fields__"):  # a Drake config struct
            fields = [f.name for f in type(target).__fields__]
        else:
            fields = []
        if isinstance(token, int) or not fields:
            fail(f"'{where}' has no part "
                 f"{f'[{token}]' if isinstance(token, int) else token}")
        if token not in fields:
            fail(f"unknown dimension: '{where + '.' if where else ''}{token}'"
                 f" is not a key of {type(target).__name__}; valid keys: "
                 f"{', '.join(fields)}")
        value = getattr(target, token)
        where += ("." if where else "") + token
        if value is None:
            fail(f"the base scenario has no '{where}' to vary (it is not "
                 "set); set it in the scenario first")
        if last:
            if isinstance(value, bool) or not (
                    isinstance(value, (int, float)) or (
                        isinstance(value, list) and value and all(
                            isinstance(v, (int, float)) for v in value))):
                fail(f"'{where}' is not a number or a list of numbers; the "
                     "base scenario cannot vary it")
            return
        target = value
    fail("names nothing")  # pragma: no cover


def _expand(values, n, fail):
    if len(values) == 1:
        return [float(values[0])] * n
    if len(values) != n:
        fail(f"the scenario's list has {len(values)} values, not 1 or {n}")
    return [float(v) for v in values]


def _check_mismatch(tokens, dim, n, plant, fail):
    fields = [f.name for f in dataclasses.fields(Mismatch)]
    if len(tokens) < 3 or tokens[2] not in fields:
        fail(f"unknown dimension: robot.mismatch has the keys "
             f"{', '.join(fields)}")
    field, rest = tokens[2], tokens[3:]
    links = _link_names(plant)
    if field == "mass_scale":
        if len(rest) > 1 or (rest and rest[0] not in links):
            fail(f"robot.mismatch.mass_scale takes no index or one link name"
                 f" of the true model: {', '.join(links)}")
        if dim.range and dim.range[0] <= 0 or dim.choices and min(
                dim.choices) <= 0:
            fail("a mass scale must be > 0")
    elif field == "com_offset":
        ok = (len(rest) == 1 and rest[0] in (0, 1, 2)) or (
            len(rest) == 2 and rest[0] in links and rest[1] in (0, 1, 2))
        if not ok:
            fail(f"robot.mismatch.com_offset is a 3-vector: name an axis, "
                 f"com_offset[k] with k in 0, 1, 2 (every link), or "
                 f"com_offset[LINK][k] with LINK one of {', '.join(links)}")
    elif field in ("payload_mass", "payload_radius", "joint_damping"):
        if rest:
            fail(f"robot.mismatch.{field} takes no index")
        lo = dim.range[0] if dim.range else min(dim.choices)
        if lo < 0 or (field == "payload_radius" and lo <= 0):
            fail(f"robot.mismatch.{field} must be "
                 f"{'> 0' if field == 'payload_radius' else '>= 0'}")
    elif field == "payload_offset":
        if len(rest) != 1 or rest[0] not in (0, 1, 2):
            fail("robot.mismatch.payload_offset is a 3-vector: name an axis"
                 " k in 0, 1, 2")
    else:
        fail(f"robot.mismatch.{field} is not a number the campaign can "
             "vary")


# ---- sampling ------------------------------------------------------------------
def unit_samples(campaign: Campaign) -> np.ndarray:
    """(draws, dimensions) points in [0, 1): row i depends only on (seed,
    i) for ``sobol`` (a scrambled Sobol sequence, a prefix of the same
    sequence for any ``draws``) and ``random`` (numpy's generator seeded
    with [seed, i]); ``lhs`` stratifies over all ``draws`` rows."""
    from scipy.stats import qmc
    d, n = len(campaign.dimensions), campaign.draws
    if campaign.sampler == "random":
        return np.array([np.random.default_rng([campaign.seed, i]).random(d)
                         for i in range(n)])
    if campaign.sampler == "lhs":
        return qmc.LatinHypercube(d, rng=campaign.seed).random(n)
    with warnings.catch_warnings():
        # Sobol's balance needs a power of 2; other counts still work.
        warnings.simplefilter("ignore", UserWarning)
        return qmc.Sobol(d, scramble=True, rng=campaign.seed).random(n)


def dimension_value(dim: Dimension, u: float) -> float:
    """The value of ``dim`` at the unit coordinate u ∈ [0, 1)."""
    if dim.choices:
        k = len(dim.choices)
        return float(dim.choices[min(int(u * k), k - 1)])
    lo, hi = dim.range
    if dim.log:
        return float(lo * (hi / lo) ** u)
    return float(lo + u * (hi - lo))


def draw_values(campaign: Campaign) -> list[dict]:
    """Every draw's {dimension name: value}, in draw order."""
    units = unit_samples(campaign)
    return [{dim.name: dimension_value(dim, u) for dim, u in
             zip(campaign.dimensions, row)} for row in units]


# ---- the results folder ---------------------------------------------------------
def _resolved_texts(campaign: Campaign, scenario: Scenario) -> tuple[str, str]:
    plain = dataclasses.replace(campaign, scenario="scenario.yaml",
                                duration=0.0, log_period=0.0,
                                settle_time=None,
                                controllers=[c.label for c in
                                             scenario.controllers])
    return yaml_dump_typed(plain), yaml_dump_typed(scenario)


def _fingerprint(texts) -> str:
    return hashlib.sha256("\n---\n".join(texts).encode()).hexdigest()


def prepare_folder(out, texts, *, resume: bool, force: bool) -> Path:
    """Creates or checks the results folder, by the rule ``run`` follows too
    (:func:`rsdac_drake.study.folders.check_output_folder`); raises
    :class:`CampaignError` (before anything runs, nothing touched) when it
    exists and neither ``--resume`` nor ``--force`` applies, when it is not
    a campaign results folder, when ``--force`` finds files this program did
    not write there, or when ``--resume`` finds another campaign there."""
    try:
        out = check_output_folder(out, force, kind=CAMPAIGN_FOLDER,
                                  resume=resume)
    except OutputFolderError as error:
        raise CampaignError(str(error)) from None
    fingerprint = _fingerprint(texts)
    manifest = read_manifest(out, CAMPAIGN_FOLDER) if out.is_dir() else None
    if manifest is not None and resume:
        if manifest.get("fingerprint") != fingerprint:
            raise CampaignError(
                f"{out} holds a different campaign (its campaign.yaml or"
                " scenario.yaml differ from this one); --resume needs "
                "the same campaign. Use another --out, or --force to "
                "start over")
        return out
    if manifest is not None:  # --force, and every file in it is ours
        remove_our_files(out, CAMPAIGN_FOLDER)
    out.mkdir(parents=True, exist_ok=True)
    out.chmod(0o777 & ~umask())
    atomic_text(out / "campaign.yaml", texts[0])
    atomic_text(out / "scenario.yaml", texts[1])
    write_manifest(out, CAMPAIGN_FOLDER, ["campaign.yaml", "scenario.yaml"],
                   version=2, fingerprint=fingerprint)
    return out


def table_columns(campaign: Campaign) -> list[str]:
    """The columns of runs.parquet / runs.csv, in order."""
    return (["draw"] + [d.name for d in campaign.dimensions]
            + ["controller", "status", "reason", "diverged"]
            + [k for k in METRIC_KEYS if k != "diverged"]
            + ["certificate_verdict", "certificate_holds",
               "certificate_max_ratio",
               "certificate_e_ball", "steps", "integrator", "simulated_time",
               "wall_time",
               "task_time", "cpu_time", "worker_pid", "error"])


def make_table(campaign: Campaign, rows: list[dict], order: list[str]):
    """A pandas DataFrame of ``rows``, sorted by draw then controller
    order, with fixed columns and dtypes."""
    import pandas as pd
    columns = table_columns(campaign)
    frame = pd.DataFrame([{c: row.get(c) for c in columns} for row in rows],
                         columns=columns)
    rank = {label: i for i, label in enumerate(order)}
    frame["_rank"] = frame["controller"].map(rank)
    frame = frame.sort_values(["draw", "_rank"], kind="stable").drop(
        columns="_rank").reset_index(drop=True)
    text = ("controller", "status", "reason", "error",
            "certificate_verdict", "integrator")
    for column in columns:
        if column in text:
            frame[column] = frame[column].fillna("").astype(str)
        elif column in ("draw", "steps", "worker_pid"):
            frame[column] = frame[column].astype("Int64")
        elif column in ("diverged", "certificate_holds"):
            frame[column] = frame[column].astype("boolean")
        else:
            frame[column] = frame[column].astype("float64")
    return frame


def write_table(out: Path, frame) -> None:
    """runs.parquet then runs.csv, each replaced atomically."""
    register_files(out, CAMPAIGN_FOLDER, ["runs.parquet", "runs.csv"])
    atomic_write(out / "runs.parquet",
                 lambda tmp: frame.to_parquet(tmp, index=False))
    atomic_write(out / "runs.csv",
                 lambda tmp: frame.to_csv(tmp, index=False))


def read_table(out: Path):
    """The rows already in ``out/runs.parquet`` (None if there are none)."""
    import pandas as pd
    path = Path(out) / "runs.parquet"
    return pd.read_parquet(path) if path.is_file() else None


# ---- running ----------------------------------------------------------------------
class CampaignProgress:
    """A tqdm bar on stderr: draws done (all their controllers finished) of
    the campaign's draws, draws per second since the start (a resumed
    campaign's earlier draws not counted in the rate), ETA; silent when
    stderr is not a terminal unless ``always``. Called as ``progress(done,
    total, seconds, done_now)`` (run_campaign), optionally with a
    ``postfix`` shown after the ETA; :meth:`close` ends the line."""

    FORMAT = ("campaign |{bar:30}| {n_fmt}/{total_fmt} draws "
              "{rate_noinv_fmt}  ETA {remaining}{postfix}")
    UNIT = " draws"

    def __init__(self, stream=None, always: bool = False):
        stream = sys.stderr if stream is None else stream
        self._stream = stream
        self._enabled = always or stream.isatty()
        self._bar = None

    def __call__(self, done: int, total: int, elapsed: float,
                 new: int, postfix: str = "") -> None:
        if not self._enabled:
            return
        if self._bar is None:
            # smoothing=0: the rate is the average since the start.
            self._bar = tqdm(total=total, initial=done - new, unit=self.UNIT,
                             file=self._stream, bar_format=self.FORMAT,
                             smoothing=0, mininterval=0.2,
                             dynamic_ncols=True)
        if postfix:
            self._bar.set_postfix_str(postfix, refresh=False)
        if done > self._bar.n:
            self._bar.update(done - self._bar.n)
        if done >= total:
            self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def make_tasks(campaign: Campaign, scenario: Scenario,
               values: list[dict]) -> list[dict]:
    """One plain-data task per (draw, controller), in draw order."""
    text = yaml_dump_typed(scenario)
    context = [d.name for d in campaign.dimensions
               if is_context_dimension(d.name)]
    return [{"scenario": text, "folder": scenario.folder, "draw": i,
             "values": draw, "context_dimensions": context,
             "controller": config.label, "certify": campaign.certify,
             "time_limit": campaign.draw_time_limit}
            for i, draw in enumerate(values)
            for config in scenario.controllers]


def start_client(workers: int | None = None, scheduler: str | None = None):
    """A Dask client: on the cluster at ``scheduler``, else on a new
    LocalCluster of ``workers`` processes (default: the number of cores),
    one thread each, on 127.0.0.1. Returns (client, cluster or None)."""
    from dask.distributed import Client, LocalCluster
    if scheduler:
        try:
            return Client(scheduler, timeout="20s"), None
        except OSError as error:
            raise CampaignError(f"--scheduler {scheduler}: cannot connect "
                                f"({error}); is `dask scheduler` running "
                                "there?") from None
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise CampaignError(f"--workers must be >= 1; got {workers}")
    # Ctrl-C at a terminal reaches every process of its group: the worker
    # processes leave it to this one, which stops the campaign and closes
    # them (run_campaign). They inherit SIGINT ignored while they start;
    # the plugin keeps it so in a worker the nanny restarts later.
    # No dashboard, and the scheduler's HTTP server (health checks) on a
    # free port of 127.0.0.1: with dashboard_address=None Dask would still
    # bind it to 8787 (and warn when another cluster holds that port).
    with _sigint_ignored():
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                               processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0",
                               scheduler_kwargs={"dashboard": False},
                               silence_logs=logging.ERROR)
    client = Client(cluster)
    client.register_plugin(_ignore_interrupts())
    return client, cluster


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored in this process (main thread only) for the block."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _ignore_interrupts():
    """A Dask worker plugin: its worker process ignores SIGINT. (Made here,
    so that importing this module does not import Dask.)"""
    from distributed import WorkerPlugin

    class IgnoreInterrupts(WorkerPlugin):
        name = "rsdac-drake-ignore-sigint"

        def setup(self, worker):
            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGINT, signal.SIG_IGN)
    return IgnoreInterrupts()


def run_campaign(campaign: Campaign, scenario: Scenario, out, *,
                 client=None, workers: int | None = None,
                 scheduler: str | None = None, resume: bool = False,
                 force: bool = False, progress=None, on_row=None,
                 batch_seconds: float = 5.0, timeout: float | None = None,
                 report: bool = True, warn=None):
    """Runs the campaign on Dask and writes the results folder ``out``.

    Args:
        client: a ``dask.distributed.Client`` to use (else one is started,
            see :func:`start_client`, and closed at the end).
        resume: finish the campaign already in ``out`` (its finished rows
            are kept, only the missing (draw, controller) runs are sent).
        force: replace ``out`` if it is a campaign results folder.
        progress: ``progress(draws_done, draws, seconds, draws_done_now)``,
            once before the first run is sent and after each row; its
            ``close()``, if it has one, at the end (an interruption too).
        on_row: called with each row as it arrives (tests use it to
            interrupt or to kill a worker).
        batch_seconds: the table is rewritten (atomically) at most this
            often while rows arrive, and at the end or on an interruption.
        timeout: seconds after which an unfinished campaign stops
            (TimeoutError), its rows so far written (None: no limit).
        report: write summary.md and the plots at the end.
        warn: called with each message of :func:`campaign_warnings`, once
            before the draws (default: a Python ``RuntimeWarning``).

    Returns the table (a pandas DataFrame). An interruption (Ctrl-C, an
    exception from ``on_row``) writes the rows so far and re-raises.
    """
    from dask.distributed import as_completed
    for message in campaign_warnings(campaign, scenario):
        if warn is None:
            warnings.warn(message, RuntimeWarning, stacklevel=2)
        else:
            warn(message)
    texts = _resolved_texts(campaign, scenario)
    out = prepare_folder(out, texts, resume=resume, force=force)
    order = [c.label for c in scenario.controllers]
    tasks = make_tasks(campaign, scenario, draw_values(campaign))
    previous = read_table(out) if resume else None
    rows = [] if previous is None else _frame_rows(previous)
    done = {(int(r["draw"]), r["controller"]) for r in rows}
    todo = [t for t in tasks if (t["draw"], t["controller"]) not in done]
    per_draw = {}
    for row in rows:
        per_draw[row["draw"]] = per_draw.get(row["draw"], 0) + 1
    complete = sum(1 for count in per_draw.values() if count == len(order))
    initial_complete = complete
    own = client is None
    cluster = None
    if own and todo:
        client, cluster = start_client(workers, scheduler)
    start = time.perf_counter()
    last_write = start
    dirty = False
    futures = []
    try:
        if progress is not None:
            progress(complete, campaign.draws, 0.0, 0)
        if todo:
            token = uuid.uuid4().hex[:10]
            futures = [client.submit(
                run_task, task, pure=False, retries=0,
                key=f"rsdac-campaign-{token}-{task['draw']}-"
                f"{task['controller']}") for task in todo]
            task_of = {f.key: t for f, t in zip(futures, todo)}
            for future in as_completed(futures, timeout=timeout):
                try:
                    row = future.result()
                except Exception as error:  # e.g. KilledWorker
                    task = task_of[future.key]
                    row = {"draw": task["draw"],
                           "controller": task["controller"],
                           **task["values"], "status": "error",
                           "reason": f"{type(error).__name__}: {error}"}
                pair = (int(row["draw"]), row["controller"])
                if pair in done:  # never twice, whatever Dask does
                    continue
                done.add(pair)
                rows.append(row)
                dirty = True
                per_draw[pair[0]] = per_draw.get(pair[0], 0) + 1
                if per_draw[pair[0]] == len(order):
                    complete += 1
                if progress is not None:
                    progress(complete, campaign.draws,
                             time.perf_counter() - start,
                             complete - initial_complete)
                if on_row is not None:
                    on_row(row)
                if time.perf_counter() - last_write >= batch_seconds:
                    write_table(out, make_table(campaign, rows, order))
                    last_write, dirty = time.perf_counter(), False
    finally:
        getattr(progress, "close", lambda: None)()
        if dirty or not (out / "runs.parquet").is_file():
            write_table(out, make_table(campaign, rows, order))
        for future in futures:
            if not future.done():
                future.cancel()
        if own and client is not None:
            client.close()
            if cluster is not None:
                cluster.close()
    frame = make_table(campaign, rows, order)
    if report:
        from .campaign_report import write_report
        write_report(out, campaign, scenario, frame)
    return frame


def _frame_rows(frame) -> list[dict]:
    rows = []
    for record in frame.to_dict("records"):
        rows.append({k: (None if _is_missing(v) else v)
                     for k, v in record.items()})
    return rows


def _is_missing(value) -> bool:
    import pandas as pd
    try:
        return bool(pd.isna(value))
    except (TypeError, ValueError):
        return False


def main(args) -> int:
    """The ``rsdac-drake campaign`` verb (``args`` from :mod:`argparse`)."""
    campaign, scenario = load_campaign(args.campaign)
    draws = getattr(args, "draws", None)
    if draws is not None:
        if draws < 1:
            raise CampaignError(f"--draws must be >= 1; got {draws}")
        campaign.draws = draws
    name = Path(args.campaign).stem
    out = Path(args.out) if args.out else Path("results") / name
    if args.workers is not None and args.workers < 1:
        raise CampaignError(f"--workers must be >= 1; got {args.workers}")
    try:
        frame = run_campaign(campaign, scenario, out, workers=args.workers,
                             scheduler=args.scheduler, resume=args.resume,
                             force=args.force, progress=CampaignProgress(),
                             warn=print_warning)
    except KeyboardInterrupt:
        done = read_table(out)
        print(f"interrupted: {0 if done is None else len(done)} runs are "
              f"in {out}/runs.parquet; run the same command with --resume "
              "to finish", file=sys.stderr)
        return 130
    print((out / "summary.md").read_text(encoding="utf-8"))
    print(f"wrote {out}/ ({len(frame)} runs)")
    return 0
