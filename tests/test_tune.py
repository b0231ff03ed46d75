"""Tuning (rsdac_drake.study.tune): strict tune files, the robust objective, and a
tiny study (the two-link arm, 0.3 s runs, 2 trials per controller, 2 draws)
on a real LocalCluster on 127.0.0.1: deterministic, worker-count
independent, resumable after an interrupt, its best scenario reproducing its
own numbers through `compare`. Every wait on the cluster is bounded."""

import json
import math
import os
import signal
import textwrap

import numpy as np
import pandas as pd
import pytest
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from pydrake.common.yaml import yaml_dump_typed

from dask_cluster import local_client
from markdown_tables import check_table, tables
from rsdac_drake.study import cli
from rsdac_drake.study import tune as tn
from rsdac_drake.study.campaign_worker import set_value
from rsdac_drake.study.scenarios import load_scenario

distributed = pytest.importorskip("dask.distributed")
optuna = pytest.importorskip("optuna")

TIMEOUT = 120.0  # s per round: a hung cluster fails the test

SCENARIO = """\
description: tiny tune base
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  mismatch: {mass_scale: 1.0, payload_mass: 0.2, payload_offset: [1.0, 0.0, 0.0]}
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
gains: {xi_alpha: 0.1}
controllers:
  - {kind: rdac}
  - {kind: idc}
duration: 0.3
settle_time: 0.1
initial_error: [0.05, -0.05]
log_period: 0.01
"""

CAMPAIGN = """\
scenario: base.yaml
draws: 8
seed: 3
dimensions:
  - {name: robot.mismatch.mass_scale, range: [0.8, 1.2]}
  - {name: uncertainty.friction.viscous, range: [0.0, 1.0]}
controllers: [rdac, idc]
"""

TUNE = """\
description: tiny tune
campaign: box.yaml
draws: 2
validation_draws: 2
seed: 5
trials: 2
controllers:
  - label: rdac
    space:
      - {name: gains.mu, range: [3.0, 30.0], log: true}
      - {name: gains.k_a, range: [5.0, 60.0], log: true}
  - label: idc
    space:
      - {name: gains.mu, range: [3.0, 30.0], log: true}
      - {name: gains.k_a, range: [5.0, 60.0], log: true}
"""


def _files(folder, tune=TUNE):
    (folder / "base.yaml").write_text(SCENARIO, encoding="utf-8")
    (folder / "box.yaml").write_text(CAMPAIGN, encoding="utf-8")
    path = folder / "t.yaml"
    path.write_text(textwrap.dedent(tune), encoding="utf-8")
    return path


def _trials(out, storage=None):
    """Every trial of every study in out/study.db (or ``storage``): (study,
    state, params, value), in trial order."""
    storage = storage or f"sqlite:///{out / 'study.db'}"
    rows = []
    for summary in sorted(optuna.get_all_study_summaries(storage),
                          key=lambda s: s.study_name):
        study = optuna.load_study(study_name=summary.study_name,
                                  storage=storage)
        rows += [(summary.study_name, t.state.name,
                  tuple(sorted(t.params.items())),
                  t.values[0] if t.values else None)
                 for t in study.get_trials()]
    return rows


def _finished(out):
    return [r for r in _trials(out) if r[1] == "COMPLETE"]


def _interrupt_at_row(count):
    """An ``on_row`` that raises KeyboardInterrupt at the count-th row."""
    seen = []

    def interrupt(row):
        seen.append(row)
        if len(seen) == count:
            raise KeyboardInterrupt
    return interrupt


@pytest.fixture(scope="module")
def reference(client2, tmp_path_factory):
    """The tiny tune, run once on the 2-worker cluster."""
    folder = tmp_path_factory.mktemp("tune")
    loaded = tn.load_tune(_files(folder))
    best = tn.run_tune(*loaded, folder / "out", client=client2,
                       timeout=TIMEOUT)
    return folder, loaded, best, folder / "out"


# ---- files ---------------------------------------------------------------------
BAD = [
    (TUNE.replace("trials: 2", "trails: 2"), "trails", "valid keys"),
    (TUNE.replace("draws: 2\n", "draws: two\n", 1), "draws", ""),
    (TUNE.replace("gains.mu, range: [3.0", "gains.muu, range: [3.0", 1),
     "controllers[0].space[0]", "rdac has no gain 'gains.muu'"),
    (TUNE.replace("range: [5.0, 60.0]", "range: [60.0, 60.0]", 1),
     "controllers[0].space[1]", "is empty"),
    (TUNE.replace("range: [3.0, 30.0], log: true", "range: [0.0, 30.0], "
                  "log: true", 1), "controllers[0].space[0]",
     "a log range needs lo > 0"),
    (TUNE.replace("label: idc", "label: sliding_mode"),
     "controllers[1].label", "not a controller of the campaign"),
    (TUNE.replace("label: idc\n    space:\n      - {name: gains.mu",
                  "label: idc\n    space:\n      - {name: gains.lambda_r"),
     "controllers[1].space[0]", "idc has no gain 'gains.lambda_r'"),
    (TUNE.replace("draws: 2\n", "draws: 0\n", 1), "'draws'", "> 0"),
    (TUNE.replace("campaign: box.yaml", "campaign: nobox.yaml"),
     "'campaign'", "not found"),
    (TUNE.replace("label: idc\n    space:\n",
                  "label: idc\n    space:\n      - {name: kp, range: [10.0, "
                  "1000.0], log: true}\n"), "controllers[1].space[1]",
     "search its own kp and kd, or mu and k_a, not both"),
    (TUNE.replace("seed: 5", "seed: 5\nsampler: cma"), "'sampler'",
     "must be one of tpe, cmaes, nsga2"),
    (TUNE.replace("seed: 5", "seed: 5\nsampler: cmaes") +
     "objective: {energy: true}\n", "'sampler'", "cmaes minimizes one"),
    (TUNE.replace("seed: 5", "seed: 5\nsampler: nsga2"), "'sampler'",
     "nsga2 is for two objectives"),
    (TUNE.replace("seed: 5", "seed: 5\npopulation: 4"), "'population'",
     "with sampler 'tpe'"),
    (TUNE.replace("seed: 5", "seed: 5\nsampler: nsga2\npopulation: -1") +
     "objective: {energy: true}\n", "'population'", "got -1"),
    (TUNE.replace("seed: 5", "seed: 5\npruner: mean"), "'pruner'",
     "must be median"),
    (TUNE.replace("seed: 5", "seed: 5\npruner: median") +
     "objective: {energy: true}\n", "'pruner'", "single-objective"),
    (TUNE.replace("seed: 5", "seed: 5\nprune_every: 3"), "'prune_every'",
     "[0, draws = 2]"),
    (TUNE + "constraints: {torque_variation: -1.0}\n",
     "'constraints.torque_variation'", "must be >= 0 (N m"),
]


