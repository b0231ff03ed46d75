#!/usr/bin/env python3
"""Benchmark of campaigns (docs/campaigns.md, docs/performance.md):

1. what diagram reuse saves: the same two-link draws (only the true robot's
   masses and payload vary) run in this process with each worker's diagram
   cache on, and with a new diagram for every run;
2. scaling and overhead: a two-link campaign (RDAC and IDC on every draw) on
   a LocalCluster of 1 and of 2 worker processes: draws per second, and the
   campaign's wall time per draw against the simulation time of the draw's
   runs alone (1 worker);
3. throughput of the shipped iiwa box (4 s per draw, RDAC and IDC): a
   prefix of its draws on 2 workers, extrapolated to 1000 draws.

    python scripts/benchmark_campaign.py [--quick] [--iiwa-draws 16]
    python scripts/benchmark.py --campaign      # the same, from the main one
"""

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

from rsdac_drake.study import campaign as cp
from rsdac_drake.study.campaign_worker import STATS, run_task

TWO_LINK = """\
description: benchmark campaign
scenario: two_link_xi_boundary_layer
draws: {draws}
seed: 1
dimensions:
  - {{name: robot.mismatch.mass_scale, range: [0.7, 1.3]}}
  - {{name: robot.mismatch.payload_mass, range: [0.0, 1.0]}}
controllers: [rdac, idc]
duration: {duration}
certify: {certify}
"""


def _campaign(folder, draws, duration, certify=True):
    path = Path(folder) / f"bench_{draws}_{duration}_{certify}.yaml"
    path.write_text(TWO_LINK.format(draws=draws, duration=duration,
                                    certify=str(certify).lower()))
    return cp.load_campaign(path)


def reuse_table(folder, draws: int, duration: float) -> str:
    """Per-run task time with the worker's diagram cache, and without."""
    campaign, scenario = _campaign(folder, draws, duration, certify=False)
    tasks = cp.make_tasks(campaign, scenario, cp.draw_values(campaign))
    run_task(tasks[0])  # imports and first-call costs out of the way
    rows = ["| diagrams | runs | task time per run (s, median) | "
            "simulation per run (s, median) | build per run (s) | "
            "ratio to reuse |", "|---|---|---|---|---|---|"]
    results = {}
    for mode in ("reused", "rebuilt", "reused", "rebuilt"):
        built0, time0 = STATS["built"], STATS["build_time"]
        task_times, sims = [], []
        for task in tasks:
            row = run_task(dict(task, reuse=(mode == "reused")))
            task_times.append(row["task_time"])
            sims.append(row["wall_time"])
        built = STATS["built"] - built0
        results.setdefault(mode, []).append(
            (statistics.median(task_times), statistics.median(sims),
             (STATS["build_time"] - time0) / len(tasks), built))
    base = min(r[0] for r in results["reused"])
    for mode in ("reused", "rebuilt"):
        task, sim, build, built = min(results[mode])
        rows.append(f"| {mode} ({built} built) | {len(tasks)} | {task:.4f} |"
                    f" {sim:.4f} | {build:.4f} | {task / base:.3f} |")
    return "\n".join(rows)


def scaling_table(folder, draws: int, duration: float, certify: bool) -> str:
    """Draws per second on 1 and 2 local workers, and the overhead."""
    campaign, scenario = _campaign(folder, draws, duration, certify)
    rows = ["| workers | draws | wall (s) | draws per s | speed-up | "
            "Σ simulation / workers (s) | wall per draw / simulation per "
            "draw |", "|---|---|---|---|---|---|---|"]
    rates = {}
    for workers in (1, 2):
        client, cluster = cp.start_client(workers)
        try:
            client.run(lambda: __import__("rsdac_drake.study.campaign_worker"))
            out = Path(folder) / f"scale_{workers}_{certify}"
            start = time.perf_counter()
            frame = cp.run_campaign(campaign, scenario, out, client=client,
                                    force=True, report=False)
            wall = time.perf_counter() - start
        finally:
            client.close()
            cluster.close()
        rates[workers] = draws / wall
        simulation = float(frame["wall_time"].sum())
        rows.append(f"| {workers} | {draws} | {wall:.2f} | "
                    f"{rates[workers]:.3f} | "
                    f"{rates[workers] / rates[1]:.2f} | "
                    f"{simulation / workers:.2f} | "
                    f"{wall * workers / simulation:.3f} |")
    return "\n".join(rows)


