"""Tuning: every controller's gains tuned over a campaign's uncertainty box
with the same budget, by Optuna, the runs on Dask (docs/tuning.md).

A tune file (YAML, loaded strictly like a campaign file into :class:`Tune`)
names a campaign (its box, sampler and seed), ``draws`` per trial (the same
draws for every trial and every controller: common random numbers),
``validation_draws`` (held out, drawn with another seed), ``trials`` per
controller and the controllers to tune, each with a search space (default:
:func:`default_space` for its kind). :func:`run_tune` keeps one Optuna study
per controller (TPE, seeded) in ``DIR/study.db`` (or any Optuna storage URL)
and evaluates each trial, its gains applied to the controller's config, on
every draw through :func:`rsdac_drake.study.campaign_worker.run_task`, in rounds of
ask-and-tell. The results folder holds:

- ``study.db``: the studies (``--resume`` continues them);
- ``trials.parquet``: one row per (controller, trial, draw);
- ``validation.parquet``: the shipped and the tuned gains of every
  controller on the held-out draws;
- ``best/<label>.yaml``: a scenario with the tuned gains (``rsdac-drake run``
  and ``compare`` accept it as is);
- ``summary.md`` and ``history_<label>.png``;
- ``tune.yaml``, ``scenario.yaml`` and ``tune-manifest.json``.

Determinism. A trial's gains depend only on its study's earlier, finished
trials and on (seed, controller, its place in the budget): the sampler is
re-seeded for every ask, and a round asks ``batch`` trials per controller
before telling any. So the studies do not depend on the number of workers,
and a study resumed after an interruption (its unfinished trials, RUNNING
or FAIL, re-run alone with their own gains) has the finished trials an
uninterrupted run makes.
"""


import copy
import dataclasses
import hashlib
import math
import re
import sys
import uuid
import warnings
from pathlib import Path
from types import SimpleNamespace
from typing import List, Optional

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from .campaign import (CampaignError, CampaignProgress, _check_extremes,
                       _fingerprint, _frame_rows, campaigns_path, draw_values,
                       load_campaign, load_strict, start_client)
from .campaign_worker import is_context_dimension, run_task, set_value
from .folders import (TUNE_FOLDER, OutputFolderError, atomic_text,
                      atomic_write, check_output_folder, read_manifest,
                      register_files, remove_our_files, umask,
                      write_manifest)
from ..analysis.metrics import METRIC_KEYS
from .scenarios import Scenario


class TuneError(CampaignError):
    """A tune file or tune results folder that cannot be used; the message
    says why and what is valid."""


# ---- the schema ---------------------------------------------------------------
@dataclasses.dataclass
class SearchParameter:
    """One tuned gain: ``name`` a key of the controller's config
    (``gains.mu``, ``slotine_li.gamma``, ``sliding_bound[0]``, ...; see
    :func:`tunable_names`), ``range: [lo, hi]`` with lo < hi, ``log: true``
    for a log-uniform search (lo > 0)."""

    name: str = ""
    range: List[float] = dataclasses.field(default_factory=list)
    log: bool = False


@dataclasses.dataclass
class TunedController:
    """A controller of the campaign to tune (by its label) and its search
    space (empty: :func:`default_space` of its kind)."""

    label: str = ""
    space: List[SearchParameter] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class Objective:
    """The ``quantile`` over the draws of a per-draw ``metric`` (a key of
    docs/metrics.md); a diverged, faulted or timed-out draw counts as +inf.
    ``energy: true`` adds a second objective, the same quantile of
    ∫‖T‖² dt (a Pareto front)."""

    metric: str = "rms_error"
    quantile: float = 0.9
    energy: bool = False


@dataclasses.dataclass
class Constraints:
    """Per-draw pass/fail checks: ``peak_torque`` (peak |T_i| within the true
    robot's effort limits), ``torque_energy`` (∫‖T‖² dt at most this, N² m²
    s; 0: no budget), ``torque_variation`` (the torque's total variation
    Σ_k Σ_i |ΔT_i| at most this, N m; 0: no budget), ``sampling`` (a
    sampled controller's loop, or a continuous one on a discrete plant,
    inside its stable region at that rate: :func:`sampled_loop_ok`). A
    trial failing one on any draw is infeasible."""

    peak_torque: bool = True
    torque_energy: float = 0.0
    torque_variation: float = 0.0
    sampling: bool = True


@dataclasses.dataclass
class Tune:
    """A tuning study (docs/tuning.md)."""

    description: str = ""
    campaign: str = ""
    draws: int = 0
    validation_draws: int = 0
    validation_seed: Optional[int] = None
    seed: int = 0
    sampler: str = "tpe"
    population: int = 0
    pruner: str = "none"
    prune_every: int = 0
    prune_startup: int = 5
    trials: int = 0
    batch: int = 1
    draw_time_limit: float = 0.0
    controllers: List[TunedController] = dataclasses.field(
        default_factory=list)
    objective: Objective = dataclasses.field(default_factory=Objective)
    constraints: Constraints = dataclasses.field(default_factory=Constraints)


# ---- search spaces --------------------------------------------------------------
DECADE = 10.0
"""A relative default range is [v / DECADE, v · DECADE] (log-uniform) about
the scenario's own value v of the gain."""

_POLES = ("gains.mu", "gains.k_a")
_OWN_GAINS = ("kp", "kd")
"""The gains of idc and pd_gravity themselves; their default range is
[g / DECADE, g · DECADE] about g, the geometric mean over the joints of the
gains the scenario runs them with (its own, else the matched-pole ones)."""
_RELATIVE = {
    "rdac": _POLES + ("gains.lambda_r", "gains.lambda_u", "gains.omega_r",
                      "gains.omega_u", "gains.xi_alpha"),
    "rdac_nominal": _POLES,
    "idc": (),
    "pd_gravity": (),
    "sliding_mode": _POLES + ("sliding_bound[0]",),
    "slotine_li": _POLES + ("slotine_li.gamma",),
    "slotine_li_desired": _POLES + ("slotine_li.gamma",),
}
_ABSOLUTE = {
    "sliding_mode": {"sliding_boundary_layer": ([1e-3, 0.3], True)},
    "slotine_li": {"slotine_li.sigma": ([0.0, 1.0], False)},
    "slotine_li_desired": {"slotine_li.sigma": ([0.0, 1.0], False)},
}
_EXTRA = {"rdac": ("gains.xi_beta",),
          "idc": _POLES, "pd_gravity": _POLES,
          "slotine_li": ("slotine_li.box",),
          "slotine_li_desired": ("slotine_li.box",)}


def tunable_names(config) -> list[str]:
    """The config keys a controller of ``config.kind`` reads and a tune file
    may search over (its ``sliding_bound[k]``, k < the list's length)."""
    names = list(_RELATIVE[config.kind]) + list(_ABSOLUTE.get(config.kind,
                                                              {}))
    if config.kind in ("idc", "pd_gravity"):
        names += list(_OWN_GAINS)
    names += list(_EXTRA.get(config.kind, ()))
    if config.kind == "sliding_mode":
        names += [f"sliding_bound[{k}]"
                  for k in range(1, len(config.sliding_bound))]
    return names


def config_value(config, name: str) -> float:
    """The value of the config key ``name`` (``gains.mu``,
    ``sliding_bound[0]``); a list's value when it holds one (``kp``), else
    NaN (none given: the matched-pole gains; or one per joint)."""
    head, _, index = name.partition("[")
    target = config
    for part in head.split("."):
        target = getattr(target, part)
    if index:
        target = target[int(index.rstrip("]"))]
    if isinstance(target, list):
        return float(target[0]) if len(target) == 1 else math.nan
    return float(target)