@pytest.mark.parametrize("text, key, message", BAD)
def test_bad_tune_files_are_refused_before_any_folder(tmp_path, text, key,
                                                      message, capsys):
    path = _files(tmp_path, text)
    with pytest.raises(tn.TuneError) as error:
        tn.load_tune(path)
    text = str(error.value)
    assert str(path) in text and key in text and message in text, text
    out = tmp_path / "out"
    assert cli.main(["tune", str(path), "--out", str(out)]) == 2
    assert "rsdac-drake: error: " in capsys.readouterr().err
    assert not out.exists()


def test_default_spaces_span_a_decade_about_the_scenario(tmp_path):
    """No 'space': every gain the kind reads, log-uniform over
    [v / 10, 10 v] about the scenario's own value."""
    text = TUNE.split("controllers:")[0] + (
        "controllers:\n  - {label: rdac}\n  - {label: idc}\n")
    _, _, scenario, spaces = tn.load_tune(_files(tmp_path, text))
    rdac = {p.name: (p.range, p.log) for p in spaces["rdac"]}
    assert set(rdac) == {"gains.mu", "gains.k_a", "gains.lambda_r",
                         "gains.lambda_u", "gains.omega_r", "gains.omega_u",
                         "gains.xi_alpha"}
    assert rdac["gains.xi_alpha"] == (pytest.approx([0.01, 1.0]), True)
    assert rdac["gains.mu"] == (pytest.approx([1.0, 100.0]), True)
    # idc searches its own kp, kd about the geometric mean over the joints
    # of the matched ones (μ k_a / m_i, μ + k_a / m_i; m_i = M₀(q_d(0))_ii,
    # from Drake's plant here).
    from rsdac_drake.sim.robots import load_plant
    plant = load_plant(scenario.robot.nominal_model)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, [0.3, 0.5])
    m = np.diag(plant.CalcMassMatrix(context))
    idc = {p.name: (p.range, p.log) for p in spaces["idc"]}
    assert list(idc) == ["kp", "kd"]
    for name, matched in (("kp", 10.0 * 20.0 / m), ("kd", 10.0 + 20.0 / m)):
        mean = np.sqrt(np.prod(matched))
        assert idc[name] == (pytest.approx([mean / 10, mean * 10]), True)


# ---- the objective ------------------------------------------------------------
def _row(rms, status="ok", ratio=0.5, energy=1.0):
    return {"status": status, "diverged": status == "diverged",
            "rms_error": rms, "peak_torque_ratio": ratio,
            "torque_energy": energy}


def test_quantile_matches_numpy_and_treats_inf_as_worst():
    values = [0.3, 0.1, 0.7, 0.2, 0.5]
    for q in (0.1, 0.5, 0.9, 1.0):
        assert tn.quantile(values, q) == pytest.approx(np.quantile(values, q))
    # numpy gives NaN between two infinities; worse than finite is inf.
    assert tn.quantile([0.1, math.inf, math.inf], 0.9) == math.inf
    assert tn.quantile([0.1, 0.2, math.inf], 0.5) == pytest.approx(0.2)


def test_a_diverged_draw_makes_a_trial_worse_not_better():
    tune = tn.Tune(objective=tn.Objective("rms_error", 0.9))
    good = [_row(0.01), _row(0.02), _row(0.03)]
    # The same trial with one draw diverged (its last metric was small:
    # dropping or using it would make the trial look better).
    bad = [_row(0.01), _row(0.02), _row(1e-6, "diverged")]
    timed_out = [_row(0.01), _row(0.02), _row(1e-6, "timeout")]
    faulted = [_row(0.01), _row(0.02), _row(None, "error")]
    # q90 of [0.01, 0.02, 0.03] by hand: position 1.8, 0.02 + 0.8 * 0.01.
    assert tn.trial_score(good, tune) == (pytest.approx(0.028), 0)
    for rows in (bad, timed_out, faulted):
        value, failures = tn.trial_score(rows, tune)
        assert value == math.inf and value > tn.trial_score(good, tune)[0]
        assert failures == 1  # a run that did not finish passes no check
    assert tn.trial_score([_row(0.01, ratio=1.2)] * 3, tune)[1] == 3
    tune.constraints.torque_energy = 0.5
    assert tn.trial_score(good, tune)[1] == 3


