"""Table 3, the cost per controller evaluation alone (a fixed context,
inputs changed every call), for 2 and 7 joints."""

from __future__ import annotations

import gc
import statistics
import time

import numpy as np

from rsdac_drake import (NominalFeedforwardTable, RobustAdaptiveController,
                         load_plant, make_idc)

from .runner import Table, demo_cases


def _time_evaluations(system, context, set_inputs, count):
    """µs per output evaluation, inputs changed before every call."""
    port = system.GetOutputPort("generalized_force")
    start = time.process_time()
    for k in range(count):
        set_inputs(k)
        port.Eval(context)
    return 1e6 * (time.process_time() - start) / count


def evaluation_table(count, measured):
    table = Table("One controller evaluation",
                   ["robot", "n", "controller", "µs per evaluation",
                    "ratio to IDC"])
    for robot, (setup, params) in demo_cases().items():
        nominal = load_plant(setup.robot.nominal_url)
        n = nominal.num_velocities()
        feedforward = NominalFeedforwardTable.from_trajectory(
            nominal, setup.trajectory, np.linspace(0.0, 1.0, 1001))
        systems = {
            "rdac": RobustAdaptiveController(nominal, params),
            "rdac_table": RobustAdaptiveController(nominal, params,
                                                   feedforward=feedforward),
            "idc": make_idc(nominal, params, setup.trajectory.eval(0.0)[0]),
        }
        rng = np.random.default_rng(0)
        states = rng.normal(0.0, 0.3, (count, 2 * n))
        setters = {}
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

            setters[kind] = (system, context, set_inputs)
        # Blocks of calls, the kinds interleaved: each block's cost with
        # the output evaluated minus the same block's input changes alone;
        # the median over blocks.
        blocks = {kind: [] for kind in systems}
        for _ in range(9):
            for kind, (system, context, set_inputs) in setters.items():
                gc.collect()
                start = time.process_time()
                for k in range(count):
                    set_inputs(k)
                overhead = 1e6 * (time.process_time() - start) / count
                blocks[kind].append(_time_evaluations(
                    system, context, set_inputs, count) - overhead)
        costs = {kind: statistics.median(values)
                 for kind, values in blocks.items()}
        for kind, cost in costs.items():
            table.row(robot, n, kind, f"{cost:.1f}",
                      f"{cost / costs['idc']:.2f}")
            measured[f"{robot} eval {kind} / idc"] = cost / costs["idc"]
    return table