def default_space(config, scenario=None) -> list[SearchParameter]:
    """The default search space of a controller: every gain its kind reads,
    log-uniform over [v / 10, 10 v] about the scenario's value v (these
    gains span decades), and the absolute ranges of :data:`_ABSOLUTE` (the
    sliding-mode boundary layer ε ∈ [1e-3, 0.3], log; the Slotine-Li σ-leak
    ∈ [0, 1]). idc and pd_gravity search their own kp, kd (one value for
    every joint) about the geometric mean of the per-joint gains
    ``scenario`` runs them with (:data:`_OWN_GAINS`)."""
    space = []
    if config.kind in ("idc", "pd_gravity"):
        from .scenarios import baseline_joint_gains
        for name, gains in zip(_OWN_GAINS,
                               baseline_joint_gains(scenario, config)):
            value = float(np.exp(np.mean(np.log(gains))))
            space.append(SearchParameter(name, [value / DECADE,
                                                value * DECADE], True))
    for name in _RELATIVE[config.kind]:
        value = config_value(config, name)
        space.append(SearchParameter(name, [value / DECADE, value * DECADE],
                                     True))
    for name, (bounds, log) in _ABSOLUTE.get(config.kind, {}).items():
        space.append(SearchParameter(name, list(bounds), log))
    return space


def trial_path(label: str, name: str) -> str:
    """The scenario key path of a controller's tuned gain."""
    return f"controllers[{label}].{name}"


# ---- loading -------------------------------------------------------------------
def tunes_path() -> Path:
    """The folder of the shipped tune files."""
    return campaigns_path().parent / "tune"


def load_tune(source, trials: int | None = None):
    """Loads a tune file (a path or a shipped tune's name): (tune, campaign,
    scenario, spaces), where ``scenario`` holds only the tuned controllers
    (each with gains of its own) and ``spaces`` maps each label to its
    search space. ``trials`` overrides the file's.

    Raises :class:`TuneError` naming the file and key on an unknown key, a
    wrong type, an unknown gain, an empty range, a log range through 0, a
    controller the campaign lacks (and the campaign's own errors), before
    anything runs.
    """
    path, tune = load_strict(source, Tune, tunes_path(), "tune",
                             TuneError)
    if trials is not None:
        tune.trials = trials
    try:
        campaign, scenario, spaces = _resolve(tune, path.parent.resolve())
    except CampaignError as error:
        raise TuneError(f"{path}: {error}") from None
    return tune, campaign, scenario, spaces


def _resolve(tune: Tune, folder: Path):
    def fail(key, message):
        raise TuneError(f"'{key}' {message}")
    if tune.sampler not in SAMPLERS:
        fail("sampler", f"must be one of {', '.join(SAMPLERS)} (tpe: the "
             f"default); got '{tune.sampler}'")
    if tune.sampler == "cmaes" and tune.objective.energy:
        fail("sampler", "cmaes minimizes one objective; with "
             "'objective.energy: true' use tpe or nsga2")
    if tune.sampler == "nsga2" and not tune.objective.energy:
        fail("sampler", "nsga2 is for two objectives: set 'objective.energy:"
             " true' (tracking and ∫‖T‖² dt), or use tpe or cmaes")
    if tune.population < 0 or (tune.population and tune.sampler == "tpe"):
        fail("population", "is the population of cmaes or nsga2 (a whole "
             f"number > 0; 0: the sampler's default); got {tune.population}"
             f" with sampler '{tune.sampler}'")
    if tune.pruner not in PRUNERS:
        fail("pruner", f"must be median or none (the default); got "
             f"'{tune.pruner}'")
    if tune.pruner == "median" and tune.objective.energy:
        fail("pruner", "Optuna prunes single-objective studies only; with "
             "'objective.energy: true' set 'pruner: none' or leave it out")
    for key in ("prune_every", "prune_startup"):
        value = getattr(tune, key)
        if value < 0 or (key == "prune_every" and value > tune.draws > 0):
            what = (f"in [0, draws = {tune.draws}] (0: a quarter of the "
                    "draws)" if key == "prune_every" else ">= 0")
            fail(key, f"must be a whole number {what}; got {value}")
    for key in ("draws", "validation_draws", "trials", "batch"):
        value = getattr(tune, key)
        if value <= 0:
            fail(key, f"must be a whole number > 0; got {value}" + (
                " (or pass --trials N)" if key == "trials" else ""))
    if not (math.isfinite(tune.draw_time_limit) and tune.draw_time_limit >=
            0):
        fail("draw_time_limit", "must be >= 0 (s of CPU time per run; 0: "
             f"the campaign's); got {tune.draw_time_limit}")
    metrics = [k for k in METRIC_KEYS if k != "diverged"]
    if tune.objective.metric not in metrics:
        fail("objective.metric", f"must be one of {', '.join(metrics)}; got "
             f"'{tune.objective.metric}'")
    if not 0.0 < tune.objective.quantile <= 1.0:
        fail("objective.quantile", f"must be in (0, 1]; got "
             f"{tune.objective.quantile}")
    for key, unit in (("torque_energy", "N² m² s"),
                      ("torque_variation", "N m")):
        value = getattr(tune.constraints, key)
        if not (math.isfinite(value) and value >= 0):
            fail(f"constraints.{key}", f"must be >= 0 ({unit}; 0: no "
                 f"budget); got {value}")
    if not tune.campaign:
        fail("campaign", "must name the campaign to tune over (a shipped "
             "campaign's name or a .yaml path)")
    source = Path(tune.campaign)
    if source.suffix and not source.is_absolute():
        source = folder / source
    try:
        campaign, scenario = load_campaign(source if source.suffix
                                           else tune.campaign)
    except CampaignError as error:
        raise TuneError(f"'campaign': {error}") from None
    for dim in campaign.dimensions:
        if dim.name.split(".")[0].split("[")[0] in ("gains", "controllers"):
            fail("campaign", f"varies '{dim.name}', a gain; a tuned "
                 "campaign varies the robot and its uncertainty only (the "
                 "tuner sets the gains): drop that dimension")
    if tune.draw_time_limit:
        campaign.draw_time_limit = tune.draw_time_limit
    if not tune.controllers:
        fail("controllers", "must list at least one controller to tune")
    labels = [c.label for c in scenario.controllers]
    tuned = [c.label for c in tune.controllers]
    for i, label in enumerate(tuned):
        if label not in labels:
            fail(f"controllers[{i}].label", f"'{label}' is not a controller "
                 f"of the campaign; its controllers: {', '.join(labels)}")
        if tuned.count(label) > 1:
            fail(f"controllers[{i}].label", f"'{label}' is tuned twice")
    scenario.controllers = [copy.deepcopy(next(
        c for c in scenario.controllers if c.label == label))
        for label in tuned]
    for config in scenario.controllers:
        if config.gains is None:
            config.gains = copy.deepcopy(scenario.gains)
    spaces = {}
    for i, (entry, config) in enumerate(zip(tune.controllers,
                                            scenario.controllers)):
        valid = tunable_names(config)
        space = entry.space or default_space(config, scenario)
        names = [p.name for p in space]
        for j, parameter in enumerate(space):
            key = (f"controllers[{i}].space[{j}]" if entry.space else
                   f"controllers[{i}] (the default space of {config.kind})")
            _check_parameter(parameter, valid, names, key, config, scenario)
        spaces[config.label] = space
    return campaign, scenario, spaces


def _check_parameter(parameter, valid, names, key, config, scenario):
    def fail(message):
        raise TuneError(f"'{key}' ({parameter.name or 'no name'}): {message}")
    if parameter.name not in valid:
        fail(f"{config.kind} has no gain '{parameter.name}'; it reads "
             f"{', '.join(valid)}")
    if parameter.name in _POLES and config.kind in ("idc", "pd_gravity") \
            and (config.kp or set(_OWN_GAINS) & set(names)):
        fail(f"{config.kind} reads mu and k_a only through the matched-pole "
             "rule for the gains it is not given: search its own kp and kd, "
             "or mu and k_a, not both")
    if names.count(parameter.name) > 1:
        fail("is searched twice")
    bounds = parameter.range
    if len(bounds) != 2 or not all(map(math.isfinite, bounds)):
        fail(f"'range' must be two finite numbers [lo, hi]; got {bounds}")
    lo, hi = bounds
    if not lo < hi:
        fail(f"the range {bounds} is empty; write [lo, hi] with lo < hi")
    if parameter.log and lo <= 0:
        fail(f"a log range needs lo > 0 (log-uniform cannot reach 0); got "
             f"{bounds}: raise lo or set log: false")
    if lo < 0:
        fail(f"gains are >= 0; got {bounds}")
    try:
        _check_extremes(scenario, _dimension(config.label, parameter), key)
    except CampaignError as error:
        raise TuneError(str(error)) from None


