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
(:mod:`rsdac_drake.study.results`) and print the summary table.
"""

import argparse
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..analysis.certificate import RunCertificate, certify_run
from ..sim.events import (Derate, EventError, certify_segments, event_metrics)
from ..control.joints import joints_of
from ..analysis.metrics import METRIC_KEYS
from .plots import (parameter_relative_error, plot_adaptive_gains,
                    plot_bound_estimates, plot_certificate, plot_error_norms,
                    plot_parameter_errors, plot_torques, plot_tracking,
                    plot_tracking_errors)
from .post_run import (NOT_AVAILABLE, anything_not_available, guarded,
                       notes_lines, record_warning, run_status,
                       saturated_samples, score_run, why, windup_warning)
from ..baselines.regressor import InertialParameterRegressor
from .results import (certificate_summary, check_output_folder,
                      integrator_lines, markdown_table, write_results)
from ..sim.robots import ModelError, load_plant, load_true_plant
from .scenarios import (CONTROLLER_KINDS, ScenarioError, list_scenarios,
                        load_scenario, model_location, model_packages,
                        print_warning, run_scenario, validate_scenario)
from ..control.plant_facts import effort_limits_of


class ProgressBar:
    """One tqdm bar per run on stderr (simulated seconds of the run's
    duration); silent when stderr is not a terminal unless ``always``.
    Called as ``progress(label, t, duration)`` (run_scenario); a new label
    closes the previous run's bar, and :meth:`close` the last one."""

    FORMAT = ("{desc:>16} |{bar:30}| {n:7.2f} / {total:g} s "
              "[{elapsed}<{remaining}]")

    def __init__(self, stream=None, always: bool = False):
        # sys.stderr as it is now, not as it was when this module loaded.
        stream = sys.stderr if stream is None else stream
        self._stream = stream
        self._enabled = always or stream.isatty()
        self._bar = None
        self._label = None

    def __call__(self, label: str, t: float, duration: float) -> None:
        if not self._enabled:
            return
        if label != self._label:
            self.close()
            self._label = label
            self._bar = tqdm(total=duration, desc=label, file=self._stream,
                             bar_format=self.FORMAT, mininterval=0.1,
                             dynamic_ncols=True, leave=True)
        bar = self._bar
        if bar is None:
            return
        t = min(max(float(t), 0.0), duration)
        if t > bar.n:
            bar.update(t - bar.n)
        if t >= duration:
            self.close()

    def close(self) -> None:
        """Ends the current bar's line (a run that stopped early too)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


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
        except Exception as error:  # noqa: BLE001 - the logs are kept
            certificates[config.label] = {
                "verdict": "not available", "cause": type(error).__name__,
                "reason": why(error), "where": None}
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
        entry = {}
        entry.update({
            "metrics": guarded(entry, "metrics", score_run, log, scenario,
                               limits, default=dict.fromkeys(METRIC_KEYS)),
            "torque_metrics": torque_metrics_source(log),
            "diverged": bool(log.diverged),
            "divergence_reason": log.divergence_reason,
            "wall_time": log.wall_time,
            "num_steps": log.num_steps,
            "simulated_time": float(log.t[-1]),
            "integrator": (None if log.integrator is None
                           else log.integrator.as_dict()),
        })
        if log.events:
            entry["fault"] = log.fault
            entry["events"] = guarded(entry, "event metrics", event_metrics,
                                      log, scenario.ball_radius, default=[])
        entry["metrics"]["diverged"] = bool(
            entry["metrics"]["diverged"] or log.diverged)
        entry["diverged"] = entry["metrics"]["diverged"]
        entry["status"] = run_status(log, entry["metrics"])
        entry["stopped_at"] = (None if entry["status"] == "finished" else
                               float(log.t[-1] if log.end_time is None
                                     else log.end_time))
        if label in certificates:
            cert = certificates[label]
            if isinstance(cert, RunCertificate):
                entry["certificate"] = guarded(
                    entry, "certificate", certificate_summary, cert,
                    default={"verdict": "not available",
                             "cause": "summary failed", "where": None})
            else:
                entry["certificate"] = dict(cert)
                if cert.get("verdict") == "not available":
                    entry.setdefault(NOT_AVAILABLE, {})["certificate"] = (
                        cert["reason"])
        if label in (true_parameters or {}):
            error = guarded(entry, "parameter error",
                            parameter_relative_error,
                            log.diagnostics["parameter_estimates"],
                            true_parameters[label])
            if error is not None:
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


def torque_metrics_source(log) -> dict:
    """Where a run's torque metrics were taken (metrics.json's
    ``torque_metrics``): ``from`` "holds" (a sampled controller's holds,
    each once, ``period`` its hold period) or "log" (the logged samples,
    ``period`` the log period: a continuous torque seen at that rate)."""
    if log.torque_samples().hold_end is not None:
        return {"from": "holds", "period": log.hold_period}
    period = (float(f"{np.median(np.diff(log.t)):.12g}") if log.t.size > 1
              else None)
    return {"from": "log", "period": period}


def _drake_version():
    try:
        from importlib.metadata import version
        return version("drake")
    except Exception:  # pragma: no cover - metadata missing
        return None


def _certify_segments(scenario, logs, metrics, true_plant, true_context,
                      nominal):
    """With events, Theorem 1 (fixed parameters) is checked per segment
    between events (:func:`~rsdac_drake.sim.events.certify_segments`), for the
    continuous RDAC runs; the verdicts go in metrics.json."""
    for config in scenario.controllers:
        log = logs.get(config.label)
        if (log is None or config.kind != "rdac" or config.sample_period
                or log.diverged or len(log.t) < 3):
            continue
        params = (config.gains or scenario.gains).to_params()
        entry = metrics["controllers"][config.label]
        segments = guarded(entry, "segment certificates", certify_segments,
                           log, true_plant, nominal, params,
                           true_context=true_context)
        if segments is None:
            continue
        flags = saturated_samples(log)
        t = np.asarray(log.t)
        entry["segment_certificates"] = [
            {"t0": s["t0"], "t1": s["t1"], "skipped": s["skipped"],
             "saturated": bool(flags is not None and np.any(
                 flags[(t >= s["t0"]) & (t < s["t1"])])),
             "certificate": None if s["certificate"] is None
             else certificate_summary(s["certificate"])}
            for s in segments]
        for row in entry.get("events", []):
            for s in entry["segment_certificates"]:
                if s["t0"] == row["at"] and s["certificate"] is not None:
                    row["certificate"] = s["certificate"]["verdict"] + (
                        SATURATED_SEGMENT if s["saturated"] else "")


SATURATED_SEGMENT = (" (saturated: with T − sat(T) in T_u, a bound that "
                     "says little about tracking)")
"""Appended to a segment's Theorem 1 verdict in the events table when the
torque saturated in it (the theorem holds with the clipped torque counted
as uncertainty, so its bound is as wide as that torque makes it)."""


def _warn_windup(scenario, logs, metrics) -> None:
    """RDAC runs without anti-windup whose bounds kept rising while the
    torque saturated (post_run.windup_warning): a warning on the command
    line and in summary.md / metrics.json."""
    saturating = bool(scenario.uncertainty.torque_limits) or any(
        isinstance(event, Derate) for event in scenario.events or ())
    for config in scenario.controllers:
        log = logs.get(config.label)
        if log is None or config.kind not in ("rdac", "rdac_nominal"):
            continue
        params = (config.gains or scenario.gains).to_params()
        if params.anti_windup_on(saturating):
            continue
        entry = metrics["controllers"][config.label]
        text = guarded(entry, "windup check", windup_warning, log)
        if text:
            record_warning(entry, text)
            print_warning(f"{config.label}: {text}")


def _figures(logs, certificates, limits, kinds=None, true_parameters=None,
             metrics=None, joints=None):
    """The figures' writer for write_results. A figure that fails is
    recorded as not available in ``metrics`` (a controller's certificate
    plot under that controller, the others at the top level) and the other
    figures are still drawn."""
    metrics = {} if metrics is None else metrics

    def write(folder: Path):
        runs = list(logs.values())
        certified = _certified(certificates)
        events = next((log.events for log in runs if log.events), None)
        balls = {k: c.e_ball for k, c in certified.items() if c.holds}
        figures = {
            "tracking.png": lambda path: plot_tracking(runs, path, kinds,
                                                       joints),
            "tracking_error.png": lambda path: plot_tracking_errors(
                runs, path, kinds, joints),
            "error_norm.png": lambda path: plot_error_norms(
                runs, path, balls, kinds=kinds, events=events,
                joints=joints),
            "torques.png": lambda path: plot_torques(runs, path, limits,
                                                     kinds, joints),
            "adaptive_gains.png": lambda path: plot_adaptive_gains(
                runs, path, kinds),
            "bound_estimates.png": lambda path: plot_bound_estimates(
                runs, certified, path, kinds),
        }
        for name, plot in figures.items():
            guarded(metrics, f"figure {name}", plot, folder / name)
        controllers = metrics.get("controllers", {})
        for label, cert in certified.items():
            name = f"certificate_{label}.png"
            guarded(controllers.get(label, metrics), f"figure {name}",
                    plot_certificate, cert, folder / name)
        guarded(metrics, "figure parameter_errors.png",
                plot_parameter_errors, runs, true_parameters,
                folder / "parameter_errors.png", kinds)
    return write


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
    if args.settle_time is not None:
        scenario.settle_time = args.settle_time
    if args.duration is not None or args.settle_time is not None:
        try:
            validate_scenario(scenario)
        except ValueError as error:
            raise ScenarioError(
                f"{args.scenario} with --duration {scenario.duration:g}: "
                f"{error} (--settle-time S sets it)") from None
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
    bar = ProgressBar()
    try:
        logs = run_scenario(scenario, controllers, progress=bar,
                            meshcat=meshcat,
                            record_meshcat=meshcat is not None,
                            warn=print_warning)
    finally:
        bar.close()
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
    _warn_windup(scenario, logs, metrics)
    joints = joints_of(nominal)
    metrics["joints"] = [joint.as_dict() for joint in joints]
    write_results(out, scenario, logs, metrics,
                  _figures(logs, certificates, limits,
                           {c.label: c.kind for c in scenario.controllers},
                           theta, metrics, joints),
                  force=args.force)
    print(markdown_table(metrics))
    print(integrator_lines(metrics))
    for label, entry in metrics["controllers"].items():
        if entry["diverged"]:
            print(f"{label} diverged: {entry['divergence_reason']}")
        if entry.get("fault"):
            print(f"{label} fault: {entry['fault']}")
    for label, cert in certificates.items():
        if isinstance(cert, RunCertificate):
            print(f"{label}: Theorem 1 {cert.verdict_text}: {cert.reason}")
        elif cert["verdict"] == "not available":
            print(f"{label}: Theorem 1 {cert['reason']}")
        else:
            print(f"{label}: Theorem 1 not applicable: {cert['reason']}")
    for line in notes_lines(metrics):
        if ": warning: " not in line:  # the warnings are printed already
            print(line, file=sys.stderr)
    print(f"\nwrote {out}/")
    stopped = [label for label, entry in metrics["controllers"].items()
               if entry["status"] != "finished"]
    # The results are written; a stopped run or anything that could not be
    # computed (listed in summary.md) makes the exit code 1.
    return EXIT_STOPPED if stopped or anything_not_available(metrics) else 0


EXIT_STOPPED = 1
"""``run`` / ``compare``'s exit code when some run diverged or faulted, or
something after a run (a certificate, a metric, a plot) is not available."""

EXIT_CODES = """exit codes:
  0    every run finished (campaign: it ran; summary.md counts its
       diverged draws)
  1    some run diverged or faulted, or a certificate, metric or plot is
       not available (the results folder is still written)
  2    bad input (a scenario, campaign or model error, a missing file)
  130  interrupted (Ctrl-C)"""


FORCE_HELP = ("replace --out, but only if it is a folder rsdac-drake wrote "
              "(it has the manifest) and holds nothing but the files "
              "rsdac-drake wrote there; anything else is refused and left "
              "untouched")


CONTROLLER_HELP = (
    "run only the controller with this label (repeatable). A label is the "
    "`name` of an entry of the scenario's `controllers` list, or its `kind` "
    "when it has no name (an unknown label is an error that lists the "
    "scenario's labels). The kinds: " + ", ".join(CONTROLLER_KINDS))


def version() -> str:
    """``rsdac-drake X.Y.Z (drake A.B.C)``: this package's version from its
    installed metadata (from pyproject.toml when run from a source tree
    that is not installed), and drake's."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as installed
    try:
        own = installed("rsdac-drake")
    except PackageNotFoundError:
        own = "unknown"
        pyproject = Path(__file__).resolve().parents[2] / "pyproject.toml"
        if pyproject.is_file():
            import tomllib
            project = tomllib.loads(pyproject.read_text(encoding="utf-8"))
            if project.get("project", {}).get("name") == "rsdac-drake":
                own = project["project"].get("version", own)
    return f"rsdac-drake {own} (drake {_drake_version() or 'unknown'})"


