#!/usr/bin/env python3
"""The main demo: RDAC against Drake's InverseDynamicsController and against
RDAC without its robust term, on the mismatched two-link arm.

Prints a metrics table and writes a PNG of the tracking errors and torques.

    python scripts/demo.py [--duration 10] [--out demo-results]
"""

import argparse
import sys
from pathlib import Path

from rsdac_drake.study.demo import metrics_table, run_demo, two_link_setup
from rsdac_drake.study.plots import plot_comparison


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0,
                        help="simulated seconds (default 10)")
    parser.add_argument("--out", type=Path, default=Path("demo-results"),
                        help="folder for the PNG (default demo-results/)")
    args = parser.parse_args(argv)
    setup = two_link_setup()
    if args.duration <= setup.settle_time:
        parser.error(f"--duration must exceed the settling time "
                     f"{setup.settle_time} s")
    print(f"Simulating {args.duration:g} s of the mismatched two-link arm "
          "with rdac, idc and rdac_nominal ...", flush=True)
    logs = run_demo(duration=args.duration, setup=setup)
    print()
    print(f"Metrics (settling time {setup.settle_time:g} s):")
    print(metrics_table(logs, setup.settle_time))
    png = plot_comparison(logs.values(), args.out / "demo_tracking.png",
                          title="Two-link arm, mismatched model: tracking "
                          "error and torque")
    print(f"\nWrote {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