def _dimension(label, parameter):
    from .campaign import Dimension
    return Dimension(name=trial_path(label, parameter.name),
                     range=list(parameter.range), log=parameter.log)


# ---- the objective ---------------------------------------------------------------
def quantile(values, q: float) -> float:
    """The q-quantile (linear interpolation) of ``values``, where +inf is
    worse than any finite value: the result is +inf when an interpolated
    neighbour is (numpy's would be NaN between two infinities)."""
    ordered = np.sort(np.asarray(values, dtype=float))
    if ordered.size == 0 or np.any(np.isnan(ordered)):
        raise ValueError(f"quantile: values must be non-empty and not NaN; "
                         f"got {list(values)}")
    position = q * (ordered.size - 1)
    lo, hi = int(math.floor(position)), int(math.ceil(position))
    if math.isinf(ordered[hi]):
        return math.inf
    return float(ordered[lo] + (position - lo) * (ordered[hi] - ordered[lo]))


def draw_value(row: dict, objective: Objective) -> float:
    """One draw's contribution: the metric of a finished run, +inf for a
    diverged, faulted or timed-out one (or a non-finite metric)."""
    value = row.get(objective.metric)
    if row.get("status") != "ok" or row.get("diverged") or value is None:
        return math.inf
    value = float(value)
    return value if math.isfinite(value) else math.inf


def constraint_checks(row: dict, constraints: Constraints) -> dict:
    """{check: passed} of one draw (a run that did not finish passes
    none)."""
    ok = row.get("status") == "ok" and not row.get("diverged")
    checks = {}
    if constraints.peak_torque:
        ratio = row.get("peak_torque_ratio")
        checks["peak_torque_ok"] = bool(ok and ratio is not None
                                        and math.isfinite(ratio)
                                        and ratio <= 1.0)
    for key, budget in (("torque_energy", constraints.torque_energy),
                        ("torque_total_variation",
                         constraints.torque_variation)):
        if budget:
            value = row.get(key)
            checks[f"{key.replace('_total', '')}_ok"] = bool(
                ok and value is not None and math.isfinite(value)
                and value <= budget)
    if constraints.sampling and row.get(SAMPLING) is not None:
        checks[SAMPLING] = bool(row[SAMPLING])
    return checks


SAMPLING = "sampling_ok"
"""The row key of :func:`sampled_loop_ok` (absent for a continuous
controller on a continuous plant)."""


def sampled_loop_ok(scenario: Scenario, label: str) -> bool | None:
    """Whether controller ``label``'s sampled loop is inside its stable
    region at the scenario's rate (the checks before a run,
    :func:`rsdac_drake.study.scenarios.design_checks`): RDAC's
    ``check_sampling`` verdict, a baseline's sampled-loop verdict of
    ``check_loop``; at its ``sample_period``, or at a discrete plant's
    step. None when the loop is not sampled."""
    from ..analysis.prerun_checks import LoopCheck
    from ..analysis.sampling_check import SamplingCheck
    from .scenarios import design_checks
    verdicts = []
    for found in design_checks(scenario, [label]):
        if isinstance(found.check, SamplingCheck):
            verdicts.append(found.check.stable)
        elif isinstance(found.check, LoopCheck) and \
                found.check.sampled_stable is not None:
            verdicts.append(found.check.sampled_stable)
    return all(verdicts) if verdicts else None


def run_tune_task(task: dict) -> dict:
    """:func:`rsdac_drake.study.campaign_worker.run_task`, and with
    ``task["check_sampling"]`` the draw's :func:`sampled_loop_ok` (the
    scenario with the trial's gains and the draw's values) as
    ``sampling_ok`` (False if the check itself raised)."""
    row = run_task(task)
    if task.get("check_sampling"):
        try:
            scenario = yaml_load_typed(schema=Scenario,
                                       data=task["scenario"])
            scenario._folder = task["folder"]
            for name, value in sorted(task["values"].items()):
                set_value(scenario, name, value)
            row[SAMPLING] = sampled_loop_ok(scenario, task["controller"])
        except Exception as error:  # noqa: BLE001 - a failed check fails
            row[SAMPLING] = False
            row["reason"] = (row.get("reason") or "") + (
                f"; sampling check: {type(error).__name__}: {error}")
    return row


def trial_score(rows: list[dict], tune: Tune) -> tuple[float, int]:
    """(objective, number of draws failing a constraint) of one trial."""
    value = quantile([draw_value(r, tune.objective) for r in rows],
                     tune.objective.quantile)
    failures = sum(1 for r in rows if not all(
        constraint_checks(r, tune.constraints).values()))
    return value, failures


def draw_energy(row: dict) -> float:
    """One draw's ∫‖T‖² dt (N² m² s) for the energy objective: +inf for a
    run that did not finish (as :func:`draw_value`)."""
    value = row.get("torque_energy")
    if row.get("status") != "ok" or row.get("diverged") or value is None:
        return math.inf
    value = float(value)
    return value if math.isfinite(value) else math.inf


def trial_energy(rows: list[dict], tune: Tune) -> float:
    """The objective's quantile of :func:`draw_energy` over the draws."""
    return quantile([draw_energy(r) for r in rows], tune.objective.quantile)


def trial_values(rows: list[dict], tune: Tune) -> list[float]:
    """The objectives of one trial: [tracking] (:func:`trial_score`), and
    with ``objective.energy`` :func:`trial_energy`."""
    values = [trial_score(rows, tune)[0]]
    if tune.objective.energy:
        values.append(trial_energy(rows, tune))
    return values


# ---- the studies -----------------------------------------------------------------
def _optuna():
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


CONSTRAINT = "draws_failing_a_constraint"
"""The Optuna constraint of a trial (> 0: infeasible)."""


ENERGY = "energy"
"""The user attribute of every finished trial: :func:`trial_energy`."""


def _failures_of(trial) -> float:
    return float(trial.constraints.get(CONSTRAINT, 0.0))


SAMPLERS = ("tpe", "cmaes", "nsga2")
"""The tune file's ``sampler``: Optuna's TPESampler, CmaEsSampler (one
objective) and NSGAIISampler (two objectives)."""

SAMPLER_NAMES = {"tpe": "TPE", "cmaes": "CMA-ES", "nsga2": "NSGA-II"}

NSGA2_POPULATION = 10
"""NSGA-II's default population (Optuna's 50 is more than most tuning
budgets: a generation per 10 trials lets it select)."""


def _sampler(tune: Tune, index: int, number: int):
    """The sampler of the ``number``-th trial of the budget (failed trials
    not counted) of controller ``index``, seeded by (seed, controller,
    number): TPE, CMA-ES (its mean starts at the centre of the space) or
    NSGA-II. TPE and NSGA-II rank the trials with a
    draw failing a constraint (:data:`CONSTRAINT`) after the feasible
    ones; CMA-ES sees the objective alone. CMA-ES and NSGA-II keep their
    state in the study's trials, so a sampler made anew for every ask
    continues them."""
    optuna = _optuna()
    seed = int.from_bytes(hashlib.sha256(
        f"{tune.seed}/{index}/{number}".encode()).digest()[:4], "little")
    if tune.sampler == "cmaes":
        return optuna.samplers.CmaEsSampler(
            seed=seed, popsize=tune.population or None,
            warn_independent_sampling=False)
    if tune.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(
            population_size=tune.population or NSGA2_POPULATION, seed=seed)
    return optuna.samplers.TPESampler(seed=seed)


def distributions(space) -> dict:
    optuna = _optuna()
    return {p.name: optuna.distributions.FloatDistribution(
        p.range[0], p.range[1], log=p.log) for p in space}


def tracking(trial) -> float:
    """A finished trial's tracking objective (its first value)."""
    return trial.values[0]


def pareto_front(points) -> np.ndarray:
    """The mask of the points (rows of (tracking, energy), +inf allowed)
    that no other point dominates (no worse in both, better in one)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    worse_eq = np.all(p[None, :, :] <= p[:, None, :], axis=2)
    better = np.any(p[None, :, :] < p[:, None, :], axis=2)
    return ~np.any(worse_eq & better, axis=1)


def _finished(study) -> list:
    optuna = _optuna()
    return [t for t in study.get_trials(deepcopy=False)
            if t.state == optuna.trial.TrialState.COMPLETE]


def trial_energy_of(trial) -> float:
    """A finished trial's :func:`trial_energy` (+inf if not recorded)."""
    value = trial.user_attrs.get(ENERGY)
    return math.inf if value is None else float(value)


