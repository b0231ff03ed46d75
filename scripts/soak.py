#!/usr/bin/env python3
"""Soak: one simulated hour of pick-and-place, to see that nothing runs away.

Takes a scenario whose events describe one cycle (by default the shipped
``iiwa14_soak``: the iiwa 14 with friction and disturbances, sampled RDAC at
1 kHz, a 2 kg part picked at 5 s and placed at 15 s of each 20 s cycle),
repeats the cycle's events for ``--duration`` seconds, runs it, and reports:

- max ‖â‖ and max ‖b̂‖ over the last and the first ``--window`` seconds
  (10 minutes; a sixth of the run if shorter): σ-leakage must keep the
  last no larger than the first (to 1 %: the cycles repeat, their peaks
  differ by the phase of the disturbance; the ratio is reported);
- the error between events: after each event ‖e‖ re-enters the scenario's
  ``ball_radius`` and stays there until the next event;
- the process's resident memory, sampled as the run goes, against the size
  of the (decimated, ``--log-period``) logs: flat but for the logs;
- wall and CPU time.

    python scripts/soak.py                       # one hour (tens of minutes)
    python scripts/soak.py --duration 600 --json soak.json

Exit status 1 if a check fails. ``tests/test_events.py`` runs a 60 s
two-link version of the same checks.
"""

import argparse
import dataclasses
import json
import math
import os
import sys
import time

import numpy as np

from rsdac_drake.sim.events import event_metrics
from rsdac_drake.study.scenarios import load_scenario, run_scenario


GAIN_TOLERANCE = 0.01
"""How much larger the last window's max ‖â‖, ‖b̂‖ may be than the first's
(a drift of 1 % per run is not a runaway; the exact ratio is reported)."""