def test_the_draw_time_limit_is_cpu_time_not_wall_time(tmp_path,
                                                        monkeypatch):
    """draw_time_limit reads the worker's CPU time: a wall clock that jumps
    5 x the limit (a loaded machine) stops nothing, a CPU clock past the
    limit stops the draw, which counts as +inf (worse than any finite
    trial, never dropped); the wall backstop is 10 x the limit."""
    import time
    from types import SimpleNamespace
    from rsdac_drake.study import campaign_worker
    tune, campaign, scenario, spaces = tn.load_tune(_files(tmp_path))
    task = {"scenario": yaml_dump_typed(scenario), "folder": str(tmp_path),
            "draw": 0, "values": {"robot.mismatch.mass_scale": 1.1},
            "context_dimensions": ["robot.mismatch.mass_scale"],
            "controller": "rdac", "certify": False, "time_limit": 60.0}

    def jumping(clock, by):
        """``clock`` + ``by`` s from its third reading on: run_task reads
        each clock once, the run once as it starts (the diagram built and
        cached by the first run), then every check."""
        calls = []

        def read():
            calls.append(None)
            return clock() + (by if len(calls) > 2 else 0.0)
        return read

    real = SimpleNamespace(perf_counter=time.perf_counter,
                           process_time=time.process_time)
    idle = tn.run_tune_task(task)
    assert idle["status"] == "ok", idle["reason"]
    monkeypatch.setattr(campaign_worker, "time", SimpleNamespace(
        perf_counter=jumping(time.perf_counter, 5 * 60.0),
        process_time=time.process_time))
    loaded = tn.run_tune_task(task)
    assert loaded["status"] == "ok", loaded["reason"]
    assert loaded["simulated_time"] == pytest.approx(0.3)
    assert loaded["rms_error"] == idle["rms_error"]
    monkeypatch.setattr(campaign_worker, "time", SimpleNamespace(
        perf_counter=time.perf_counter,
        process_time=jumping(time.process_time, 61.0)))
    slow = tn.run_tune_task(task)
    assert slow["status"] == "timeout" and slow["simulated_time"] < 0.3
    assert "CPU time" in slow["reason"] and "60 s" in slow["reason"]
    value, failures = tn.trial_score([loaded, slow], tune)
    assert value == math.inf and failures == 1
    assert tn.trial_score([loaded, loaded], tune)[0] < value
    monkeypatch.setattr(campaign_worker, "time", real)
    clocks = (time.perf_counter(), time.process_time())
    assert campaign_worker.time_limit_reason(clocks, 60.0) == ""
    hung = (clocks[0] - 601.0, clocks[1])
    assert "10 x the draw_time_limit 60 s" in \
        campaign_worker.time_limit_reason(hung, 60.0)
    assert campaign_worker.time_limit_reason(
        (clocks[0] - 599.0, clocks[1]), 60.0) == ""


def test_progress_is_a_tqdm_bar_of_trials_with_the_best_so_far(
        monkeypatch):
    """The tune's bar: trials finished of trials x controllers, the rate
    since the start (a resumed study's earlier trials not counted), ETA,
    and per controller its trials and best objective; a newline at the
    end; silent off a terminal."""
    import io
    import tqdm.std
    clock = [0.0]
    monkeypatch.setattr(tqdm.std, "time", lambda: clock[0])
    stream = io.StringIO()
    bar = tn.TuneProgress(stream, always=True)
    bar({"rdac": 1, "idc": 1}, 3, {"rdac": 0.02, "idc": math.inf}, 0)
    clock[0] = 10.0
    bar({"rdac": 3, "idc": 2}, 3, {"rdac": 0.0123456, "idc": 0.5}, 3)
    # 3 new trials in 10 s: 0.30 trials/s; 1 left: 3.3 s.
    text = stream.getvalue().split("\r")[-1]
    assert text.startswith("tune |") and "5/6 trials" in text
    assert "0.30 trials/s" in text and "ETA 00:03" in text
    assert "rdac 3/3 (best 0.01235)" in text and "idc 2/3 (best 0.5)" in text
    clock[0] = 12.0
    bar({"rdac": 3, "idc": 3}, 3, {"rdac": 0.0123456, "idc": 0.4}, 4)
    text = stream.getvalue()
    assert "6/6 trials" in text.split("\r")[-1] and text.endswith("\n")
    quiet = io.StringIO()  # isatty() is False
    tn.TuneProgress(quiet)({"rdac": 1}, 2, {"rdac": 0.1}, 1)
    assert quiet.getvalue() == ""


# ---- samplers -------------------------------------------------------------------
ONE = TUNE.split("controllers:")[0].replace("trials: 2", "trials: 3") + """\
controllers:
  - label: rdac
    space:
      - {name: gains.mu, range: [3.0, 30.0], log: true}
      - {name: gains.k_a, range: [5.0, 60.0], log: true}
"""
SAMPLERS = {
    "tpe": ONE,
    "cmaes": ONE.replace("seed: 5", "seed: 5\nsampler: cmaes"),
    "nsga2": ONE.replace("seed: 5", "seed: 5\nsampler: nsga2\npopulation: 2")
    .replace("trials: 3", "trials: 4") + "objective: {energy: true}\n",
}


