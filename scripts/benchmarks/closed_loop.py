"""Table 2, closed-loop CPU time (median over repetitions) against the
floor and against the project's IDC loop in the same run, steps,
evaluations and µs per evaluation, for the continuous plant and a discrete
plant at 1 kHz."""

from __future__ import annotations

import statistics

from rsdac_drake import load_plant

from .runner import CONTROLLERS, Table, demo_cases, run


def closed_loop_table(reps, duration, robots, measured):
    table = Table(
        "Closed loop (RK3, accuracy 1e-4, logs every 10 ms)",
        ["robot", "plant", "controller", "CPU (s, median)",
         "ratio to floor", "ratio to IDC loop", "steps", "evals",
         "µs per eval", "RMS ‖e‖, 2nd half (rad)"])
    kinds = ("floor",) + CONTROLLERS
    for robot in robots:
        setup, params = demo_cases()[robot]
        nominal = load_plant(setup.robot.nominal_url)
        for plant_name, time_step in (("continuous", 0.0),
                                      ("discrete 1 kHz", 1e-3)):
            results = {kind: [] for kind in kinds}
            for _ in range(reps):
                for kind in kinds:  # interleaved
                    results[kind].append(run(kind, setup, params, nominal,
                                              duration, time_step))
            floor = statistics.median(r.cpu for r in results["floor"])
            idc = statistics.median(r.cpu for r in results["idc"])
            for kind in kinds:
                cpu = statistics.median(r.cpu for r in results[kind])
                first = results[kind][0]
                rms = "–" if kind == "floor" else f"{first.rms:.2e}"
                table.row(robot, plant_name, kind, f"{cpu:.3f}",
                          f"{cpu / floor:.2f}", f"{cpu / idc:.2f}",
                          first.steps, first.evaluations,
                          f"{1e6 * cpu / first.evaluations:.0f}", rms)
                measured[f"{robot} {plant_name} {kind} / floor"] = \
                    cpu / floor
                measured[f"{robot} {plant_name} {kind} / idc"] = cpu / idc
    return table
