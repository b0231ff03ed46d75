"""The command line: ``rsdac-drake list | run | compare | campaign | tune``
(also ``python -m rsdac_drake``).

    rsdac-drake list
    rsdac-drake run SCENARIO [--controller NAME ...] [--out DIR] [--force]
                             [--duration S] [--meshcat] [--html FILE]
    rsdac-drake compare SCENARIO [--out DIR] [--force] [--duration S]
    rsdac-drake campaign FILE [--out DIR] [--workers N | --scheduler ADDR]
                              [--resume | --force]
    rsdac-drake tune FILE --out DIR [--trials N] [--workers N | --scheduler
                     ADDR] [--storage URL] [--resume | --force]

SCENARIO is a shipped scenario's name (``rsdac-drake list``) or the path of
a YAML file (docs/scenarios.md). ``run`` runs one controller or all of them;
``compare`` runs all of them side by side. Both write a results folder
(:mod:`rsdac_drake.results`) and print the summary table.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from .certificate import RunCertificate, certify_run
from .events import EventError, certify_segments, event_metrics
from .metrics import all_metrics
from .plots import (parameter_relative_error, plot_adaptive_gains,
                    plot_bound_estimates, plot_certificate, plot_error_norms,
                    plot_parameter_errors, plot_torques, plot_tracking,
                    plot_tracking_errors)
from .regressor import InertialParameterRegressor
from .results import (certificate_summary, check_output_folder,
                      markdown_table, write_results)
from .robots import ModelError, load_plant, load_true_plant
from .scenarios import (ScenarioError, list_scenarios, load_scenario,
                        model_location, model_packages, run_scenario)
from .uncertainty import effort_limits_of


class ProgressBar:
    """A one-line progress bar on stderr, redrawn at most 10 times a
    second; silent when stderr is not a terminal unless ``always``."""

    def __init__(self, stream=None, always: bool = False):
        # sys.stderr as it is now, not as it was when this module loaded.
        stream = sys.stderr if stream is None else stream
        self._stream = stream
        self._enabled = always or stream.isatty()
        self._last = 0.0
        self._label = None

    def __call__(self, label: str, t: float, duration: float) -> None:
        if not self._enabled:
            return
        now = time.monotonic()
        if label == self._label and now - self._last < 0.1 and t < duration:
            return
        self._label, self._last = label, now
        fraction = min(max(t / duration, 0.0), 1.0)
        filled = int(30 * fraction)
        self._stream.write(f"\r{label:>16} [{'#' * filled}{'.' * (30 - filled)}"
                           f"] {t:7.2f} / {duration:g} s")
        if fraction >= 1.0:
            self._stream.write("\n")
        self._stream.flush()


def _certify(scenario, logs, true_plant, true_context, nominal):
    """Theorem 1 certificates of the RDAC runs: {label: RunCertificate}, or
    {label: {"verdict": "not applicable", "cause", "reason"}} for a run
    that cannot be certified at all (too short, non-finite log).

    The theorem is about the continuous-time law on a continuous plant
    seeing the true state: sampled runs, runs with sensor noise and a
    discrete plant get "not applicable" with the reason (certify_run). A
    run with torque limits is certified with T − sat(T) inside T_u."""
    certificates = {}
    limits = (effort_limits_of(true_plant)
              if scenario.uncertainty.torque_limits else None)
    noise = scenario.uncertainty.sensor_noise
    noisy = noise is not None and bool(
        np.any(np.asarray(noise.position_std, dtype=float) > 0.0)
        or np.any(np.asarray(noise.velocity_std, dtype=float) > 0.0))
    for config in scenario.controllers:
        log = logs.get(config.label)
        if log is None or config.kind != "rdac":
            continue
        if len(log.t) < 3:
            certificates[config.label] = {
                "verdict": "not applicable", "cause": "run too short",
                "reason": f"the log has {len(log.t)} samples; the "
                "certificate needs at least 3", "where": None}
            continue
        params = (config.gains or scenario.gains).to_params()
        try:
            certificates[config.label] = certify_run(
                log, true_plant, nominal, params, true_context=true_context,
                torque_limits=limits, sensor_noise=noisy,
                sample_period=config.sample_period or None,
                plant_time_step=scenario.robot.time_step)
        except ValueError as error:
            certificates[config.label] = {
                "verdict": "not applicable", "cause": "log not usable",
                "reason": str(error), "where": None}
    return certificates


def _true_parameters(scenario, logs, true_plant, true_context, nominal):
    """The true robot's lumped θ for each Slotine-Li run (where the true
    model's bodies match the nominal's by name; else unknown, left out)."""
    labels = [c.label for c in scenario.controllers
              if c.kind.startswith("slotine_li") and c.label in logs]
    if not labels:
        return {}
    try:
        theta = InertialParameterRegressor(nominal).parameters_of(
            true_plant, true_context)
    except ValueError:
        return {}
    return {label: theta for label in labels}


def _certified(certificates) -> dict:
    """The entries of _certify that are RunCertificates."""
    return {label: cert for label, cert in certificates.items()
            if isinstance(cert, RunCertificate)}


def collect_metrics(name, scenario, logs, certificates, limits,
                    true_parameters=None) -> dict:
    """The metrics.json content."""
    import pydrake
    controllers = {}
    for label, log in logs.items():
        settle = min(scenario.settle_time, float(log.t[-1]))
        entry = {
            "metrics": all_metrics(log.t, log.e, log.tau, settle,
                                   scenario.ball_radius, limits,
                                   scenario.error_cap),
            "diverged": bool(log.diverged),
            "divergence_reason": log.divergence_reason,
            "wall_time": log.wall_time,
            "num_steps": log.num_steps,
            "simulated_time": float(log.t[-1]),
        }
        if log.events:
            entry["fault"] = log.fault
            entry["events"] = event_metrics(log, scenario.ball_radius)
        entry["metrics"]["diverged"] = bool(
            entry["metrics"]["diverged"] or log.diverged)
        entry["diverged"] = entry["metrics"]["diverged"]
        if label in certificates:
            cert = certificates[label]
            entry["certificate"] = (certificate_summary(cert)
                                    if isinstance(cert, RunCertificate)
                                    else dict(cert))
        if label in (true_parameters or {}):
            error = parameter_relative_error(
                log.diagnostics["parameter_estimates"],
                true_parameters[label])
            entry["parameter_error"] = {"initial": float(error[0]),
                                        "final": float(error[-1])}
        controllers[label] = entry
    return {
        "scenario": name,
        "description": scenario.description,
        "duration": scenario.duration,
        "settle_time": scenario.settle_time,
        "ball_radius": scenario.ball_radius,
        "seed": scenario.seed,
        "drake": getattr(pydrake, "__version__", None) or _drake_version(),
        "controllers": controllers,
    }


def _drake_version():
    try:
        from importlib.metadata import version
        return version("drake")
    except Exception:  # pragma: no cover - metadata missing
        return None


def _certify_segments(scenario, logs, metrics, true_plant, true_context,
                      nominal):
    """With events, Theorem 1 (fixed parameters) is checked per segment
    between events (:func:`~rsdac_drake.events.certify_segments`), for the
    continuous RDAC runs; the verdicts go in metrics.json."""
    for config in scenario.controllers:
        log = logs.get(config.label)
        if (log is None or config.kind != "rdac" or config.sample_period
                or log.diverged or len(log.t) < 3):
            continue
        params = (config.gains or scenario.gains).to_params()
        segments = certify_segments(log, true_plant, nominal, params,
                                    true_context=true_context)
        entry = metrics["controllers"][config.label]
        entry["segment_certificates"] = [
            {"t0": s["t0"], "t1": s["t1"], "skipped": s["skipped"],
             "certificate": None if s["certificate"] is None
             else certificate_summary(s["certificate"])}
            for s in segments]
        for row in entry.get("events", []):
            for s in entry["segment_certificates"]:
                if s["t0"] == row["at"] and s["certificate"] is not None:
                    row["certificate"] = s["certificate"]["verdict"]


def _figures(logs, certificates, limits, kinds=None, true_parameters=None):
    def write(folder: Path):
        runs = list(logs.values())
        plot_tracking(runs, folder / "tracking.png", kinds)
        plot_tracking_errors(runs, folder / "tracking_error.png", kinds)
        certified = _certified(certificates)
        plot_error_norms(runs, folder / "error_norm.png",
                         {k: c.e_ball for k, c in certified.items()
                          if c.holds},
                         kinds=kinds,
                         events=next((log.events for log in runs
                                      if log.events), None))
        plot_torques(runs, folder / "torques.png", limits, kinds)
        plot_adaptive_gains(runs, folder / "adaptive_gains.png", kinds)
        plot_bound_estimates(runs, certified,
                             folder / "bound_estimates.png", kinds)
        for label, cert in certified.items():
            plot_certificate(cert, folder / f"certificate_{label}.png")
        plot_parameter_errors(runs, true_parameters,
                              folder / "parameter_errors.png", kinds)
    return write


def _print_warning(message: str) -> None:
    """A design-rule warning (scenarios.design_warnings), before the run."""
    print(f"rsdac-drake: warning: {message}", file=sys.stderr)


def _start_meshcat(quiet: bool):
    """A Meshcat server; ``quiet`` (for an offline --html replay only)
    keeps Drake from announcing the localhost URL nobody needs to open."""
    import logging
    from pydrake.geometry import Meshcat, StartMeshcat
    if not quiet:
        return StartMeshcat()
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(logging.WARNING)
    try:
        return Meshcat()
    finally:
        logger.setLevel(level)


def _run(args, compare: bool) -> int:
    scenario = load_scenario(args.scenario)
    name = Path(args.scenario).stem
    if args.duration is not None:
        if not (np.isfinite(args.duration) and args.duration > 0):
            raise ScenarioError(f"--duration must be > 0; got "
                                f"{args.duration}")
        scenario.duration = args.duration
    out = Path(args.out) if args.out else Path("results") / name
    check_output_folder(out, args.force)
    controllers = None if compare else (args.controller or None)
    meshcat = None
    live = not compare and args.meshcat
    if not compare and (args.meshcat or args.html):
        meshcat = _start_meshcat(quiet=not live)
        if live:
            # Watchable: simulate no faster than real time.
            scenario.simulator.target_realtime_rate = 1.0
            print(f"Meshcat: open {meshcat.web_url()} to watch the run")
    logs = run_scenario(scenario, controllers, progress=ProgressBar(),
                        meshcat=meshcat, record_meshcat=meshcat is not None,
                        warn=_print_warning)
    if not compare and args.html:
        Path(args.html).write_text(meshcat.StaticHtml(), encoding="utf-8")
        print(f"wrote the Meshcat replay {args.html}")
    if live and sys.stdin.isatty():
        input(f"The recording can be replayed in Meshcat ({meshcat.web_url()},"
              " Animation controls); press Enter to finish ... ")
    packages = model_packages(scenario)
    nominal = load_plant(model_location(scenario), packages=packages)
    true_url = model_location(scenario, "true_model")
    true_plant, true_context = load_true_plant(true_url,
                                               scenario.robot.mismatch,
                                               packages)
    limits = effort_limits_of(true_plant)
    if scenario.events:
        # Theorem 1 assumes fixed parameters: certified per segment instead.
        certificates = {}
    else:
        certificates = _certify(scenario, logs, true_plant, true_context,
                                nominal)
    theta = _true_parameters(scenario, logs, true_plant, true_context,
                             nominal)
    metrics = collect_metrics(name, scenario, logs, certificates, limits,
                              theta)
    if scenario.events:
        _certify_segments(scenario, logs, metrics, true_plant, true_context,
                          nominal)
    write_results(out, scenario, logs, metrics,
                  _figures(logs, certificates, limits,
                           {c.label: c.kind for c in scenario.controllers},
                           theta),
                  force=args.force)
    print(markdown_table(metrics))
    for label, entry in metrics["controllers"].items():
        if entry["diverged"]:
            print(f"{label} diverged: {entry['divergence_reason']}")
        if entry.get("fault"):
            print(f"{label} fault: {entry['fault']}")
    for label, cert in certificates.items():
        if isinstance(cert, RunCertificate):
            print(f"{label}: Theorem 1 {cert.verdict_text}: {cert.reason}")
        else:
            print(f"{label}: Theorem 1 not applicable: {cert['reason']}")
    print(f"\nwrote {out}/")
    return 0


FORCE_HELP = ("replace --out, but only if it is a folder rsdac-drake wrote "
              "(it has the manifest) and holds nothing but the files "
              "rsdac-drake wrote there; anything else is refused and left "
              "untouched")


def _add_campaign_verb(verbs) -> None:
    sub = verbs.add_parser("campaign", help="run a campaign: many draws of "
                           "a scenario's uncertainty and gains, on Dask "
                           "(docs/campaigns.md)")
    sub.add_argument("campaign", help="a campaign YAML file or a shipped "
                     "campaign's name")
    sub.add_argument("--out", help="results folder (default "
                     "results/CAMPAIGN)")
    sub.add_argument("--workers", type=int, help="local worker processes "
                     "(default: the number of cores)")
    sub.add_argument("--scheduler", help="the address of an existing Dask "
                     "scheduler (tcp://host:8786) instead of local workers")
    sub.add_argument("--resume", action="store_true", help="finish the "
                     "campaign in --out without redoing finished draws")
    sub.add_argument("--force", action="store_true", help=FORCE_HELP)


def _add_tune_verb(verbs) -> None:
    sub = verbs.add_parser("tune", help="tune every controller's gains over "
                           "a campaign's box with the same budget (Optuna on "
                           "Dask, docs/tuning.md)")
    sub.add_argument("tune", help="a tune YAML file or a shipped tune's name")
    sub.add_argument("--out", help="results folder (default results/TUNE)")
    sub.add_argument("--trials", type=int, help="trials per controller "
                     "(overrides the file's)")
    sub.add_argument("--workers", type=int, help="local worker processes "
                     "(default: the number of cores)")
    sub.add_argument("--scheduler", help="the address of an existing Dask "
                     "scheduler (tcp://host:8786) instead of local workers")
    sub.add_argument("--storage", help="an Optuna storage URL for the "
                     "studies (default: sqlite, OUT/study.db)")
    sub.add_argument("--resume", action="store_true", help="continue the "
                     "studies in --out (unfinished trials are re-run)")
    sub.add_argument("--force", action="store_true", help=FORCE_HELP)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="rsdac-drake",
        description="Robust decentralized adaptive control (RDAC) "
        "experiments in Drake.")
    verbs = parser.add_subparsers(dest="verb", required=True)
    verbs.add_parser("list", help="list the shipped scenarios")
    for verb, text in (("run", "run one controller (or all) of a scenario"),
                       ("compare", "run all controllers side by side")):
        sub = verbs.add_parser(verb, help=text)
        sub.add_argument("scenario", help="a shipped scenario's name or a "
                         "YAML file")
        sub.add_argument("--out", help="results folder (default "
                         "results/SCENARIO)")
        sub.add_argument("--force", action="store_true", help=FORCE_HELP)
        sub.add_argument("--duration", type=float,
                         help="override the scenario's duration (s)")
        if verb == "run":
            sub.add_argument("--controller", action="append",
                             help="run only this controller (repeatable)")
            sub.add_argument("--meshcat", action="store_true",
                             help="show the run live in Meshcat (at real "
                             "time; the recording stays replayable until "
                             "you press Enter)")
            sub.add_argument("--html", help="save a self-contained Meshcat "
                             "replay to this HTML file")
    _add_campaign_verb(verbs)
    _add_tune_verb(verbs)
    args = parser.parse_args(argv)
    try:
        if args.verb == "list":
            for scenario_name, description in list_scenarios():
                print(f"{scenario_name:32} {description}")
            return 0
        if args.verb == "campaign":
            from .campaign import main as campaign_main
            return campaign_main(args)
        if args.verb == "tune":
            from .tune import main as tune_main
            return tune_main(args)
        return _run(args, compare=args.verb == "compare")
    except (ScenarioError, EventError, ModelError, FileExistsError,
            FileNotFoundError) as error:
        print(f"rsdac-drake: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