def test_each_sampler_gives_the_same_trials_twice_on_one_worker(tmp_path):
    """--workers 1 with a seed: the same trials twice, for TPE, CMA-ES and
    NSGA-II (each sampler's own state in the trials: CMA-ES's optimizer,
    NSGA-II's generations), and the samplers differ."""
    runs = {}
    with local_client(1) as client:
        for name, text in SAMPLERS.items():
            folder = tmp_path / name
            folder.mkdir()
            loaded = tn.load_tune(_files(folder, text))
            assert loaded[0].sampler == name
            runs[name] = []
            for again in ("a", "b"):
                tn.run_tune(*loaded, folder / again, client=client,
                            timeout=TIMEOUT, validate=False)
                runs[name].append(_trials(folder / again))
    for name, (first, second) in runs.items():
        assert len(first) == (4 if name == "nsga2" else 3)
        assert {r[1] for r in first} == {"COMPLETE"}
        assert first == second, name
        # Trial 0 is the shipped gains for every sampler.
        assert dict(first[0][2]) == {"gains.mu": 10.0, "gains.k_a": 20.0}
    # The samplers differ (TPE's and NSGA-II's first, random, trials
    # coincide: the same seed).
    assert len({tuple(t[2] for t in r[0][:3]) for r in runs.values()}) == 2
    assert runs["nsga2"][0][3][2] not in [t[2] for t in runs["tpe"][0]]
    storage = f"sqlite:///{tmp_path / 'cmaes' / 'a' / 'study.db'}"
    study = optuna.load_study(study_name=optuna.get_all_study_names(
        storage)[0], storage=storage)
    assert any(k.startswith("cma:") for t in study.get_trials()[1:]
               for k in t.system_attrs)
    storage = f"sqlite:///{tmp_path / 'nsga2' / 'a' / 'study.db'}"
    study = optuna.load_study(study_name=optuna.get_all_study_names(
        storage)[0], storage=storage)
    assert len(study.directions) == 2
    # population 2: trial 0 (the shipped gains, enqueued) is in no
    # generation, trials 1-2 are generation 0, trial 3 generation 1.
    assert [t.system_attrs.get("NSGAIISampler:generation")
            for t in study.get_trials()] == [None, 0, 0, 1]
    frame = pd.read_parquet(tmp_path / "nsga2" / "a" / "trials.parquet")
    for number, rows in frame.groupby("trial"):
        expected = np.quantile(rows["torque_energy"].to_numpy(), 0.9)
        assert rows["energy_objective"].iloc[0] == pytest.approx(expected)
        assert study.trials[number].values[1] == pytest.approx(expected)


def test_pareto_front_by_hand():
    points = [(1.0, 5.0), (2.0, 2.0), (3.0, 3.0), (0.5, math.inf),
              (2.0, 2.0), (4.0, 1.0)]
    # (3, 3) is dominated by (2, 2); equal points do not dominate each
    # other; +inf energy is still on the front when its tracking is best.
    assert list(tn.pareto_front(points)) == [True, True, False, True, True,
                                             True]


def _front_by_hand(points):
    """{key: (x, y)} -> the keys no other point dominates (brute force)."""
    return {k for k, (x, y) in points.items() if not any(
        (a <= x and b <= y) and (a < x or b < y)
        for j, (a, b) in points.items() if j != k)}


def test_two_objectives_list_the_front_and_plot_it(client2, tmp_path):
    """objective.energy: the summary lists each controller's Pareto front
    (checked by brute force on trials.parquet), the best is on it, and
    pareto.png is written."""
    text = ONE + "objective: {energy: true}\n"
    loaded = tn.load_tune(_files(tmp_path, text))
    best = tn.run_tune(*loaded, tmp_path / "out", client=client2,
                       timeout=TIMEOUT)
    out = tmp_path / "out"
    frame = pd.read_parquet(out / "trials.parquet")
    points = {n: (rows["energy_objective"].iloc[0],
                  rows["objective"].iloc[0])
              for n, rows in frame.groupby("trial")}
    for n, rows in frame.groupby("trial"):
        assert points[n][0] == pytest.approx(np.quantile(
            rows["torque_energy"].to_numpy(), 0.9))
    front = _front_by_hand(points)
    summary = (out / "summary.md").read_text(encoding="utf-8")
    section = summary.split("## Pareto fronts")[1]
    listed = {int(line.split("|")[2].split()[0])
              for line in section.splitlines() if line.startswith("| rdac |")}
    assert listed == front and best["rdac"].number in front
    # The best: the lowest tracking on the front within the shipped energy.
    within = [k for k in front if points[k][0] <= points[0][0]] or front
    assert best["rdac"].number == min(within, key=lambda k: points[k][1])
    check_table(tables(section)[0])
    image = plt.imread(out / "pareto.png")
    assert image.shape[0] > 300 and image.shape[1] > 400


# ---- constraints -----------------------------------------------------------------
def test_torque_variation_budget_and_sampling_are_checks_per_draw():
    tune = tn.Tune(objective=tn.Objective("rms_error", 0.9))
    tune.constraints.torque_variation = 40.0
    rows = [dict(_row(0.01), torque_total_variation=35.0, sampling_ok=True),
            dict(_row(0.01), torque_total_variation=45.0, sampling_ok=True),
            dict(_row(0.01), torque_total_variation=35.0, sampling_ok=False),
            dict(_row(0.01), torque_total_variation=35.0)]  # not sampled
    checks = [tn.constraint_checks(r, tune.constraints) for r in rows]
    assert checks[0] == {"peak_torque_ok": True, "torque_variation_ok": True,
                         "sampling_ok": True}
    assert checks[1]["torque_variation_ok"] is False
    assert checks[2]["sampling_ok"] is False and "sampling_ok" not in checks[3]
    assert tn.trial_score(rows, tune)[1] == 2
    tune.constraints.sampling = False
    assert tn.trial_score(rows, tune)[1] == 1


def test_the_sampling_check_agrees_with_the_simulated_sampled_loop(tmp_path):
    """sampling_ok per draw (the check before a run, at the scenario's 5 ms
    rate), against the simulation: RDAC with k_a = 200 at 5 ms diverges and
    fails the check; k_a = 20 and IDC with k_a = 200 run and pass."""
    sampled = SCENARIO.replace(
        "  - {kind: rdac}\n  - {kind: idc}\n",
        "  - {kind: rdac, sample_period: 0.005}\n"
        "  - {kind: idc, sample_period: 0.005}\n")
    path = _files(tmp_path)
    (tmp_path / "base.yaml").write_text(sampled, encoding="utf-8")
    tune, campaign, scenario, spaces = tn.load_tune(path)
    text = yaml_dump_typed(scenario)
    seen = set()
    for label, k_a in (("rdac", 20.0), ("rdac", 200.0), ("idc", 200.0)):
        row = tn.run_tune_task({
            "scenario": text, "folder": str(tmp_path), "draw": 0,
            "values": {f"controllers[{label}].gains.k_a": k_a,
                       "robot.mismatch.mass_scale": 1.1},
            "context_dimensions": ["robot.mismatch.mass_scale"],
            "controller": label, "certify": False, "time_limit": 60.0,
            "check_sampling": True})
        assert row["sampling_ok"] == (row["status"] == "ok"), (label, k_a)
        seen.add(row["sampling_ok"])
    assert seen == {True, False}
    # A continuous controller on a continuous plant has no sampled loop.
    (tmp_path / "base.yaml").write_text(SCENARIO, encoding="utf-8")
    _, _, continuous, _ = tn.load_tune(path)
    assert tn.sampled_loop_ok(continuous, "rdac") is None


