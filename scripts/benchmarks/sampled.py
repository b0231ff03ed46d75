"""Table 5, the sampled controller (1 kHz) per ξ mode (two-link arm,
continuous plant), as the run gets longer."""

from __future__ import annotations

import dataclasses
import gc
import statistics

from rsdac_drake import (RobustAdaptiveController, load_plant,
                         simulate_closed_loop)

from .runner import LOG_PERIOD, Table, demo_cases


def sampled_table(reps, durations):
    """Sampled RDAC (1 kHz) on the two-link arm, continuous plant: the cost
    per simulated second for each ξ mode as the run gets longer."""
    setup, base = demo_cases()["two_link"]
    nominal = load_plant(setup.robot.nominal_url)
    modes = {
        "discontinuous (α = 0)": dict(xi_alpha=0.0),
        "boundary layer (α = 0.1, β = 0)": dict(xi_alpha=0.1, xi_beta=0.0),
        "continuous (α = 0.1, β = 0.5)": dict(xi_alpha=0.1, xi_beta=0.5),
    }
    table = Table("Sampled RDAC (1 kHz) per ξ mode (two-link, continuous "
                   "plant)", ["ξ mode", "simulated s", "CPU (s, median)",
                              "CPU per simulated s",
                              "steps per simulated s"])
    for mode, changes in modes.items():
        params = dataclasses.replace(base, **changes)
        for duration in durations:
            cpus, steps = [], 0
            for _ in range(reps):
                gc.collect()
                controller = RobustAdaptiveController(nominal, params,
                                                      sample_period=1e-3)
                log = simulate_closed_loop(
                    setup.robot.true_url, controller, setup.trajectory,
                    duration=duration, uncertainty=setup.make_uncertainty(),
                    initial_error=setup.initial_error, log_period=LOG_PERIOD)
                cpus.append(log.cpu_time)
                steps = log.num_steps
            cpu = statistics.median(cpus)
            table.row(mode, f"{duration:g}", f"{cpu:.3f}",
                      f"{cpu / duration:.3f}", f"{steps / duration:.0f}")
    return table
