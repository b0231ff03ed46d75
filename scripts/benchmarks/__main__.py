"""The benchmark's command line: ``python scripts/benchmark.py`` or, from
scripts/, ``python -m benchmarks`` (the options in the package's
docstring)."""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from importlib.metadata import version

from . import __doc__ as OVERVIEW
from .anatomy import anatomy_table
from .closed_loop import closed_loop_table
from .duration import duration_table
from .evaluation import evaluation_table
from .harness import harness_table
from .runner import SCRIPTS
from .sampled import sampled_table
from .sampled_discrete import sampled_discrete_table
from .stiff import stiff_table
from .stiff_campaign import stiff_campaign_table
from .targets import targets_table
from .tune import tune_table

TABLES = ("harness", "closed_loop", "evaluation", "duration", "sampled",
          "anatomy", "sampled_discrete", "stiff", "stiff_campaign", "tune")
"""Every table, in the order they run; all but ``tune`` by default."""


def campaign_section(quick: bool) -> str:
    """The campaign benchmark (scripts/benchmark_campaign.py)."""
    sys.path.insert(0, str(SCRIPTS))
    from benchmark_campaign import section
    return section(quick)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=OVERVIEW.splitlines()[0])
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--quick", action="store_true",
                        help="one repetition, 2 s, iiwa only")
    parser.add_argument("--tables", nargs="+", choices=TABLES,
                        default=[t for t in TABLES if t != "tune"],
                        help="the tables to measure (default: all but "
                        "tune, a whole tuning study); the targets table "
                        "follows from them")
    parser.add_argument("--tune", default="two_link",
                        help="the tune table's study: a shipped tune's name "
                        "or a tune file (default: two_link)")
    parser.add_argument("--tune-trials", type=int, default=None,
                        help="trials per controller in the tune table "
                        "(default: the tune file's)")
    parser.add_argument("--workers", type=int, default=2,
                        help="the tune table's local Dask workers")
    parser.add_argument("--scenario-duration", type=float, default=3.0,
                        help="the stiff table runs each shipped scenario "
                        "for at most this many simulated seconds")
    parser.add_argument("--stiff-draws", type=int, default=16,
                        help="the stiff_campaign table's draws (default 16; "
                        "each of 3 s, RDAC, IDC and PD+G, on 2 workers)")
    parser.add_argument("--campaign", action="store_true",
                        help="also run the campaign section "
                        "(scripts/benchmark_campaign.py)")
    args = parser.parse_args(argv)
    reps, duration, robots = args.reps, args.duration, ("two_link", "iiwa14")
    durations = (2.0, 4.0, 8.0)
    if args.quick:
        reps, duration, robots, durations = 1, 2.0, ("iiwa14",), (1.0, 2.0)
    count = 200 if args.quick else 500
    print(f"drake {version('drake')}, Python {platform.python_version()}, "
          f"{platform.machine()}, {os.cpu_count()} cores; {reps} "
          f"repetitions, {duration:g} s simulated", flush=True)
    start, cpu_start = time.perf_counter(), time.process_time()
    measured = {}
    tables = {
        "harness": lambda: harness_table(reps, duration, measured),
        "closed_loop": lambda: closed_loop_table(reps, duration, robots,
                                                 measured),
        "evaluation": lambda: evaluation_table(count, measured),
        "duration": lambda: duration_table(reps, durations),
        "sampled": lambda: sampled_table(
            reps, (2.0, 8.0) if args.quick else (2.0, 8.0, 32.0)),
        "anatomy": lambda: anatomy_table(count, measured),
        "sampled_discrete": lambda: sampled_discrete_table(reps, duration,
                                                           measured),
        "stiff": lambda: stiff_table(
            duration, 2.0 if args.quick else args.scenario_duration,
            measured),
        "stiff_campaign": lambda: stiff_campaign_table(
            4 if args.quick else args.stiff_draws,
            1.0 if args.quick else 3.0, 2, measured),
        "tune": lambda: tune_table(args.tune, args.tune_trials,
                                   args.workers, measured),
    }
    for name in TABLES:  # in this order, whatever the order asked
        if name in args.tables:
            tables[name]()
    targets_table(measured)
    if args.campaign:
        print("\n## Campaigns\n")
        print(campaign_section(args.quick))
    print(f"\n(benchmark took {time.perf_counter() - start:.0f} s of wall "
          f"time, {time.process_time() - cpu_start:.0f} s of CPU)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