def resident_mb() -> float:
    """This process's resident set size (MB), from /proc (Linux) or, as a
    fallback, the peak from getrusage."""
    try:
        with open("/proc/self/statm", encoding="ascii") as f:
            pages = int(f.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2 ** 20
    except (OSError, ValueError, IndexError):
        import resource
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def make_soak(source="iiwa14_soak", duration: float = 3600.0,
              cycle: float = 20.0, log_period: float | None = None):
    """The scenario ``source`` with its events (those inside the first
    ``cycle`` seconds) repeated every ``cycle`` s up to ``duration``."""
    scenario = load_scenario(source)
    template = [e for e in scenario.events if e.at < cycle]
    if not template:
        raise ValueError(f"{source}: no events in its first {cycle:g} s to "
                         "repeat")
    events = []
    k = 0
    while k * cycle < duration:
        for event in template:
            at = event.at + k * cycle
            if at < duration:
                events.append(dataclasses.replace(event, at=at))
        k += 1
    scenario.duration = float(duration)
    scenario.events = events
    if log_period is not None:
        scenario.log_period = float(log_period)
    return scenario


def run_soak(scenario, window: float | None = None,
             memory_samples: int = 60) -> dict:
    """Runs the soak scenario's first controller and returns the report."""
    config = scenario.controllers[0]
    duration = scenario.duration
    if window is None:
        window = min(600.0, duration / 6.0)
    memory = []
    next_sample = [0.0]

    def progress(label, t, total):
        if t >= next_sample[0]:
            memory.append((float(t), resident_mb()))
            next_sample[0] += total / memory_samples

    wall, cpu = time.perf_counter(), time.process_time()
    log = run_scenario(scenario, [config.label], progress=progress)[
        config.label]
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    memory.append((float(log.t[-1]), resident_mb()))

    state = log.diagnostics["adaptive_state"]
    a_norm = np.linalg.norm(state[:, :3], axis=1)
    b_norm = np.linalg.norm(state[:, 3:], axis=1)
    first = log.t <= log.t[0] + window
    last = log.t >= log.t[-1] - window
    rows = event_metrics(log, scenario.ball_radius)
    never = [r["title"] for r in rows if r["time_to_ball"] == "never"]
    recover = [r["time_to_ball"] for r in rows
               if r["time_to_ball"] not in (None, "never")]
    # Between events: from each event's re-entry to the next event.
    e_norm = np.linalg.norm(log.e, axis=1)
    between = np.zeros(log.t.size, dtype=bool)
    for r in rows:
        if r["time_to_ball"] in (None, "never"):
            continue
        between |= ((log.t >= r["at"] + r["time_to_ball"])
                    & (log.t < r["window_end"]))
    log_bytes = sum(getattr(log, k).nbytes for k in
                    ("t", "q", "v", "q_d", "v_d", "a_d", "tau", "tau_u"))
    log_bytes += sum(v.nbytes for v in log.diagnostics.values())
    half = [m for t, m in memory if t >= duration / 2.0]
    report = {
        "scenario": scenario.description,
        "controller": config.label,
        "simulated_time": float(log.t[-1]),
        "events": len(scenario.events),
        "diverged": bool(log.diverged),
        "fault": log.fault,
        "window": window,
        "max_a_hat_first": float(a_norm[first].max()),
        "max_a_hat_last": float(a_norm[last].max()),
        "max_b_hat_first": float(b_norm[first].max()),
        "max_b_hat_last": float(b_norm[last].max()),
        "gain_ratio_last_over_first": float(
            max(a_norm[last].max() / max(a_norm[first].max(), 1e-300),
                b_norm[last].max() / max(b_norm[first].max(), 1e-300))),
        "ball_radius": scenario.ball_radius,
        "events_never_back_in_ball": never,
        "max_time_to_ball": max(recover) if recover else None,
        "max_error_between_events": (float(e_norm[between].max())
                                     if between.any() else None),
        "peak_error_after_events": max((r["peak_error"] for r in rows
                                        if r["peak_error"] is not None),
                                       default=None),
        "memory_mb": memory,
        "memory_growth_second_half_mb": (half[-1] - half[0]) if half else 0.0,
        "log_mb": log_bytes / 2 ** 20,
        "wall_time": wall,
        "cpu_time": cpu,
        "num_steps": log.num_steps,
    }
    return report


def check(report: dict) -> list[str]:
    """The failed checks (empty: all pass)."""
    failures = []
    if report["diverged"] or report["fault"]:
        failures.append("the run diverged or faulted")
    # The cycles repeat, so their peaks are equal up to the disturbance's
    # and the trajectory's phase: "no larger" to GAIN_TOLERANCE.
    for name in ("a_hat", "b_hat"):
        last, first = report[f"max_{name}_last"], report[f"max_{name}_first"]
        if last > first * (1.0 + GAIN_TOLERANCE):
            failures.append(
                f"max ‖{name}‖ over the last window ({last:.6g}) exceeds the"
                f" first ({first:.6g}) by more than {GAIN_TOLERANCE:.0%}")
    if report["events_never_back_in_ball"]:
        failures.append("not back in the ball after: "
                        + "; ".join(report["events_never_back_in_ball"]))
    between = report["max_error_between_events"]
    if between is None or between > report["ball_radius"]:
        failures.append(f"error between events {between} exceeds the ball "
                        f"{report['ball_radius']}")
    # Flat memory: over the second half, growth within the logs' own size
    # (they grow linearly, decimated) plus 32 MB of allocator slack.
    if report["memory_growth_second_half_mb"] > report["log_mb"] + 32.0:
        failures.append(
            f"memory grew {report['memory_growth_second_half_mb']:.1f} MB "
            f"over the second half (logs: {report['log_mb']:.1f} MB)")
    return failures


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default="iiwa14_soak",
                        help="a scenario whose events are one cycle")
    parser.add_argument("--duration", type=float, default=3600.0,
                        help="simulated seconds (default one hour)")
    parser.add_argument("--cycle", type=float, default=20.0,
                        help="the cycle's period (s)")
    parser.add_argument("--log-period", type=float, default=0.05,
                        help="log decimation (s)")
    parser.add_argument("--window", type=float, default=None,
                        help="first/last window (s; default 600 or a sixth)")
    parser.add_argument("--json", help="also write the report here")
    args = parser.parse_args(argv)
    scenario = make_soak(args.scenario, args.duration, args.cycle,
                         args.log_period)
    report = run_soak(scenario, args.window)
    failures = check(report)
    report["failures"] = failures
    shown = {k: v for k, v in report.items() if k != "memory_mb"}
    mem = report["memory_mb"]
    shown["memory_mb (start, middle, end)"] = [
        round(mem[0][1], 1), round(mem[len(mem) // 2][1], 1),
        round(mem[-1][1], 1)]
    for key, value in shown.items():
        print(f"{key:40} {value}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(report, f, indent=2,
                      default=lambda v: None if isinstance(v, float)
                      and not math.isfinite(v) else str(v))
    print("PASS" if not failures else "FAIL: " + " | ".join(failures))
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