def front_trials(study) -> list:
    """The Pareto front (:func:`pareto_front`) of (tracking, energy) over
    the finished trials with the fewest draws failing a constraint, in
    order of tracking."""
    done = _finished(study)
    if not done:
        return []
    fewest = min(map(_failures_of, done))
    done = [t for t in done if _failures_of(t) == fewest]
    mask = pareto_front([(tracking(t), trial_energy_of(t)) for t in done])
    return sorted((t for t, keep in zip(done, mask) if keep),
                  key=lambda t: (tracking(t), t.number))


def shipped_trial(study):
    """The finished trial of the shipped gains (None if not in the
    space)."""
    return next((t for t in _finished(study) if t.user_attrs.get("shipped")),
                None)


def best_trial(study):
    """The best finished trial: feasible first (fewest draws failing a
    constraint), then the lowest objective, then the earliest. With two
    objectives: on the front (:func:`front_trials`), the lowest tracking
    objective at no more energy than the shipped gains' trial (else the
    lowest tracking objective)."""
    done = _finished(study)
    if not done:
        return None
    if len(study.directions) == 1:
        return min(done, key=lambda t: (_failures_of(t), tracking(t),
                                        t.number))
    front = front_trials(study)
    shipped = shipped_trial(study)
    if shipped is not None:
        front = [t for t in front if trial_energy_of(t) <=
                 trial_energy_of(shipped)] or front
    return front[0]


def _study_name(fingerprint: str, label: str) -> str:
    return f"rsdac-tune-{fingerprint[:12]}-{label}"


def _check_new_studies(storage: str, names, optuna) -> None:
    """Raises TuneError (before any folder is made) if ``storage`` already
    holds one of the studies: only --resume continues a study."""
    taken = set(optuna.study.get_all_study_names(storage)) & set(names)
    if taken:
        shown = re.sub(r"//([^:/@]+):[^@]*@", r"//\1:***@", storage)
        raise TuneError(f"--storage {shown} already holds the study "
                        f"'{sorted(taken)[0]}' of this tune; pass --resume to "
                        "continue it, or use another storage")


# ---- the results folder ------------------------------------------------------------
def _texts(tune, campaign, scenario, spaces) -> tuple[str, str, str]:
    """The tune as resolved (its spaces explicit), the scenario, and what
    the study depends on (everything but ``trials``)."""
    resolved = dataclasses.replace(
        tune, controllers=[TunedController(label, spaces[label])
                           for label in spaces],
        campaign=str(Path(campaign.folder) / Path(tune.campaign).name)
        if Path(tune.campaign).suffix else tune.campaign)
    text = yaml_dump_typed(resolved)
    scenario_text = yaml_dump_typed(scenario)
    identity = yaml_dump_typed(dataclasses.replace(resolved, trials=0))
    draws = repr(_draws(tune, campaign, False)) + repr(
        _draws(tune, campaign, True))
    return text, scenario_text, _fingerprint([identity, scenario_text,
                                              draws])


def prepare_folder(out, texts, *, resume: bool, force: bool) -> Path:
    """Creates or checks the results folder by the rule every verb follows
    (:func:`rsdac_drake.study.folders.check_output_folder`); ``--resume`` needs
    the same tune (all but its ``trials``)."""
    try:
        out = check_output_folder(out, force, kind=TUNE_FOLDER,
                                  resume=resume)
    except OutputFolderError as error:
        raise TuneError(str(error)) from None
    text, scenario_text, fingerprint = texts
    manifest = read_manifest(out, TUNE_FOLDER) if out.is_dir() else None
    if manifest is not None and resume:
        if manifest.get("fingerprint") != fingerprint:
            raise TuneError(f"{out} holds a different tune (its tune.yaml or "
                            "scenario.yaml differ from this one in more than"
                            " 'trials'); --resume needs the same tune. Use "
                            "another --out, or --force to start over")
        atomic_text(out / "tune.yaml", text)
        return out
    if manifest is not None:
        remove_our_files(out, TUNE_FOLDER)
    out.mkdir(parents=True, exist_ok=True)
    out.chmod(0o777 & ~umask())
    # Listed before they are written: --force can always clean up.
    write_manifest(out, TUNE_FOLDER, ["tune.yaml", "scenario.yaml"],
                   version=1, fingerprint=fingerprint)
    atomic_text(out / "tune.yaml", text)
    atomic_text(out / "scenario.yaml", scenario_text)
    return out


def _draws(tune: Tune, campaign, validation: bool) -> list[dict]:
    seed = campaign.seed
    if validation:
        seed = (tune.validation_seed if tune.validation_seed is not None
                else campaign.seed + 1)
    return draw_values(dataclasses.replace(
        campaign, seed=seed,
        draws=tune.validation_draws if validation else tune.draws))


def _write_parquet(out: Path, name: str, frame) -> None:
    register_files(out, TUNE_FOLDER, [name])
    atomic_write(out / name, lambda tmp: frame.to_parquet(tmp, index=False))


# ---- pruning ---------------------------------------------------------------------
PRUNERS = ("median", "none")


def pruning(tune: Tune) -> bool:
    """Whether trials are pruned: ``pruner: median`` (one objective only:
    Optuna prunes single-objective studies). Off by default: on a small
    box it saved runs but not wall time (docs/tuning.md)."""
    return tune.pruner == "median"


