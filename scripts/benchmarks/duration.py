"""Table 4, how the cost grows with simulated duration (iiwa 14,
continuous plant)."""

from __future__ import annotations

import statistics

from rsdac_drake import load_plant

from .runner import CONTROLLERS, Table, demo_cases, run


def duration_table(reps, durations):
    setup, params = demo_cases()["iiwa14"]
    nominal = load_plant(setup.robot.nominal_url)
    table = Table("Cost against simulated duration (iiwa 14, continuous)",
                   ["simulated s", "controller", "CPU (s, median)",
                    "CPU per simulated s", "ratio to IDC loop"])
    for duration in durations:
        cpus = {kind: [] for kind in CONTROLLERS}
        for _ in range(reps):
            for kind in CONTROLLERS:
                cpus[kind].append(run(kind, setup, params, nominal,
                                        duration, 0.0).cpu)
        idc = statistics.median(cpus["idc"])
        for kind in CONTROLLERS:
            cpu = statistics.median(cpus[kind])
            table.row(f"{duration:g}", kind, f"{cpu:.3f}",
                      f"{cpu / duration:.3f}", f"{cpu / idc:.2f}")
    return table
