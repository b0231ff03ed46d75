#!/usr/bin/env python3
"""Benchmark: RDAC against Drake's InverseDynamicsController, in one process.

Runs the same closed loop (the demo set-ups of rsdac_drake.demo: the
mismatched two-link arm and the mismatched iiwa 14, boundary-layer ξ) with
each controller, interleaved, several times, and prints Markdown tables:

1. closed-loop wall time (median over repetitions), the ratio to IDC in the
   same run, simulator steps, controller evaluations and µs per evaluation,
   for the continuous plant and a discrete plant at 1 kHz;
2. the cost per controller evaluation alone (a fixed context, inputs changed
   every call), for 2 and 7 joints;
3. how the cost grows with simulated duration.

    python scripts/benchmark.py [--reps 3] [--duration 4] [--quick] [--campaign]

Controllers: ``rdac`` (online nominal model), ``rdac_table`` (the off-line
feedforward table, paper feature ii), ``rdac_1khz`` (sampled at 1 kHz),
``idc`` (Drake's InverseDynamicsController, C++).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import sys
import time

import numpy as np

from rsdac_drake import (NominalFeedforwardTable, RobustAdaptiveController,
                         load_plant, make_idc, simulate_closed_loop)
from rsdac_drake.demo import iiwa_params, iiwa_setup, two_link_setup
from rsdac_drake.params import RdacParams

CONTROLLERS = ("rdac", "rdac_table", "rdac_1khz", "idc")


class _CountingRdac(RobustAdaptiveController):
    """Counts evaluations of the law (cache-entry computations)."""

    def __init__(self, *args, **kwargs):
        self.evaluations = 0
        super().__init__(*args, **kwargs)

    def _calc_solution(self, context, value):
        self.evaluations += 1
        super()._calc_solution(context, value)


def _cases():
    return {
        "two_link": (two_link_setup(), RdacParams()),
        "iiwa14": (iiwa_setup(), iiwa_params()),
    }


def _make(kind, nominal, params, setup, duration):
    if kind == "idc":
        return make_idc(nominal, params, setup.trajectory.eval(0.0)[0])
    if kind == "rdac":
        return _CountingRdac(nominal, params)
    if kind == "rdac_1khz":
        return _CountingRdac(nominal, params, sample_period=1e-3)
    table = NominalFeedforwardTable.from_trajectory(
        nominal, setup.trajectory, np.linspace(0.0, duration, 
                                               int(duration * 1000) + 1))
    return _CountingRdac(nominal, params, feedforward=table)


def _run(kind, setup, params, nominal, duration, time_step):
    controller = _make(kind, nominal, params, setup, duration)
    log = simulate_closed_loop(
        setup.robot.true_url, controller, setup.trajectory,
        duration=duration, uncertainty=setup.make_uncertainty(),
        initial_error=setup.initial_error, time_step=time_step,
        log_period=0.01)
    if kind == "idc":
        # IDC is evaluated once per derivative evaluation (continuous
        # plant) or once per plant step (discrete plant).
        evaluations = (log.num_derivative_evaluations if time_step == 0.0
                       else log.num_steps)
    else:
        evaluations = controller.evaluations
    error = float(np.sqrt(np.mean(np.sum(log.e[log.t >= 2.0] ** 2, axis=1))))
    return log.wall_time, log.num_steps, evaluations, error


def closed_loop_table(reps, duration, robots):
    rows = ["| robot | plant | controller | wall (s, median) | ratio to IDC "
            "| steps | controller evals | µs per eval (wall / evals) | "
            "RMS ‖e‖ after 2 s (rad) |",
            "|---|---|---|---|---|---|---|---|---|"]
    for robot in robots:
        setup, params = _cases()[robot]
        nominal = load_plant(setup.robot.nominal_url)
        for plant_name, time_step in (("continuous", 0.0),
                                      ("discrete 1 kHz", 1e-3)):
            results = {kind: [] for kind in CONTROLLERS}
            for _ in range(reps):
                for kind in CONTROLLERS:  # interleaved
                    results[kind].append(_run(kind, setup, params, nominal,
                                              duration, time_step))
            idc_wall = statistics.median(r[0] for r in results["idc"])
            for kind in CONTROLLERS:
                walls = [r[0] for r in results[kind]]
                wall = statistics.median(walls)
                _, steps, evaluations, error = results[kind][0]
                rows.append(
                    f"| {robot} | {plant_name} | {kind} | {wall:.3f} | "
                    f"{wall / idc_wall:.2f} | {steps} | {evaluations} | "
                    f"{1e6 * wall / max(evaluations, 1):.0f} | {error:.2e} |")
            print(rows[-1], file=sys.stderr, flush=True)
    return "\n".join(rows)


def _time_evaluations(system, context, set_inputs, count):
    """µs per output evaluation, inputs changed before every call."""
    port = system.GetOutputPort("generalized_force")
    start = time.perf_counter()
    for k in range(count):
        set_inputs(k)
        port.Eval(context)
    return 1e6 * (time.perf_counter() - start) / count


def evaluation_table(count):
    rows = ["| robot | n | controller | µs per evaluation | ratio to IDC |",
            "|---|---|---|---|---|"]
    for robot, (setup, params) in _cases().items():
        nominal = load_plant(setup.robot.nominal_url)
        n = nominal.num_velocities()
        table = NominalFeedforwardTable.from_trajectory(
            nominal, setup.trajectory, np.linspace(0.0, 1.0, 1001))
        systems = {
            "rdac": RobustAdaptiveController(nominal, params),
            "rdac_table": RobustAdaptiveController(nominal, params,
                                                   feedforward=table),
            "idc": make_idc(nominal, params, setup.trajectory.eval(0.0)[0]),
        }
        rng = np.random.default_rng(0)
        states = rng.normal(0.0, 0.3, (count, 2 * n))
        costs = {}
        for kind, system in systems.items():
            context = system.CreateDefaultContext()
            inputs = [system.GetInputPort(name) for name in (
                "estimated_state", "desired_state", "desired_acceleration")]

            def set_inputs(k, context=context, inputs=inputs):
                t = (k % 1000) * 1e-3
                q_d, v_d, a_d = setup.trajectory.eval(t)
                context.SetTime(t)
                inputs[0].FixValue(context, np.concatenate([q_d, v_d])
                                   + 0.05 * states[k])
                inputs[1].FixValue(context, np.concatenate([q_d, v_d]))
                inputs[2].FixValue(context, a_d)

            # Cost of the input changes alone, subtracted below.
            start = time.perf_counter()
            for k in range(count):
                set_inputs(k)
            overhead = 1e6 * (time.perf_counter() - start) / count
            costs[kind] = _time_evaluations(system, context, set_inputs,
                                            count) - overhead
        for kind, cost in costs.items():
            rows.append(f"| {robot} | {n} | {kind} | {cost:.1f} | "
                        f"{cost / costs['idc']:.2f} |")
    return "\n".join(rows)


def duration_table(reps, durations):
    setup, params = _cases()["iiwa14"]
    nominal = load_plant(setup.robot.nominal_url)
    rows = ["| simulated s | controller | wall (s, median) | wall per "
            "simulated s | ratio to IDC |", "|---|---|---|---|---|"]
    for duration in durations:
        walls = {kind: [] for kind in CONTROLLERS}
        for _ in range(reps):
            for kind in CONTROLLERS:
                walls[kind].append(_run(kind, setup, params, nominal,
                                        duration, 0.0)[0])
        idc = statistics.median(walls["idc"])
        for kind in CONTROLLERS:
            wall = statistics.median(walls[kind])
            rows.append(f"| {duration:g} | {kind} | {wall:.3f} | "
                        f"{wall / duration:.3f} | {wall / idc:.2f} |")
        print(rows[-1], file=sys.stderr, flush=True)
    return "\n".join(rows)


def sampled_table(reps, durations):
    """Sampled RDAC (1 kHz) on the two-link arm, continuous plant: the cost
    per simulated second for each ξ mode as the run gets longer."""
    setup, base = _cases()["two_link"]
    nominal = load_plant(setup.robot.nominal_url)
    modes = {
        "discontinuous (α = 0)": dict(xi_alpha=0.0),
        "boundary layer (α = 0.1, β = 0)": dict(xi_alpha=0.1, xi_beta=0.0),
        "continuous (α = 0.1, β = 0.5)": dict(xi_alpha=0.1, xi_beta=0.5),
    }
    rows = ["| ξ mode | simulated s | wall (s, median) | wall per simulated "
            "s | steps per simulated s |", "|---|---|---|---|---|"]
    for mode, changes in modes.items():
        params = dataclasses.replace(base, **changes)
        for duration in durations:
            walls, steps = [], 0
            for _ in range(reps):
                controller = RobustAdaptiveController(nominal, params,
                                                      sample_period=1e-3)
                log = simulate_closed_loop(
                    setup.robot.true_url, controller, setup.trajectory,
                    duration=duration, uncertainty=setup.make_uncertainty(),
                    initial_error=setup.initial_error, log_period=0.01)
                walls.append(log.wall_time)
                steps = log.num_steps
            wall = statistics.median(walls)
            rows.append(f"| {mode} | {duration:g} | {wall:.3f} | "
                        f"{wall / duration:.3f} | {steps / duration:.0f} |")
            print(rows[-1], file=sys.stderr, flush=True)
    return "\n".join(rows)


def campaign_section(quick: bool) -> str:
    """The campaign benchmark (scripts/benchmark_campaign.py)."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from benchmark_campaign import section
    return section(quick)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--quick", action="store_true",
                        help="one repetition, 2 s, iiwa only")
    parser.add_argument("--campaign", action="store_true",
                        help="also run the campaign section "
                        "(scripts/benchmark_campaign.py)")
    args = parser.parse_args(argv)
    reps, duration, robots = args.reps, args.duration, ("two_link", "iiwa14")
    durations = (2.0, 4.0, 8.0)
    if args.quick:
        reps, duration, robots, durations = 1, 2.0, ("iiwa14",), (1.0, 2.0)
    from importlib.metadata import version
    print(f"drake {version('drake')}, Python {platform.python_version()}, "
          f"{platform.machine()}, {os.cpu_count()} cores; {reps} "
          f"repetitions, {duration:g} s simulated\n")
    print("## Closed loop (RK3, accuracy 1e-4, logs every 10 ms)\n")
    print(closed_loop_table(reps, duration, robots))
    print("\n## One controller evaluation\n")
    print(evaluation_table(2000 if not args.quick else 500))
    print("\n## Cost against simulated duration (iiwa 14, continuous)\n")
    print(duration_table(reps, durations))
    print("\n## Sampled RDAC (1 kHz) per ξ mode (two-link, continuous "
          "plant)\n")
    print(sampled_table(reps, (2.0, 8.0) if args.quick else
                        (2.0, 8.0, 32.0)))
    if args.campaign:
        print("\n## Campaigns\n")
        print(campaign_section(args.quick))
    return 0


if __name__ == "__main__":
    sys.exit(main())