def iiwa_table(folder, draws: int) -> str:
    """The shipped iiwa box: a prefix of its draws on 2 workers."""
    import dataclasses
    campaign, scenario = cp.load_campaign("iiwa14_box")
    prefix = dataclasses.replace(campaign, draws=draws)
    prefix._folder = campaign.folder
    client, cluster = cp.start_client(2)
    try:
        client.run(lambda: __import__("rsdac_drake.study.campaign_worker"))
        start = time.perf_counter()
        frame = cp.run_campaign(prefix, scenario, Path(folder) / "iiwa",
                                client=client, force=True, report=False)
        wall = time.perf_counter() - start
    finally:
        client.close()
        cluster.close()
    by = frame.groupby("controller")
    sim = by["wall_time"].median()
    task = by["task_time"].median()
    cpu = by["cpu_time"].median()
    per_draw = float(frame["cpu_time"].sum()) / draws
    rows = ["| draws | wall (s) | draws per s | 1000 draws (min, "
            "extrapolated) | RDAC simulation / task / CPU (s, median) | IDC "
            "simulation / task / CPU (s, median) | CPU s per draw | 1000 "
            "draws on 2 idle cores (min, from CPU time) | finished runs |",
            "|---|---|---|---|---|---|---|---|---|"]
    rows.append(f"| {draws} | {wall:.1f} | {draws / wall:.3f} | "
                f"{1000 * wall / draws / 60:.1f} | {sim['rdac']:.2f} / "
                f"{task['rdac']:.2f} / {cpu['rdac']:.2f} | {sim['idc']:.2f} /"
                f" {task['idc']:.2f} / {cpu['idc']:.2f} | {per_draw:.2f} | "
                f"{1000 * per_draw / 2 / 60:.1f} |"
                f" {int((frame['status'] == 'ok').sum())} / {len(frame)} |")
    return "\n".join(rows)


def section(quick: bool = False, iiwa_draws: int = 16) -> str:
    """The campaign section of the benchmark, as Markdown."""
    from importlib.metadata import version
    parts = [f"drake {version('drake')}, Python "
             f"{platform.python_version()}, {platform.machine()}, "
             f"{os.cpu_count()} cores"]
    with tempfile.TemporaryDirectory(prefix="rsdac-bench-") as folder:
        draws, duration = (4, 1.0) if quick else (8, 2.0)
        parts += ["", "### Diagram reuse (two-link, masses and payload "
                  f"vary, {duration:g} s, RDAC and IDC, in one process)", "",
                  reuse_table(folder, draws, duration)]
        draws = 8 if quick else 24
        for certify in (False, True):
            parts += ["", f"### Scaling (two-link, {duration:g} s, RDAC and "
                      f"IDC, certificates {'on' if certify else 'off'})", "",
                      scaling_table(folder, draws, duration, certify)]
        parts += ["", "### Throughput (the shipped iiwa box, 4 s per draw, "
                  "RDAC and IDC, 2 workers)", "",
                  iiwa_table(folder, 4 if quick else iiwa_draws)]
    return "\n".join(parts)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="fewer and shorter draws")
    parser.add_argument("--iiwa-draws", type=int, default=16,
                        help="iiwa box draws to time (default 16)")
    args = parser.parse_args(argv)
    print("## Campaigns\n")
    print(section(args.quick, args.iiwa_draws))
    return 0


if __name__ == "__main__":
    sys.exit(main())
