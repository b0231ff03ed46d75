#!/usr/bin/env python3
"""The numbers of docs/comparison.md: RDAC against Slotine-Li (and Drake's
InverseDynamicsController) on the comparison scenarios, both robots.

    python scripts/comparison.py [--out comparison-results] [--reuse]
                                 [--duration S] [--evaluations 300]

For each shipped ``compare_*`` scenario it runs ``rsdac-drake compare``
into ``OUT/SCENARIO/`` (``--reuse``: read existing folders instead), then
prints one Markdown table per scenario from the folders' metrics.json, and
a table of the cost per controller evaluation (a fixed context, inputs
changed every call, torque and state derivative evaluated; interleaved
repetitions, the median; ratios to IDC within the same run).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

from rsdac_drake.study import cli
from rsdac_drake.sim.closed_loop import make_controller
from rsdac_drake.control.feedforward import NominalFeedforwardTable
from rsdac_drake.control.params import RdacParams
from rsdac_drake.sim.robots import get_robot, load_plant
from rsdac_drake.baselines.slotine_li import DesiredRegressorTable
from rsdac_drake.sim.trajectories import SinusoidalTrajectory

SCENARIOS = ("compare_two_link_parametric", "compare_two_link_friction",
             "compare_two_link_noise", "compare_iiwa14_parametric",
             "compare_iiwa14_friction", "compare_iiwa14_noise")


def _cell(value, fmt=".3g"):
    return "n/a" if value is None else format(value, fmt)


def scenario_table(folder: Path) -> str:
    metrics = json.loads((folder / "metrics.json").read_text())
    lines = [f"**{metrics['scenario']}** (drake {metrics['drake']}, "
             f"{metrics['duration']:g} s, after-settling metrics from "
             f"{metrics['settle_time']:g} s)", "",
             "| controller | RMS ‖e‖ (rad) | max ‖e‖ (rad) | ∫‖T‖² dt | "
             "TV(T) per s | ‖θ̂ − θ‖/‖θ‖ start → end | steps | wall (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for label, entry in metrics["controllers"].items():
        m = entry["metrics"]
        error = entry.get("parameter_error")
        theta = ("–" if error is None else
                 f"{error['initial']:.3f} → {error['final']:.3f}")
        lines.append(
            f"| {label}{' (diverged)' if entry['diverged'] else ''} | "
            f"{_cell(m.get('rms_error'))} | {_cell(m.get('max_error'))} | "
            f"{_cell(m.get('torque_energy'))} | "
            f"{_cell(m.get('torque_total_variation_rate'))} | {theta} | "
            f"{entry['num_steps']} | {entry['wall_time']:.1f} |")
    return "\n".join(lines)


def evaluation_table(count: int, reps: int = 5) -> str:
    """µs per evaluation (torque + state derivative) at a fixed context."""
    rows = []
    for name in ("two_link", "iiwa14"):
        nominal = load_plant(get_robot(name).nominal_url)
        n = nominal.num_velocities()
        params = RdacParams()
        trajectory = SinusoidalTrajectory(np.zeros(n), np.full(n, 0.3),
                                          np.full(n, 0.3))
        table = DesiredRegressorTable.from_trajectory(
            nominal, trajectory, np.linspace(0.0, 1.0, 101))
        systems = {kind: make_controller(kind, nominal, params)
                   for kind in ("idc", "rdac", "slotine_li",
                                "slotine_li_desired")}
        systems["slotine_li_desired_table"] = make_controller(
            "slotine_li_desired", nominal, params, feedforward=table)
        systems["rdac_table"] = make_controller(
            "rdac", nominal, params,
            feedforward=NominalFeedforwardTable.from_trajectory(
                nominal, trajectory, np.linspace(0.0, 1.0, 101)))
        rng = np.random.default_rng(0)
        inputs = [(rng.uniform(-1, 1, 2 * n), rng.uniform(-1, 1, 2 * n),
                   rng.uniform(-1, 1, n)) for _ in range(count)]
        contexts = {k: s.CreateDefaultContext() for k, s in systems.items()}
        times = {k: [] for k in systems}
        for _ in range(reps):
            for kind, system in systems.items():
                context = contexts[kind]
                ports = [system.GetInputPort(p) for p in (
                    "estimated_state", "desired_state",
                    "desired_acceleration")]
                output = system.GetOutputPort("generalized_force")
                start = time.perf_counter()
                for k, values in enumerate(inputs):
                    context.SetTime(k / count)
                    for port, value in zip(ports, values):
                        port.FixValue(context, value)
                    output.Eval(context)
                    system.EvalTimeDerivatives(context)
                times[kind].append((time.perf_counter() - start) / count)
        idc = statistics.median(times["idc"])
        for kind in systems:
            us = statistics.median(times[kind]) * 1e6
            rows.append(f"| {name} | {kind} | {us:.0f} | "
                        f"{us / (idc * 1e6):.1f} |")
    return "\n".join(["| robot | controller | µs per evaluation | "
                      "ratio to IDC |", "|---|---|---|---|"] + rows)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="comparison-results")
    parser.add_argument("--reuse", action="store_true",
                        help="read existing results folders")
    parser.add_argument("--duration", type=float)
    parser.add_argument("--evaluations", type=int, default=300)
    parser.add_argument("--scenario", action="append",
                        help="only this scenario (repeatable)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    for name in args.scenario or SCENARIOS:
        folder = out / name
        if not args.reuse:
            command = ["compare", name, "--out", str(folder), "--force"]
            if args.duration:
                command += ["--duration", str(args.duration)]
            if cli.main(command) != 0:
                return 1
        print(scenario_table(folder), "\n", flush=True)
    print(evaluation_table(args.evaluations))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