# ---- pruning ---------------------------------------------------------------------
def test_a_pruned_trial_is_reported_pruned_never_finished(client2, tmp_path):
    """pruner: median, a report per draw, pruning after one finished trial:
    trial 1 stops after draw 0 exactly when its draw-0 value is worse than
    trial 0's (the median of one), checked against the same trials run
    without pruning on the same draws; it has one row, state 'pruned', no
    objective, counts in the budget and is never the best."""
    text = ONE.replace("seed: 5", "seed: 5\npruner: median\nprune_every: 1"
                       "\nprune_startup: 1").replace("trials: 3", "trials: 2")
    loaded = tn.load_tune(_files(tmp_path, text))
    best = tn.run_tune(*loaded, tmp_path / "cut", client=client2,
                       timeout=TIMEOUT)
    (tmp_path / "plain").mkdir()
    plain = tn.load_tune(_files(tmp_path / "plain", ONE.replace(
        "seed: 5", "seed: 5\npruner: none").replace("trials: 3",
                                                     "trials: 2")))
    tn.run_tune(*plain, tmp_path / "full", client=client2, timeout=TIMEOUT,
                validate=False)
    full = pd.read_parquet(tmp_path / "full" / "trials.parquet")
    first = full[full.draw == 0].set_index("trial")["rms_error"]
    assert first[1] > first[0]  # so trial 1 must be pruned after draw 0
    frame = pd.read_parquet(tmp_path / "cut" / "trials.parquet")
    one = frame[frame.trial == 1]
    assert list(one.draw) == [0] and set(one.trial_state) == {"pruned"}
    assert one.objective.isna().all()
    assert one["rms_error"].iloc[0] == pytest.approx(first[1], rel=1e-9)
    zero = frame[frame.trial == 0]
    assert set(zero.trial_state) == {"complete"} and len(zero) == 2
    assert zero.objective.iloc[0] == pytest.approx(np.quantile(
        full[full.trial == 0].rms_error, 0.9))
    states = [r[1] for r in _trials(tmp_path / "cut")]
    assert states == ["COMPLETE", "PRUNED"]  # both in the budget of 2
    assert best["rdac"].number == 0
    summary = (tmp_path / "cut" / "summary.md").read_text(encoding="utf-8")
    assert "median pruner, every 1 draws" in summary
    row = next(line for line in summary.splitlines()
               if line.startswith("| rdac | 1 | 1 |"))
    assert f"| {best['rdac'].number} |" in row


# ---- plots -----------------------------------------------------------------------
def test_importances_find_the_gain_that_matters():
    """A study whose objective depends on x only: x gets nearly all the
    importance, the same numbers twice; a trial at +inf counts as the
    worst finite one, not as an error."""
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(0))
    space = {"x": optuna.distributions.FloatDistribution(0.1, 10, log=True),
             "y": optuna.distributions.FloatDistribution(0.1, 10, log=True)}
    rng = np.random.default_rng(1)
    for i in range(40):
        x, y = np.exp(rng.uniform(np.log(0.1), np.log(10), 2))
        value = math.inf if i == 7 else math.log(x) ** 2
        study.add_trial(optuna.trial.create_trial(
            params={"x": x, "y": y}, distributions=space, value=value))
    found = tn.importances(study)
    assert found["x"] > 0.8 and found["y"] < 0.2
    assert sum(found.values()) == pytest.approx(1.0)
    assert tn.importances(study) == found
    few = optuna.create_study()
    few.add_trial(optuna.trial.create_trial(
        params={"x": 1.0, "y": 1.0}, distributions=space, value=1.0))
    assert tn.importances(few) is None


def test_held_out_cdf_counts_the_diverged_draws_at_infinity(tmp_path):
    path = _files(tmp_path)
    tune, campaign, scenario, spaces = tn.load_tune(path)
    rows = [{"controller": "idc", "gains": "tuned", "status": "ok",
             "rms_error": v} for v in (0.01, 0.02, 0.03)]
    rows += [{"controller": "idc", "gains": "shipped", "status": "ok",
              "rms_error": 0.05},
             {"controller": "idc", "gains": "shipped", "status": "diverged",
              "rms_error": 1e-4}]  # its small last value is not used
    fig = tn.validation_figure(rows, "idc", scenario, tune)
    ax = fig.axes[0]
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert texts == ["idc tuned: 3 finished, 0 diverged, 0 faulted",
                     "idc shipped: 1 finished, 1 diverged, 0 faulted; "
                     "1 at +∞ (▸ right edge)"]
    lines = {line.get_gid(): line for line in ax.get_lines()}
    tuned = lines["cdf:idc tuned"].get_xydata()
    assert list(tuned[:3, 0]) == [0.01, 0.02, 0.03]
    assert list(tuned[:3, 1]) == pytest.approx([1 / 3, 2 / 3, 1.0])
    shipped = lines["cdf:idc shipped"].get_xydata()
    assert shipped[0, 0] == 0.05 and shipped[0, 1] == pytest.approx(0.5)
    assert shipped[-1, 1] == pytest.approx(0.5)  # never reaches 1
    assert "cdf-inf:idc shipped" in lines and "cdf-inf:idc tuned" not in lines
    assert "held-out" in ax.get_title()
    plt.close(fig)
    assert tn.validation_figure(rows, "rdac", scenario, tune) is None


