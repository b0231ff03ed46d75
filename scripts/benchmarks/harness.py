"""Table 1, the harness (iiwa 14, continuous plant, 5 × the repetitions):
the floor against the project's own IDC loop (``simulate_closed_loop``)
with and without its logs (periodic loggers, and the dense logs that do not
cut steps, every 10 ms and every 2 ms) and its monitor, with the Python
trajectory source and T_u the C++ ones replaced, and the RDAC loops without
logs; then what the dense logs cost after each run."""

from __future__ import annotations

import statistics

from pydrake.systems.framework import BasicVector, LeafSystem

from rsdac_drake import load_plant

from .runner import Table, demo_cases, run


class _PythonTrajectory:
    """Hides the trajectory's type: the project's source then evaluates it
    in Python (the form every trajectory had before the C++ sources)."""

    def __init__(self, trajectory):
        self._trajectory = trajectory
        self.num_joints = trajectory.num_joints

    def eval(self, t):
        return self._trajectory.eval(t)


class _PythonUncertainty(LeafSystem):
    """The demo's T_u computed in a Python LeafSystem (the form T_u had
    before the C++ block)."""

    def __init__(self, setup):
        super().__init__()
        block = setup.make_uncertainty()
        n = setup.trajectory.num_joints
        self._state = self.DeclareVectorInputPort("state", BasicVector(2 * n))

        def T_u(context):
            return block.T_u(context.get_time(),
                             self._state.Eval(context)[n:])
        self.DeclareVectorOutputPort(
            "generalized_force", BasicVector(n),
            lambda context, output: output.SetFromVector(-T_u(context)))
        self.DeclareVectorOutputPort(
            "uncertainty", BasicVector(n),
            lambda context, output: output.SetFromVector(T_u(context)))


def harness_table(reps, duration, measured):
    """The iiwa's continuous loop: the floor against the project's IDC loop
    in its variants."""
    setup, params = demo_cases()["iiwa14"]
    nominal = load_plant(setup.robot.nominal_url)
    periodic = {"log_mode": "periodic"}
    variants = {
        "floor (C++ only, no T_u, no logs)": ("floor", {}),
        "IDC loop, logs every 10 ms": ("idc", periodic),
        "IDC loop, logs every 10 ms, dense": ("idc", {"log_mode": "dense"}),
        "IDC loop, logs every 2 ms (the default), periodic": (
            "idc", {"log_period": 2e-3, **periodic}),
        "IDC loop, logs every 2 ms (the default), dense": (
            "idc", {"log_period": 2e-3, "log_mode": "dense"}),
        "IDC loop, no logs (log period > duration)": (
            "idc", {"log_period": 10.0 * duration, **periodic}),
        "IDC loop + monitor (error_cap, progress), dense logs": (
            "idc", {"error_cap": 3.0, "progress": lambda t: None}),
        "IDC loop, Python source and T_u (before)": (
            "idc", {"python": True, **periodic}),
        "RDAC loop (table), no logs": (
            "rdac_table", {"log_period": 10.0 * duration, **periodic}),
        "RDAC loop (table), logs every 10 ms, dense": (
            "rdac_table", {"log_mode": "dense"}),
        "RDAC loop (online), no logs": (
            "rdac", {"log_period": 10.0 * duration, **periodic}),
    }
    results = {name: [] for name in variants}
    # These runs are short: five times the repetitions, for steadier
    # medians of the small differences this table is about.
    for _ in range(5 * reps):
        for name, (kind, options) in variants.items():  # interleaved
            options = dict(options)
            if options.pop("python", False):
                options["trajectory"] = _PythonTrajectory(setup.trajectory)
                options["uncertainty"] = _PythonUncertainty(setup)
            results[name].append(run(kind, setup, params, nominal, duration,
                                      0.0, **options))
    table = Table("The harness (iiwa 14, continuous plant)",
                   ["diagram", "CPU (s, median)", "ratio to floor", "steps",
                    "derivative evals", "µs per eval"])
    floor = statistics.median(r.cpu for r in
                              results["floor (C++ only, no T_u, no logs)"])
    for name, runs in results.items():
        cpu = statistics.median(r.cpu for r in runs)
        first = runs[0]
        table.row(name, f"{cpu:.3f}", f"{cpu / floor:.2f}", first.steps,
                  first.evaluations, f"{1e6 * cpu / first.evaluations:.0f}")
        measured[f"harness: {name}"] = cpu / floor
    logs = Table("The dense logs' own cost (the same runs)",
                  ["diagram", "samples", "log CPU (s, median)",
                   "µs per sample", "share of the run's CPU"])
    for name, runs in results.items():
        if runs[0].log_mode != "dense":
            continue
        log_cpu = statistics.median(r.log_cpu for r in runs)
        cpu = statistics.median(r.cpu for r in runs)
        logs.row(name, runs[0].samples, f"{log_cpu:.4f}",
                 f"{1e6 * log_cpu / runs[0].samples:.1f}",
                 f"{log_cpu / cpu:.2f}")
    return table
