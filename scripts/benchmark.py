#!/usr/bin/env python3
"""Benchmark: RDAC against Drake's InverseDynamicsController and a floor.

The tables live in scripts/benchmarks/ (one module per table, their shared
runner, the command line); this file runs them:

    python scripts/benchmark.py [--reps 3] [--duration 4] [--quick]
                                [--tables harness closed_loop ...]
                                [--campaign]
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from benchmarks.__main__ import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