# ---- a tiny study ---------------------------------------------------------------
def test_study_folder_and_budget(reference):
    folder, (tune, campaign, scenario, spaces), best, out = reference
    names = {p.name for p in out.iterdir()}
    assert {"study.db", "trials.parquet", "validation.parquet", "summary.md",
            "best", "history_rdac.png", "history_idc.png", "pareto.png",
            "importance.png", "validation_rdac.png", "validation_idc.png",
            "tune.yaml",
            "tune-manifest.json"} <= names
    frame = pd.read_parquet(out / "trials.parquet")
    # One row per (controller, trial, draw): the same 2 draws for all.
    assert len(frame) == 2 * 2 * 2
    draws = frame.groupby(["controller", "trial"])[
        "robot.mismatch.mass_scale"].apply(tuple)
    assert len(set(draws)) == 1
    finished = _finished(out)
    assert len(finished) == 4
    # Trial 0 is the scenario's own gains (mu 10, k_a 20).
    for label in ("rdac", "idc"):
        zero = frame[(frame.controller == label) & (frame.trial == 0)]
        assert set(zero["gain:gains.mu"]) == {10.0}
        assert set(zero["gain:gains.k_a"]) == {20.0}
    # Each trial's objective is the q90 of its draws' rms_error.
    for (label, number), rows in frame.groupby(["controller", "trial"]):
        expected = np.quantile(rows["rms_error"].to_numpy(), 0.9)
        assert rows["objective"].iloc[0] == pytest.approx(expected)
    summary = (out / "summary.md").read_text(encoding="utf-8")
    for table in tables(summary):
        check_table(table)
    assert ("Every controller had the same budget: 2 trials (TPE, seed 5, 1 "
            "per round), each on the same 2 draws") in summary
    validation = pd.read_parquet(out / "validation.parquet")
    assert len(validation) == 2 * 2 * 2
    for label in ("rdac", "idc"):
        rows = validation[(validation.controller == label)
                          & (validation.gains == "tuned")]
        median = np.median(rows["rms_error"])
        line = next(x for x in summary.splitlines()
                    if x.startswith(f"| {label} | tuned |"))
        assert float(line.split("|")[3]) == pytest.approx(median, rel=1e-3)


def test_one_worker_gives_the_same_trials_as_two(reference, client2,
                                                 tmp_path):
    folder, loaded, best, out = reference
    storage = f"sqlite:///{tmp_path / 'elsewhere.db'}"  # --storage URL
    with local_client(1) as client:
        tn.run_tune(*loaded, tmp_path / "one", client=client,
                    timeout=TIMEOUT, validate=False, storage=storage)
    assert not (tmp_path / "one" / "study.db").exists()
    assert _trials(None, storage) == _trials(out)
    # The same studies in that storage are not started over by accident.
    with pytest.raises(tn.TuneError, match="already holds the study"):
        tn.run_tune(*loaded, tmp_path / "two", client=client2,
                    storage=storage)
    assert not (tmp_path / "two").exists()
    reference_table = pd.read_parquet(out / "trials.parquet")
    stable = [c for c in reference_table.columns if c not in (
        "wall_time", "task_time", "cpu_time", "worker_pid")]
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "one" / "trials.parquet")[stable],
        reference_table[stable])


def test_interrupted_then_resumed_equals_uninterrupted(reference, client2,
                                                       tmp_path):
    folder, loaded, best, out = reference
    # Round 2 (trial 1 of each controller) mid-way.
    interrupt = _interrupt_at_row(5)
    with pytest.raises(KeyboardInterrupt):
        tn.run_tune(*loaded, tmp_path / "cut", client=client2,
                    timeout=TIMEOUT, on_row=interrupt, validate=False)
    states = [r[1] for r in _trials(tmp_path / "cut")]
    assert states.count("COMPLETE") == 2 and states.count("RUNNING") == 2
    # Without --resume the folder is refused, untouched.
    with pytest.raises(tn.TuneError, match="--resume"):
        tn.run_tune(*loaded, tmp_path / "cut", client=client2)
    tn.run_tune(*loaded, tmp_path / "cut", client=client2, timeout=TIMEOUT,
                resume=True, validate=False)
    assert _trials(tmp_path / "cut") == _finished(out)
    frame = pd.read_parquet(tmp_path / "cut" / "trials.parquet")
    assert len(frame) == 8 and not frame.duplicated(
        ["controller", "trial", "draw"]).any()
    # A larger budget later continues the same studies by one trial each.
    more = tn.load_tune(folder / "t.yaml", trials=3)
    tn.run_tune(*more, tmp_path / "cut", client=client2, timeout=TIMEOUT,
                resume=True, validate=False)
    trials = _trials(tmp_path / "cut")
    assert len(trials) == 6 and {r[1] for r in trials} == {"COMPLETE"}
    for study in ("rdac", "idc"):
        mine = [r for r in trials if r[0].endswith(study)]
        assert mine[:2] == [r for r in _finished(out)
                            if r[0].endswith(study)]