def prune_step(tune: Tune) -> int:
    """Draws per report of a pruned trial (0: no pruning, every draw at
    once): ``prune_every``, by default a quarter of the draws."""
    if not pruning(tune):
        return 0
    return tune.prune_every or max(1, tune.draws // 4)


def _pruner(tune: Tune):
    optuna = _optuna()
    if not pruning(tune):
        return optuna.pruners.NopPruner()
    return optuna.pruners.MedianPruner(n_startup_trials=tune.prune_startup)


def evaluate_trials(evaluate, jobs, draws, step: int, objective: Objective):
    """Runs the trials ``jobs`` ([(label, trial)]) on ``draws``: all at
    once (``step`` 0) or ``step`` draws at a time, in the same order for
    every trial (common random numbers), each trial reporting its running
    objective after each slice (``trial.report``, step = draws done) and
    stopping there if its study's pruner says so. Returns (rows of each
    trial, whether it was pruned)."""
    rows = [[] for _ in jobs]
    pruned = [False] * len(jobs)
    size = step or len(draws)
    for first in range(0, len(draws), size):
        active = [j for j in range(len(jobs)) if not pruned[j]]
        results = evaluate([
            (label, {trial_path(label, k): v
                     for k, v in trial.params.items()},
             draws[first:first + size], first)
            for label, trial in (jobs[j] for j in active)])
        for j, result in zip(active, results):
            rows[j] += result
            if not step or first + size >= len(draws):
                continue
            label, trial = jobs[j]
            value = quantile([draw_value(r, objective) for r in rows[j]],
                             objective.quantile)
            with warnings.catch_warnings():
                # A trial re-run after an interruption reports its steps
                # again, with the same values.
                warnings.filterwarnings("ignore", ".*already reported",
                                        UserWarning)
                trial.report(value, step=len(rows[j]))
            pruned[j] = trial.should_prune()
    return rows, pruned


# ---- running ---------------------------------------------------------------------
class _Evaluator:
    """Runs (gains × draws) tasks on Dask and returns their rows."""

    def __init__(self, client, campaign, scenario, on_row=None,
                 timeout=None):
        self.client = client
        self.text = yaml_dump_typed(scenario)
        self.folder = scenario.folder
        self.context = [d.name for d in campaign.dimensions
                        if is_context_dimension(d.name)]
        self.time_limit = campaign.draw_time_limit
        self.on_row = on_row
        self.timeout = timeout
        self.sampled = set()
        """Labels whose draws get :func:`sampled_loop_ok`."""

    def __call__(self, jobs) -> list[list[dict]]:
        """``jobs``: [(label, {path: value}, draws[, first])], ``first``
        the index of the job's first draw (default 0); returns each job's
        rows in draw order. A task Dask itself lost (a dead worker, twice)
        is a row with status ``error``."""
        from dask.distributed import as_completed
        token = uuid.uuid4().hex[:10]
        tasks, keys = [], []
        for j, (label, gains, draws, *first) in enumerate(jobs):
            first = first[0] if first else 0
            for i, values in enumerate(draws, first):
                tasks.append({"scenario": self.text, "folder": self.folder,
                              "draw": i, "values": {**values, **gains},
                              "context_dimensions": self.context,
                              "controller": label, "certify": False,
                              "time_limit": self.time_limit, "job": j,
                              "slot": i - first,
                              "check_sampling": label in self.sampled})
                keys.append(f"rsdac-tune-{token}-{j}-{i}")
        futures = [self.client.submit(run_tune_task, t, pure=False,
                                      retries=1,
                                      key=k) for t, k in zip(tasks, keys)]
        task_of = {f.key: t for f, t in zip(futures, tasks)}
        results = [[None] * len(job[2]) for job in jobs]
        try:
            for future in as_completed(futures, timeout=self.timeout):
                task = task_of[future.key]
                try:
                    row = future.result()
                except Exception as error:  # e.g. KilledWorker
                    row = {"draw": task["draw"],
                           "controller": task["controller"],
                           **task["values"], "status": "error",
                           "reason": f"{type(error).__name__}: {error}"}
                results[task["job"]][task["slot"]] = row
                if self.on_row is not None:
                    self.on_row(row)
        finally:
            for future in futures:
                if not future.done():
                    future.cancel()
        return results


def _pending(study, optuna) -> list:
    """Trials to (re-)run before any new ask: RUNNING ones (interrupted)
    and FAIL ones not re-run yet (enqueued again with their gains)."""
    trials = study.get_trials(deepcopy=False)
    state = optuna.trial.TrialState
    rerun = {t.user_attrs.get("rerun_of") for t in trials}
    for trial in trials:
        if trial.state == state.FAIL and trial.number not in rerun:
            study.enqueue_trial(trial.params,
                                user_attrs={"rerun_of": trial.number})
    return [t for t in study.get_trials(deepcopy=False)
            if t.state == state.RUNNING]


def shipped_params(scenario, label, space) -> dict | None:
    """The scenario's own gains of controller ``label`` on ``space``
    ({name: value}), None when the space does not hold them."""
    config = next(c for c in scenario.controllers if c.label == label)
    shipped = {p.name: config_value(config, p.name) for p in space}
    if all(p.range[0] <= shipped[p.name] <= p.range[1] for p in space):
        return shipped
    return None


def _enqueue_shipped(study, scenario, label, space) -> None:
    """Trial 0 of every study is the scenario's own gains (when the space
    holds them), so a tuned controller is never worse than the shipped one
    on the tuning draws."""
    shipped = shipped_params(scenario, label, space)
    if shipped is not None:
        study.enqueue_trial(shipped, user_attrs={"shipped": True})


def _done(study, optuna) -> int:
    """Trials finished (complete or pruned)."""
    state = optuna.trial.TrialState
    return sum(1 for t in study.get_trials(deepcopy=False)
               if t.state in (state.COMPLETE, state.PRUNED))


def _counted(study, optuna) -> int:
    """Trials that count toward the budget: finished (complete or pruned),
    running (to be re-run) and waiting."""
    state = optuna.trial.TrialState
    return sum(1 for t in study.get_trials(deepcopy=False)
               if t.state in (state.COMPLETE, state.PRUNED, state.RUNNING,
                              state.WAITING))


def _table(rows):
    import pandas as pd
    frame = pd.DataFrame(rows)
    if frame.empty:
        return frame
    for column in frame.columns:
        if frame[column].dtype == object:
            values = [v for v in frame[column] if v is not None]
            if all(isinstance(v, str) for v in values):
                frame[column] = frame[column].fillna("").astype(str)
            elif all(isinstance(v, (bool, np.bool_)) for v in values):
                frame[column] = frame[column].astype("boolean")
            else:
                frame[column] = pd.to_numeric(frame[column],
                                              errors="coerce")
    return frame


def _trial_rows(label, number, params, rows, tune, values, failures):
    """The table rows of a trial; ``values`` None for a pruned one (its
    ``objective`` NaN: it has no finished value)."""
    scores = {"trial_state": "pruned" if values is None else "complete",
              "objective": math.nan if values is None else values[0],
              "constraint_failures": failures}
    if tune.objective.energy:
        scores["energy_objective"] = values[1]
    return [_entry({"controller": label, "trial": number}, params, row, tune)
            | scores for row in rows]


def _entry(head: dict, params: dict, row: dict, tune) -> dict:
    """A table row: ``head``, the gains (``gain:NAME``), the run's row (its
    gains' long names dropped), its objective value and checks."""
    entry = dict(head)
    entry.update({f"gain:{k}": v for k, v in params.items()})
    entry.update({k: v for k, v in row.items()
                  if not k.startswith("controllers[")
                  and k not in ("controller", "error")})
    entry["draw_value"] = draw_value(row, tune.objective)
    entry.update(constraint_checks(row, tune.constraints))
    return entry


class TuneProgress(CampaignProgress):
    """The campaign's tqdm bar on stderr (:class:`CampaignProgress`) for
    trials: trials finished (complete or pruned) of trials × controllers,
    trials per second since the start (a resumed study's earlier trials not
    counted in the rate), ETA, then per controller its trials finished and
    the best objective so far; silent when stderr is not a terminal unless
    ``always``. Called as ``progress(done, total, best, new)`` (run_tune:
    {label: trials finished}, trials per controller, {label: best
    objective}, trials finished by this run)."""

    FORMAT = ("tune |{bar:30}| {n_fmt}/{total_fmt} trials "
              "{rate_noinv_fmt}  ETA {remaining}{postfix}")
    UNIT = " trials"

    def __call__(self, done: dict, total: int, best: dict,
                 new: int) -> None:
        postfix = "  ".join(f"{label} {done[label]}/{total} (best "
                            f"{best[label]:.4g})" for label in done)
        super().__call__(sum(done.values()), total * len(done), 0.0, new,
                         postfix)


def run_tune(tune: Tune, campaign, scenario, spaces, out, *, client=None,
             workers: int | None = None, scheduler: str | None = None,
             storage: str | None = None, resume: bool = False,
             force: bool = False, progress=None, on_row=None,
             timeout: float | None = None, validate: bool = True) -> dict:
    """Runs the tune (see the module doc) and writes ``out``; returns
    {label: best FrozenTrial}.

    Args:
        client: a ``dask.distributed.Client`` (else one is started,
            :func:`rsdac_drake.study.campaign.start_client`, and closed).
        storage: an Optuna storage URL (default: sqlite ``out/study.db``).
        resume: continue the studies in ``out`` / ``storage``.
        on_row: called with every row as it arrives (tests interrupt
            with it).
        timeout: seconds a round may take (TimeoutError).
        validate: run the held-out validation and write the summary, the
            best scenarios and the plots.
    """
    optuna = _optuna()
    texts = _texts(tune, campaign, scenario, spaces)
    if storage is not None and not resume:
        _check_new_studies(storage, [_study_name(texts[2], label)
                                     for label in spaces], optuna)
    out = prepare_folder(out, texts, resume=resume, force=force)
    if storage is None:
        register_files(out, TUNE_FOLDER, ["study.db"])
        storage = f"sqlite:///{out / 'study.db'}"
    order = list(spaces)
    studies = {}
    for label in order:
        name = _study_name(texts[2], label)
        studies[label] = optuna.create_study(
            study_name=name, storage=storage,
            directions=["minimize"] * (2 if tune.objective.energy else 1),
            pruner=_pruner(tune), load_if_exists=resume)
    draws = _draws(tune, campaign, False)
    previous = None
    if resume and (out / "trials.parquet").is_file():
        import pandas as pd
        previous = pd.read_parquet(out / "trials.parquet")
    table = [] if previous is None else _frame_rows(previous)
    own = client is None
    cluster = None
    if own:
        client, cluster = start_client(workers, scheduler)

    def report_progress():
        done = {label: _done(studies[label], optuna) for label in order}
        best = {label: tracking(best_trial(studies[label]))
                if best_trial(studies[label]) else math.inf
                for label in order}
        if not before:
            before.append(sum(done.values()))
        progress(done, tune.trials, best, sum(done.values()) - before[0])

    before = []
    try:
        if progress is not None:
            report_progress()
        evaluate = _Evaluator(client, campaign, scenario, on_row, timeout)
        if tune.constraints.sampling:
            evaluate.sampled = {c.label for c in scenario.controllers
                                if c.sample_period > 0.0
                                or scenario.robot.time_step > 0.0}
        ran = False
        while True:
            jobs = []  # (label, trial)
            # A study with its budget finished runs nothing more (its
            # unfinished trials wait for a larger --trials).
            short = [label for label in order
                     if _done(studies[label], optuna) < tune.trials]
            pending = {label: _pending(studies[label], optuna)
                       for label in short}
            waiting = {label: sum(1 for t in studies[label].get_trials(
                deepcopy=False) if t.state == optuna.trial.TrialState.WAITING)
                for label in short}
            if any(pending.values()):
                # Re-run the unfinished trials alone: the next asks must see
                # the studies an uninterrupted run had.
                jobs = [(label, optuna.trial.Trial(studies[label],
                                                   t._trial_id))
                        for label in short for t in pending[label]]
            elif any(waiting.values()):
                # Failed trials, enqueued again with their gains: alone too.
                jobs = [(label, studies[label].ask(
                    distributions(spaces[label])))
                    for label in short for _ in range(waiting[label])]
            else:
                for index, label in enumerate(order):
                    study = studies[label]
                    need = tune.trials - _counted(study, optuna)
                    for _ in range(min(tune.batch, max(need, 0))):
                        if not study.get_trials(deepcopy=False):
                            _enqueue_shipped(study, scenario, label,
                                             spaces[label])
                        study.sampler = _sampler(tune, index,
                                                 _counted(study, optuna))
                        jobs.append((label, study.ask(
                            distributions(spaces[label]))))
            if not jobs:
                break
            ran = True
            results, pruned = evaluate_trials(evaluate, jobs, draws,
                                              prune_step(tune),
                                              tune.objective)
            scored = []
            for (label, trial), rows, cut in zip(jobs, results, pruned):
                failures = trial_score(rows, tune)[1]
                values = None if cut else trial_values(rows, tune)
                scored.append((label, trial, values, failures,
                               trial_energy(rows, tune)))
                table = [r for r in table if not (
                    r["controller"] == label and r["trial"] == trial.number)]
                table += _trial_rows(label, trial.number, trial.params, rows,
                                     tune, values, failures)
            _write_parquet(out, "trials.parquet", _table(table))
            for label, trial, values, failures, energy in scored:
                trial.set_constraint(CONSTRAINT, failures)
                with warnings.catch_warnings():
                    # CMA-ES does not read the constraints (docs/tuning.md).
                    warnings.filterwarnings("ignore", "Constraints have "
                                            "been set", UserWarning)
                    if values is None:
                        studies[label].tell(
                            trial, state=optuna.trial.TrialState.PRUNED)
                        continue
                    trial.set_user_attr(ENERGY, energy)
                    studies[label].tell(trial, values)
            if progress is not None:
                report_progress()
        if hasattr(progress, "close"):
            progress.close()  # a budget met by fewer finished trials
        best = {label: best_trial(studies[label]) for label in order}
        stored = None if ran else _stored_validation(out, tune, best)
        if validate and (stored is None or
                         not (out / "summary.md").is_file()):
            validation = stored
            if validation is None:
                validation = _validate(evaluate, tune, campaign, scenario,
                                       spaces, best)
                _write_parquet(out, "validation.parquet",
                               _table(validation))
            write_report(out, tune, campaign, scenario, spaces, studies,
                         best, validation, storage)
    finally:
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
    return best


# ---- validation and the report ---------------------------------------------------
def _validate(evaluate, tune, campaign, scenario, spaces, best) -> list:
    """The shipped and the tuned gains of every controller on the held-out
    draws: one row per (controller, gains, draw)."""
    draws = _draws(tune, campaign, True)
    jobs, tags = [], []
    for label in spaces:
        jobs.append((label, {}, draws))
        tags.append((label, "shipped", {}))
        params = best[label].params if best[label] is not None else {}
        jobs.append((label, {trial_path(label, k): v
                             for k, v in params.items()}, draws))
        tags.append((label, "tuned", params))
    rows = []
    for (label, gains, params), result in zip(tags, evaluate(jobs)):
        rows += [_entry({"controller": label, "gains": gains}, params, row,
                        tune) for row in result]
    return rows


def _stored_validation(out, tune, best) -> list | None:
    """The rows of ``out/validation.parquet`` when they are the validation
    of these best trials (every controller's shipped and tuned gains on
    every held-out draw), else None (to be run)."""
    path = Path(out) / "validation.parquet"
    if not path.is_file():
        return None
    import pandas as pd
    rows = _frame_rows(pd.read_parquet(path))
    for label, trial in best.items():
        params = trial.params if trial is not None else {}
        for gains in ("shipped", "tuned"):
            mine = [r for r in rows if r["controller"] == label
                    and r["gains"] == gains]
            if sorted(r["draw"] for r in mine) != list(
                    range(tune.validation_draws)):
                return None
        if any(r.get(f"gain:{k}") != v for r in rows
               if r["controller"] == label and r["gains"] == "tuned"
               for k, v in params.items()):
            return None
    return rows


def best_scenario(scenario: Scenario, label: str, params: dict) -> Scenario:
    """The scenario with only controller ``label``, its gains ``params``
    ({config key: value})."""
    best = copy.deepcopy(scenario)
    best._folder = scenario.folder
    best.controllers = [c for c in best.controllers if c.label == label]
    for name, value in params.items():
        set_value(best, trial_path(label, name), value)
    return best


def _stats(rows, tune) -> dict:
    values = np.array([r["draw_value"] for r in rows], dtype=float)
    finite = values[np.isfinite(values)]
    energy = [r.get("torque_energy") for r in rows]
    energy = np.array([e for e in energy if e is not None and
                       math.isfinite(e)])
    return {"median": quantile(values, 0.5),
            "q": quantile(values, tune.objective.quantile),
            "max": float(values.max()),
            "energy": float(np.median(energy)) if energy.size else math.nan,
            "diverged": int(values.size - finite.size),
            "failures": sum(1 for r in rows if not all(
                constraint_checks(r, tune.constraints).values()))}


def _g(value) -> str:
    return "inf" if value == math.inf else f"{value:.4g}"


def write_report(out, tune, campaign, scenario, spaces, studies, best,
                 validation, storage) -> None:
    """summary.md, best/<label>.yaml and the plots, each file listed in the
    folder's manifest before it is written (a report that fails part-way
    leaves only listed files: ``--force`` can replace the folder)."""
    out = Path(out)

    def output(name: str) -> Path:
        register_files(out, TUNE_FOLDER, [name])
        return out / name

    (out / "best").mkdir(exist_ok=True)
    for label in spaces:
        if best[label] is None:
            continue
        atomic_text(output(f"best/{label}.yaml"), yaml_dump_typed(
            best_scenario(scenario, label, best[label].params)))
        plot_history(studies[label], label, tune,
                     output(f"history_{label}.png"))
    plot_pareto(studies, scenario, tune, output("pareto.png"))
    plot_importances(studies, spaces, scenario, tune,
                     output("importance.png"))
    for label in spaces:
        plot_validation(validation, label, scenario, tune,
                        output(f"validation_{label}.png"))
    q = tune.objective.quantile
    metric = tune.objective.metric
    checks = []
    if tune.constraints.peak_torque:
        checks.append("peak |T_i| within the true robot's effort limits")
    if tune.constraints.torque_energy:
        checks.append(f"∫‖T‖² dt ≤ {tune.constraints.torque_energy:g} N² m² s")
    if tune.constraints.torque_variation:
        checks.append("torque total variation ≤ "
                      f"{tune.constraints.torque_variation:g} N m")
    sampled = [c.label for c in scenario.controllers
               if c.sample_period > 0.0 or scenario.robot.time_step > 0.0]
    if tune.constraints.sampling and sampled:
        checks.append("the sampled loop stable at its rate (check_sampling;"
                      f" {', '.join(sampled)})")
    validation_seed = (tune.validation_seed if tune.validation_seed is not
                       None else campaign.seed + 1)
    lines = [f"# Tuning: {tune.description or 'tune'}", "",
             f"Every controller had the same budget: {tune.trials} trials "
             f"({SAMPLER_NAMES[tune.sampler]}, seed {tune.seed}, "
             f"{tune.batch} per round), each on the "
             f"same {tune.draws} draws of the campaign's box "
             f"({len(campaign.dimensions)} dimensions, {campaign.sampler}, "
             f"seed {campaign.seed}), with the same limit of "
             f"{campaign.draw_time_limit:g} s of CPU time per draw.", "",
             f"Objective: the {q:g}-quantile over the draws of `{metric}` "
             "(a diverged, faulted or timed-out draw counts as +inf, worse "
             "than any finite value). Constraints, per draw: "
             f"{'; '.join(checks) or 'none'}; a trial failing one on any "
             "draw is infeasible and ranks after every feasible trial.", "",
             f"Validation: {tune.validation_draws} held-out draws (seed "
             f"{validation_seed}), the shipped gains against the tuned ones.",
             "", f"| controller | gains | median {metric} | q{q * 100:g} | "
             "max | median ∫‖T‖² | diverged | constraint failures |",
             "|---|---|---|---|---|---|---|---|"]
    for label in spaces:
        for gains in ("shipped", "tuned"):
            rows = [r for r in validation if r["controller"] == label
                    and r["gains"] == gains]
            if not rows:
                continue
            s = _stats(rows, tune)
            lines.append(f"| {label} | {gains} | {_g(s['median'])} | "
                         f"{_g(s['q'])} | {_g(s['max'])} | "
                         f"{_g(s['energy'])} | {s['diverged']}/{len(rows)} | "
                         f"{s['failures']}/{len(rows)} |")
    lines += ["", "## Tuned gains", "",
              "| controller | gain | range | shipped | tuned |",
              "|---|---|---|---|---|"]
    for label, space in spaces.items():
        config = next(c for c in scenario.controllers if c.label == label)
        trial = best[label]
        for p in space:
            tuned = trial.params.get(p.name) if trial is not None else None
            shipped = config_value(config, p.name)
            lines.append(
                f"| {label} | `{p.name}` | [{p.range[0]:.4g}, "
                f"{p.range[1]:.4g}]{' log' if p.log else ''} | "
                f"{'per joint' if math.isnan(shipped) else f'{shipped:.4g}'}"
                " | "
                f"{'' if tuned is None else f'{tuned:.4g}'} |")
    step = prune_step(tune)
    lines += ["", "## Best trials", "",
              ("Pruning: Optuna's median pruner, every "
               f"{step} draws (a trial whose running objective is worse "
               "than the median of the finished trials' at the same draw, "
               f"after {tune.prune_startup} finished trials, is stopped "
               "there; a pruned trial has no objective and is never the "
               "best)." if step else "Pruning: none (every trial ran on "
               "every draw)."), "",
              "| controller | finished | pruned | best trial | objective | "
              "draws failing a constraint | scenario |",
              "|---|---|---|---|---|---|---|"]
    state = _optuna().trial.TrialState
    for label in spaces:
        trial = best[label]
        if trial is None:
            continue
        trials = studies[label].get_trials(deepcopy=False)
        lines.append(
            f"| {label} | {sum(t.state == state.COMPLETE for t in trials)} |"
            f" {sum(t.state == state.PRUNED for t in trials)} | "
            f"{trial.number} | {_g(tracking(trial))} | "
            f"{int(_failures_of(trial))}/{tune.draws} | best/{label}.yaml |")
    if tune.objective.energy:
        lines += ["", "## Pareto fronts", "",
                  f"Per controller, the trials no other trial beats in both "
                  f"q{q * 100:g} of `{metric}` and q{q * 100:g} of ∫‖T‖² dt "
                  "(among those with the fewest draws failing a constraint; "
                  "pareto.png shows every trial).", "",
                  f"| controller | trial | q{q * 100:g} {metric} | "
                  f"q{q * 100:g} ∫‖T‖² | gains |", "|---|---|---|---|---|"]
        for label in spaces:
            for t in front_trials(studies[label]):
                gains = ", ".join(f"`{k}` {v:.4g}" for k, v in
                                  t.params.items())
                mark = (" (shipped)" if t.user_attrs.get("shipped") else
                        " (best)" if best[label] is not None and
                        t.number == best[label].number else "")
                lines.append(f"| {label} | {t.number}{mark} | "
                             f"{_g(tracking(t))} | "
                             f"{_g(trial_energy_of(t))} | {gains} |")
    where = ("study.db" if storage == f"sqlite:///{out / 'study.db'}"
             else "the --storage URL")
    lines += ["", f"Study storage: {where} (one study per controller; "
              "`--resume` continues them).", ""]
    atomic_text(output("summary.md"), "\n".join(lines))


def _grid(count: int):
    """A figure of ``count`` panels, two per row; (fig, axes list)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cols = min(count, 2)
    rows = -(-count // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4.2 * rows),
                             squeeze=False, layout="constrained")
    for ax in axes.flat[count:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:count])


def _save_figure(fig, path) -> None:
    import matplotlib.pyplot as plt
    atomic_write(Path(path), lambda tmp: fig.savefig(tmp, format="png",
                                                     dpi=100))
    plt.close(fig)


def plot_pareto(studies, scenario, tune: Tune, path) -> None:
    """Per controller, every finished trial at (q of ∫‖T‖² dt, q of the
    tracking metric) on the tuning draws: the infeasible ones hollow, the
    Pareto front (:func:`front_trials`) joined, the shipped gains ★ and the
    best ◆; a trial at +inf is drawn on the top or right edge (▲ / ▸),
    counted in the title."""
    from matplotlib.transforms import blended_transform_factory
    from .plots import kind_colour
    kinds = {c.label: c.kind for c in scenario.controllers}
    fig, axes = _grid(len(studies))
    q = f"q{tune.objective.quantile * 100:g}"
    for ax, (label, study) in zip(axes, studies.items()):
        colour = kind_colour(kinds.get(label, label))
        trials = _finished(study)
        x = np.array([trial_energy_of(t) for t in trials], dtype=float)
        y = np.array([tracking(t) for t in trials], dtype=float)
        ok = np.array([_failures_of(t) == 0 for t in trials], dtype=bool)
        finite = np.isfinite(x) & np.isfinite(y)
        ax.scatter(x[finite & ok], y[finite & ok], color="0.55", s=18,
                   label="trial", zorder=2)
        if np.any(finite & ~ok):
            ax.scatter(x[finite & ~ok], y[finite & ~ok], facecolors="none",
                       edgecolors="0.55", s=18,
                       label="trial failing a constraint", zorder=2)
        front = sorted((t for t in front_trials(study)
                        if math.isfinite(tracking(t)) and
                        math.isfinite(trial_energy_of(t))),
                       key=trial_energy_of)
        if front:
            ax.plot([trial_energy_of(t) for t in front],
                     [tracking(t) for t in front], "o-", color=colour,
                     ms=6, label="Pareto front", zorder=3,
                     drawstyle="steps-post")
        shipped = shipped_trial(study)
        best = best_trial(study)
        for trial, marker, name in ((shipped, "*", "shipped gains"),
                                    (best, "D", "best (best/*.yaml)")):
            if trial is not None and math.isfinite(tracking(trial)) and \
                    math.isfinite(trial_energy_of(trial)):
                ax.scatter([trial_energy_of(trial)], [tracking(trial)],
                           marker=marker, s=150 if marker == "*" else 60,
                           color="gold" if marker == "*" else colour,
                           edgecolors="k", linewidths=0.8, zorder=4,
                           label=name)
        off = int(np.sum(~finite))
        if off:
            top = blended_transform_factory(ax.transData, ax.transAxes)
            right = blended_transform_factory(ax.transAxes, ax.transData)
            for xi, yi in zip(x[~finite], y[~finite]):
                if np.isfinite(xi):
                    ax.plot([xi], [1.0], "^", color="C3", transform=top,
                            clip_on=False)
                elif np.isfinite(yi):
                    ax.plot([1.0], [yi], ">", color="C3", transform=right,
                            clip_on=False)
        shown = np.concatenate([x[finite], y[finite]])
        if shown.size and shown.min() > 0:
            if x[finite].max() / x[finite].min() > 20:
                ax.set_xscale("log")
            if y[finite].max() / y[finite].min() > 20:
                ax.set_yscale("log")
        ax.set_xlabel(f"{q} of ∫‖T‖² dt (N² m² s)")
        ax.set_ylabel(f"{q} of {tune.objective.metric}")
        ax.set_title(f"{label}: {len(trials)} trials" + (
            f", {off} at +inf (▲ top / ▸ right edge: a draw failed)"
            if off else ""), fontsize="medium")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle("Tracking against torque on the tuning draws (lower left "
                 "is better)", fontsize="medium")
    _save_figure(fig, path)


def importances(study) -> dict | None:
    """{gain: importance} of a study's tracking objective (they sum to 1),
    by Optuna's PED-ANOVA evaluator (how much each gain's distribution in
    the best 10 % of the trials differs from all trials': no random forest,
    so no other dependency and the same numbers every time; Optuna's
    fANOVA needs scikit-learn); a trial at +inf counts as the worst finite
    one. None with fewer than two distinct finite trials (nothing to
    explain)."""
    optuna = _optuna()
    done = _finished(study)
    finite = [tracking(t) for t in done if math.isfinite(tracking(t))]
    if len(set(finite)) < 2:
        return None
    worst = max(finite)
    with warnings.catch_warnings():
        # "computes the importances ... to achieve low `target` values":
        # the objective is minimized, as meant.
        warnings.filterwarnings("ignore", ".*low `target` values",
                                UserWarning)
        return optuna.importance.get_param_importances(
            study, evaluator=optuna.importance.PedAnovaImportanceEvaluator(),
            target=lambda t: min(tracking(t), worst))


def plot_importances(studies, spaces, scenario, tune: Tune, path) -> None:
    """Per controller, the importance of each tuned gain for the tracking
    objective (:func:`importances`), as horizontal bars, largest on top."""
    from .plots import kind_colour
    kinds = {c.label: c.kind for c in scenario.controllers}
    fig, axes = _grid(len(studies))
    for ax, (label, study) in zip(axes, studies.items()):
        found = importances(study)
        names = [p.name for p in spaces[label]]
        ax.set_title(f"{label}: {len(_finished(study))} trials",
                     fontsize="medium")
        ax.set_xlim(0.0, 1.0)
        ax.set_xlabel("PED-ANOVA importance for the objective (sums to 1)")
        if found is None:
            ax.text(0.5, 0.5, "fewer than two distinct finite trials:\n"
                    "nothing to rank", ha="center", va="center",
                    transform=ax.transAxes)
            ax.set_yticks([])
            continue
        names.sort(key=lambda n: found.get(n, 0.0))
        values = [found.get(n, 0.0) for n in names]
        ax.barh(range(len(names)), values,
                color=kind_colour(kinds.get(label, label)))
        ax.set_yticks(range(len(names)), [f"`{n}`".strip("`")
                                          for n in names])
        for i, v in enumerate(values):
            ax.text(min(v + 0.02, 0.85), i, f"{v:.2f}", va="center",
                    fontsize="small")
        ax.grid(True, axis="x", alpha=0.3)
    fig.suptitle(f"Which gains mattered: q{tune.objective.quantile * 100:g}"
                 f" of {tune.objective.metric} over the trials",
                 fontsize="medium")
    _save_figure(fig, path)


def validation_figure(validation, label, scenario, tune: Tune):
    """The held-out CDF of RMS ‖e‖ of controller ``label``, tuned (solid)
    against shipped (dashed), by the campaign CDF's rules (a run that did
    not finish at +∞, counted in the legend): a matplotlib Figure, or None
    if there are no rows."""
    import pandas as pd
    from .campaign_report import rms_distribution_figure
    rows = [r for r in validation if r["controller"] == label]
    if not rows:
        return None
    frame = pd.DataFrame(rows)
    frame = pd.concat([frame[frame["gains"] == "tuned"],
                       frame[frame["gains"] == "shipped"]])
    frame["controller"] = label + " " + frame["gains"]
    kind = next(c.kind for c in scenario.controllers if c.label == label)
    # The figure styles its curves by {label: kind}: both curves are kind's.
    shim = SimpleNamespace(controllers=[
        SimpleNamespace(label=name, kind=kind)
        for name in dict.fromkeys(frame["controller"])])
    fig = rms_distribution_figure(shim, frame)
    fig.axes[0].set_title(
        f"{label}{'' if kind == label else f' ({kind})'}: RMS tracking "
        f"error on the {tune.validation_draws} held-out draws, tuned "
        "against shipped\n(a run that did not finish counts at +∞: the "
        "step to 1 is off the right edge)", fontsize="medium")
    return fig


def plot_validation(validation, label, scenario, tune: Tune, path) -> bool:
    """Writes :func:`validation_figure` to ``path``; False if no rows."""
    fig = validation_figure(validation, label, scenario, tune)
    if fig is None:
        return False
    _save_figure(fig, path)
    return True


def plot_history(study, label: str, tune: Tune, path) -> None:
    """The objective of every trial in order, +inf drawn at the top, the
    infeasible ones hollow, and the best feasible so far."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    optuna = _optuna()
    trials = [t for t in study.get_trials(deepcopy=False)
              if t.state == optuna.trial.TrialState.COMPLETE]
    numbers = np.array([t.number for t in trials])
    values = np.array([tracking(t) for t in trials], dtype=float)
    feasible = np.array([_failures_of(t) == 0 for t in trials],
                        dtype=bool)
    finite = values[np.isfinite(values)]
    top = finite.max() * 1.2 if finite.size else 1.0
    shown = np.where(np.isfinite(values), values, top)
    fig, ax = plt.subplots(figsize=(7, 4))
    if trials:
        ax.scatter(numbers[feasible], shown[feasible], color="C0",
                   label="trial (feasible)")
        ax.scatter(numbers[~feasible], shown[~feasible], facecolors="none",
                   edgecolors="C3", label="trial (fails a constraint)")
        best = np.minimum.accumulate(np.where(feasible & np.isfinite(values),
                                              values, np.inf))
        ax.step(numbers, np.where(np.isfinite(best), best, np.nan),
                where="post", color="C1", label="best feasible so far")
        if not np.all(np.isfinite(values)):
            ax.axhline(top, color="0.6", ls=":", lw=1)
            ax.text(numbers.min(), top, " +inf (diverged / failed draw)",
                    va="bottom", fontsize=8, color="0.4")
    from matplotlib.ticker import MaxNLocator
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if finite.size and finite.min() > 0 and top / finite.min() > 20:
        ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel(f"q{tune.objective.quantile * 100:g} of "
                  f"{tune.objective.metric}")
    pruned = sum(t.state == optuna.trial.TrialState.PRUNED
                 for t in study.get_trials(deepcopy=False))
    ax.set_title(f"{label}: optimization history" + (
        f" ({pruned} pruned trials not shown)" if pruned else ""))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    atomic_write(Path(path), lambda tmp: fig.savefig(tmp, format="png",
                                                     dpi=100))
    plt.close(fig)


def main(args) -> int:
    """The ``rsdac-drake tune`` verb (``args`` from :mod:`argparse`)."""
    if args.trials is not None and args.trials < 1:
        raise TuneError(f"--trials must be >= 1; got {args.trials}")
    if args.workers is not None and args.workers < 1:
        raise TuneError(f"--workers must be >= 1; got {args.workers}")
    tune, campaign, scenario, spaces = load_tune(args.tune, args.trials)
    out = Path(args.out) if args.out else Path("results") / Path(
        args.tune).stem
    try:
        run_tune(tune, campaign, scenario, spaces, out,
                 workers=args.workers, scheduler=args.scheduler,
                 storage=args.storage, resume=args.resume, force=args.force,
                 progress=TuneProgress())
    except KeyboardInterrupt:
        print("\ninterrupted: the finished trials are in the study; run "
              "the same command with --resume to continue (the unfinished "
              "trials are re-run)", file=sys.stderr)
        return 130
    print((out / "summary.md").read_text(encoding="utf-8"))
    print(f"wrote {out}/")
    return 0
