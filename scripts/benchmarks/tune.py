"""The tuning table: one tuning study (``rsdac-drake tune``, docs/tuning.md) timed
whole: its wall time, the trials, the draws, the runs and runs per second,
the validation's share, and the study's wall time with the tune file's own
number of trials extrapolated from the measured time per trial. Not in the
default tables (``--tables tune``): a study takes minutes (``two_link``) to
an hour or more (``iiwa14_box``)."""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

from rsdac_drake.study.tune import load_tune, run_tune

from .runner import Table


def tune_table(name: str, trials: int | None, workers: int, measured):
    """Runs the tune ``name`` (a shipped tune or a file) with ``trials``
    per controller (None: the file's) on ``workers`` local workers, in a
    temporary folder."""
    tune, campaign, scenario, spaces = load_tune(name, trials)
    budget = load_tune(name)[0].trials
    table = Table(f"Tuning study ({name}, {workers} workers)",
                  ["controllers", "trials per controller", "draws per "
                   "trial", "validation draws", "runs", "wall time (s)",
                   "validation and set-up (s)", "runs per second",
                   "CPU per run (s, median)",
                   f"wall time at {budget} trials (min, extrapolated)"])
    rounds = []

    def progress(done, total, best, elapsed):
        rounds.append(elapsed)

    import pandas as pd
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "out"
        start = time.perf_counter()
        run_tune(tune, campaign, scenario, spaces, out, workers=workers,
                 progress=progress)
        wall = time.perf_counter() - start
        frames = [pd.read_parquet(out / f"{part}.parquet")
                  for part in ("trials", "validation")]
    runs = sum(len(frame) for frame in frames)
    cpu = statistics.median(
        float(x) for frame in frames for x in frame["cpu_time"].dropna())
    tuning = rounds[-1]
    full = wall + (budget - tune.trials) * tuning / tune.trials
    table.row(len(spaces), tune.trials, tune.draws, tune.validation_draws,
              runs, f"{wall:.0f}", f"{wall - tuning:.0f}",
              f"{runs / wall:.2f}", f"{cpu:.2f}", f"{full / 60:.1f}")
    measured[f"tune {name} wall s"] = wall
    measured[f"tune {name} wall s at {budget} trials"] = full
    return table