def test_resume_with_the_budget_met_runs_only_what_is_missing(reference,
                                                              client2,
                                                              tmp_path):
    """Interrupted in round 3 of a 3-trial budget, resumed with --trials 2
    (already finished): no trial runs (the interrupted ones stay for a
    larger budget), only the held-out validation and the report; resumed
    again, nothing runs; with summary.md removed, only the report is
    written again, from the stored validation."""
    folder, loaded, best, out = reference
    # Round 3 (trial 2 of each controller) mid-way.
    interrupt = _interrupt_at_row(10)
    longer = tn.load_tune(folder / "t.yaml", trials=3)
    with pytest.raises(KeyboardInterrupt):
        tn.run_tune(*longer, tmp_path / "cut", client=client2,
                    timeout=TIMEOUT, on_row=interrupt, validate=False)
    table = pd.read_parquet(tmp_path / "cut" / "trials.parquet")
    rows = []
    tn.run_tune(*loaded, tmp_path / "cut", client=client2, timeout=TIMEOUT,
                resume=True, on_row=rows.append)
    # Only the validation: 2 controllers x (shipped, tuned) x 2 draws.
    assert len(rows) == 2 * 2 * 2
    states = [r[1] for r in _trials(tmp_path / "cut")]
    assert states.count("COMPLETE") == 4 and states.count("RUNNING") == 2
    assert _finished(tmp_path / "cut") == _finished(out)
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "cut" / "trials.parquet"), table)
    summary = tmp_path / "cut" / "summary.md"
    assert summary.is_file() and (tmp_path / "cut" / "best" /
                                  "rdac.yaml").is_file()
    validation = pd.read_parquet(tmp_path / "cut" / "validation.parquet")
    rows.clear()
    tn.run_tune(*loaded, tmp_path / "cut", client=client2, timeout=TIMEOUT,
                resume=True, on_row=rows.append)
    assert rows == []
    text = summary.read_text(encoding="utf-8")
    summary.unlink()
    tn.run_tune(*loaded, tmp_path / "cut", client=client2, timeout=TIMEOUT,
                resume=True, on_row=rows.append)
    assert rows == [] and summary.read_text(encoding="utf-8") == text
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "cut" / "validation.parquet"), validation)


def test_a_report_failing_part_way_leaves_a_folder_force_replaces(
        client2, tmp_path, monkeypatch):
    """The plotting raises after the first PNG (best/rdac.yaml and
    history_rdac.png written): every file there is listed in the manifest,
    so --force replaces the folder."""
    path = _files(tmp_path, ONE.replace("trials: 3", "trials: 1"))
    loaded = tn.load_tune(path)
    real = tn.plot_history

    def first_png_then_fail(*args):
        real(*args)
        raise RuntimeError("plotting failed")

    monkeypatch.setattr(tn, "plot_history", first_png_then_fail)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="plotting failed"):
        tn.run_tune(*loaded, out, client=client2, timeout=TIMEOUT)
    assert (out / "history_rdac.png").is_file()
    assert (out / "best" / "rdac.yaml").is_file()
    listed = set(json.loads((out / "tune-manifest.json").read_text(
        encoding="utf-8"))["files"])
    written = {str(p.relative_to(out)) for p in out.rglob("*")
               if p.is_file()} - {"tune-manifest.json"}
    assert written <= listed, written - listed
    monkeypatch.setattr(tn, "plot_history", real)
    tn.run_tune(*loaded, out, client=client2, timeout=TIMEOUT, force=True,
                validate=False)
    assert not (out / "history_rdac.png").exists()
    assert not (out / "best").exists()
    assert len(pd.read_parquet(out / "trials.parquet")) == 2


def test_a_lost_worker_loses_no_trial_and_counts_none_twice(reference,
                                                           client2,
                                                           tmp_path):
    """One worker process of the 2-worker cluster killed (SIGKILL) while
    its task runs: Dask reruns the task elsewhere (its nanny restarts the
    process), and the study equals the undisturbed one: every trial once,
    every draw once, none failed."""
    folder, loaded, best, out = reference
    killed = []

    def kill_one(row):
        if killed:
            return
        busy = [w for w, keys in client2.processing().items() if keys]
        victim = (busy or list(client2.scheduler_info()["workers"]))[0]
        pid = client2.run(os.getpid, workers=[victim])[victim]
        os.kill(pid, signal.SIGKILL)
        killed.append((victim, pid))

    try:
        tn.run_tune(*loaded, tmp_path / "lost", client=client2,
                    timeout=TIMEOUT, on_row=kill_one, validate=False)
    finally:
        client2.wait_for_workers(2, timeout=60)  # the nanny's new process
    assert killed
    pids = set(client2.run(os.getpid).values())
    assert killed[0][1] not in pids and len(pids) == 2
    assert _trials(tmp_path / "lost") == _finished(out)
    frame = pd.read_parquet(tmp_path / "lost" / "trials.parquet")
    assert len(frame) == 8 and set(frame.status) == {"ok"}
    assert not frame.duplicated(["controller", "trial", "draw"]).any()
    stable = [c for c in frame.columns if c not in (
        "wall_time", "task_time", "cpu_time", "worker_pid")]
    pd.testing.assert_frame_equal(
        frame[stable], pd.read_parquet(out / "trials.parquet")[stable])


def test_ctrl_c_on_the_command_line_then_resume(reference, client2,
                                                tmp_path):
    """Ctrl-C at a terminal (SIGINT to the process group, after a round):
    exit 130 with one line saying how to resume, no traceback; --resume
    then finishes the budget with every trial once, the first trials those
    of an uninterrupted study."""
    from test_interrupt import _interrupt
    folder, loaded, best, out = reference
    longer = folder / "t6.yaml"
    longer.write_text((folder / "t.yaml").read_text(encoding="utf-8")
                      .replace("trials: 2", "trials: 6"), encoding="utf-8")
    cut = tmp_path / "cut"
    code, err, seconds = _interrupt(
        ["tune", str(longer), "--out", str(cut), "--workers", "2"],
        tmp_path, lambda text: "rdac 2/6" in text)
    assert code == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    lines = [line for line in err.replace("\r", "\n").splitlines()
             if line.strip() and not line.startswith("tune ")]
    assert lines == ["interrupted: the finished trials are in the study; "
                     "run the same command with --resume to continue (the "
                     "unfinished trials are re-run)"], err
    assert seconds < 30.0
    done = [r for r in _trials(cut) if r[1] == "COMPLETE"]
    assert 4 <= len(done) < 12
    tn.run_tune(*tn.load_tune(longer), cut, client=client2, timeout=TIMEOUT,
                resume=True, validate=False)
    trials = _trials(cut)
    assert len(trials) == 12 and {r[1] for r in trials} == {"COMPLETE"}
    for study in ("rdac", "idc"):
        mine = [r for r in trials if r[0].endswith(study)]
        assert [r[1:] for r in mine[:2]] == [
            r[1:] for r in _finished(out) if r[0].endswith(study)]
    frame = pd.read_parquet(cut / "trials.parquet")
    assert len(frame) == 6 * 2 * 2 and not frame.duplicated(
        ["controller", "trial", "draw"]).any()