def _add_campaign_verb(verbs) -> None:
    sub = verbs.add_parser("campaign", help="run a campaign: many draws of "
                           "a scenario's uncertainty and gains, on Dask "
                           "(docs/campaigns.md)")
    sub.add_argument("campaign", help="a campaign YAML file or a shipped "
                     "campaign's name")
    sub.add_argument("--out", help="results folder (default "
                     "results/CAMPAIGN)")
    _add_cluster_arguments(sub)
    sub.add_argument("--resume", action="store_true", help="finish the "
                     "campaign in --out without redoing finished draws")
    sub.add_argument("--force", action="store_true", help=FORCE_HELP)
    sub.add_argument("--draws", type=int, help="run this many draws instead "
                     "of the file's 'draws' (e.g. a shipped campaign, small)")


def _add_cluster_arguments(sub) -> None:
    """Where campaign and tune run their draws: --workers or --scheduler."""
    sub.add_argument("--workers", type=int, help="local worker processes "
                     "(default: the number of cores)")
    sub.add_argument("--scheduler", help="the address of an existing Dask "
                     "scheduler (tcp://host:8786) instead of local workers")


def _add_tune_verb(verbs) -> None:
    sub = verbs.add_parser("tune", help="tune every controller's gains over "
                           "a campaign's box with the same budget (Optuna on "
                           "Dask, docs/tuning.md)")
    sub.add_argument("tune", help="a tune YAML file or a shipped tune's name")
    sub.add_argument("--out", help="results folder (default results/TUNE)")
    sub.add_argument("--trials", type=int, help="trials per controller "
                     "(overrides the file's)")
    _add_cluster_arguments(sub)
    sub.add_argument("--storage", help="an Optuna storage URL for the "
                     "studies (default: sqlite, OUT/study.db)")
    sub.add_argument("--resume", action="store_true", help="continue the "
                     "studies in --out (unfinished trials are re-run)")
    sub.add_argument("--force", action="store_true", help=FORCE_HELP)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="rsdac-drake",
        description="Robust decentralized adaptive control (RDAC) "
        "experiments in Drake.", epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=version())
    verbs = parser.add_subparsers(dest="verb", required=True)
    verbs.add_parser("list", help="list the shipped scenarios and "
                     "campaigns")
    for verb, text in (("run", "run one controller (or all) of a scenario"),
                       ("compare", "run all controllers side by side")):
        sub = verbs.add_parser(
            verb, help=text, epilog=EXIT_CODES,
            formatter_class=argparse.RawDescriptionHelpFormatter)
        sub.add_argument("scenario", help="a shipped scenario's name or a "
                         "YAML file")
        sub.add_argument("--out", help="results folder (default "
                         "results/SCENARIO)")
        sub.add_argument("--force", action="store_true", help=FORCE_HELP)
        sub.add_argument("--duration", type=float,
                         help="override the scenario's duration (s)")
        sub.add_argument("--settle-time", type=float,
                         help="override the scenario's settle_time (s; the "
                         "metrics 'after settling' start there, before the "
                         "end of the run)")
        if verb == "run":
            sub.add_argument("--controller", action="append",
                             metavar="LABEL", help=CONTROLLER_HELP)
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
            from .campaign import list_campaigns
            for title, items in (
                    ("Scenarios (rsdac-drake run|compare NAME)",
                     list_scenarios()),
                    ("\nCampaigns (rsdac-drake campaign NAME)",
                     list_campaigns())):
                print(title + ":")
                for item_name, description in items:
                    print(f"  {item_name:32} {description}")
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
    except KeyboardInterrupt:
        # Results folders are written whole or not at all (results.py):
        # nothing half-written is left behind.
        print("rsdac-drake: interrupted; no results were written (an "
              "existing --out folder is left as it was)", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