def test_trials_marked_failed_are_rerun_once(reference, client2, tmp_path):
    """A trial Optuna marked FAIL (e.g. by another tool after a crash) is
    re-run with its gains, not lost and not counted twice."""
    folder, loaded, best, out = reference
    interrupt = _interrupt_at_row(5)
    with pytest.raises(KeyboardInterrupt):
        tn.run_tune(*loaded, tmp_path / "cut", client=client2,
                    timeout=TIMEOUT, on_row=interrupt, validate=False)
    storage = f"sqlite:///{tmp_path / 'cut' / 'study.db'}"
    for summary in optuna.get_all_study_summaries(storage):
        study = optuna.load_study(study_name=summary.study_name,
                                  storage=storage)
        for trial in study.get_trials():
            if trial.state.name == "RUNNING":
                study.tell(trial.number, state=optuna.trial.TrialState.FAIL)
    tn.run_tune(*loaded, tmp_path / "cut", client=client2, timeout=TIMEOUT,
                resume=True, validate=False)
    trials = _trials(tmp_path / "cut")
    assert [r[1] for r in trials].count("FAIL") == 2
    assert [r for r in trials if r[1] == "COMPLETE"] == _finished(out)


def test_best_scenario_reproduces_its_trial_through_compare(reference,
                                                            tmp_path):
    folder, (tune, campaign, scenario, spaces), best, out = reference
    frame = pd.read_parquet(out / "trials.parquet")
    for label in ("rdac", "idc"):
        trial = best[label]
        rows = frame[(frame.controller == label)
                     & (frame.trial == trial.number)]
        assert rows["objective"].iloc[0] == pytest.approx(trial.value)
        best_file = out / "best" / f"{label}.yaml"
        loaded = load_scenario(best_file)
        assert [c.label for c in loaded.controllers] == [label]
        for name, value in trial.params.items():
            assert tn.config_value(loaded.controllers[0], name) == value
        row = rows[rows.draw == 0].iloc[0]
        # The same draw, written into a copy of the best scenario.
        for name in ("robot.mismatch.mass_scale",
                     "uncertainty.friction.viscous"):
            set_value(loaded, name, float(row[name]))
        drawn = tmp_path / f"{label}_draw0.yaml"
        drawn.write_text(yaml_dump_typed(loaded), encoding="utf-8")
        assert cli.main(["compare", str(drawn), "--out",
                         str(tmp_path / label)]) == 0
        metrics = json.loads((tmp_path / label / "metrics.json").read_text())
        got = metrics["controllers"][label]["metrics"]
        assert got["rms_error"] == pytest.approx(row["rms_error"], rel=1e-6)
        assert got["torque_energy"] == pytest.approx(row["torque_energy"],
                                                     rel=1e-6)
        assert got["peak_torque_ratio"] == pytest.approx(
            row["peak_torque_ratio"], rel=1e-6)


def test_cli_refuses_an_existing_tune_folder_without_resume(reference,
                                                            capsys):
    folder, loaded, best, out = reference
    before = sorted(str(p) for p in out.rglob("*"))
    assert cli.main(["tune", str(folder / "t.yaml"), "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert sorted(str(p) for p in out.rglob("*")) == before


def test_shipped_tunes_load():
    for name in ("two_link", "iiwa14_box"):
        tune, campaign, scenario, spaces = tn.load_tune(name)
        assert tune.trials > 0 and tune.draws > 0
        assert tune.validation_draws > 0
        assert set(spaces) == {c.label for c in tune.controllers}


@pytest.mark.parametrize("flags, message", [
    (["--trials", "0"], "--trials must be >= 1"),
    (["--workers", "0"], "--workers must be >= 1"),
    (["--resume", "--force"], "exclude each other"),
])
def test_cli_refuses_bad_flags_before_any_folder(tmp_path, flags, message,
                                                 capsys):
    path = _files(tmp_path)
    out = tmp_path / "out"
    assert cli.main(["tune", str(path), "--out", str(out)] + flags) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_a_tune_over_idc_searches_its_own_kp_kd(client2, tmp_path):
    """The default space of idc: its kp, kd, each trial's values run as
    the controller's gains, the best written as kp, kd that compare reads."""
    text = TUNE.split("controllers:")[0] + "controllers:\n  - {label: idc}\n"
    loaded = tn.load_tune(_files(tmp_path, text))
    best = tn.run_tune(*loaded, tmp_path / "out", client=client2,
                       timeout=TIMEOUT)
    space = {p.name: p.range for p in loaded[3]["idc"]}
    frame = pd.read_parquet(tmp_path / "out" / "trials.parquet")
    assert len(frame) == 2 * 2
    for name, (lo, hi) in space.items():
        values = frame[f"gain:{name}"]
        assert ((lo <= values) & (values <= hi)).all()
    assert "gain:gains.mu" not in frame.columns
    # Different kp, kd make different runs of the same draws.
    assert frame.groupby("trial")["torque_energy"].first().nunique() == 2
    tuned = load_scenario(tmp_path / "out" / "best" / "idc.yaml")
    config = tuned.controllers[0]
    assert config.kp == [best["idc"].params["kp"]]
    assert config.kd == [best["idc"].params["kd"]]
    summary = (tmp_path / "out" / "summary.md").read_text(encoding="utf-8")
    assert "| idc | `kp` |" in summary and "| per joint |" in summary
