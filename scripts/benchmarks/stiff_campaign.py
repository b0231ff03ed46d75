"""Table 8b, a stiff campaign end to end: a campaign over the box of the
light-wrist arm of tests/light_wrist_arm.py (RDAC, IDC and PD+G on every
draw), run with ``integration_scheme: auto`` (the default) and again with
RK3 forced, on the same local cluster; wall time of ``run_campaign``, the
schemes the draws ran, and how far the draws' RMS errors moved."""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .runner import TESTS, Table

CAMPAIGN_TARGET = 5.0
"""RK3 / auto wall time of the whole campaign, at least."""

RMS_TARGET = 0.005
"""The largest relative change of a draw's RMS ‖e‖, at most."""

_BASE_CONTROLLERS = """\
  - {kind: rdac}
  - {kind: idc}
  - {kind: pd_gravity}"""

_RK3 = ("simulator: {integration_scheme: runge_kutta3, accuracy: 1.0e-4, "
        "max_step_size: 0.01}")

_CAMPAIGN = """\
description: the light-wrist arm's box
scenario: {base}
draws: {draws}
seed: 20
dimensions:
  - {{name: robot.mismatch.mass_scale, range: [0.8, 1.25]}}
  - {{name: robot.mismatch.payload_mass, range: [0.0, 0.5]}}
duration: {duration}
certify: false
"""


def _campaign_files(folder: Path, draws: int, duration: float):
    sys.path.insert(0, str(TESTS))
    from light_wrist_arm import scenario_text, write_light_wrist_arm
    nominal, true = write_light_wrist_arm(folder / "arm")
    paths = {}
    for label, extra, count, span in (
            ("auto", "", draws, duration),
            ("runge_kutta3", _RK3, draws, duration),
            ("warm-up", "", 2, 0.2)):
        base = folder / f"base_{label}.yaml"
        base.write_text(scenario_text(nominal, true, _BASE_CONTROLLERS,
                                      duration=span, extra=extra),
                        encoding="utf-8")
        path = folder / f"campaign_{label}.yaml"
        path.write_text(_CAMPAIGN.format(base=base.name, draws=count,
                                         duration=span),
                        encoding="utf-8")
        paths[label] = path
    return paths


def stiff_campaign_table(draws, duration, workers, measured):
    """``auto`` against RK3 forced, end to end: ``draws`` draws of
    ``duration`` simulated seconds on ``workers`` local worker processes."""
    from rsdac_drake.study import campaign as cp
    table = Table(f"Stiff loops: a campaign over the light-wrist arm's box "
                  f"({draws} draws, RDAC + IDC + PD+G, {duration:g} s, "
                  f"{workers} workers)",
                  ["simulator", "schemes the runs used", "wall (s)",
                   "Σ simulation (s)", "runs ok", "RK3 / auto",
                   "largest RMS ‖e‖ change", "met"])
    with tempfile.TemporaryDirectory(prefix="rsdac-stiff-") as name:
        folder = Path(name)
        paths = _campaign_files(folder, draws, duration)
        client, cluster = cp.start_client(workers)
        try:
            client.run(lambda: __import__(
                "rsdac_drake.study.campaign_worker"))
            # Imports and first-call costs out of the way, in every worker.
            warm, warm_scenario = cp.load_campaign(paths["warm-up"])
            cp.run_campaign(warm, warm_scenario, folder / "warm-up",
                            client=client, force=True, report=False)
            results = {}
            for label in ("auto", "runge_kutta3"):
                campaign, scenario = cp.load_campaign(paths[label])
                start = time.perf_counter()
                frame = cp.run_campaign(campaign, scenario, folder / label,
                                        client=client, force=True,
                                        report=False)
                results[label] = (time.perf_counter() - start, frame)
        finally:
            client.close()
            cluster.close()
    (t_auto, auto), (t_rk3, rk3) = results["auto"], results["runge_kutta3"]
    key = ["draw", "controller"]
    joined = auto.merge(rk3, on=key, suffixes=("_auto", "_rk3"))
    change = float(np.nanmax(np.abs(joined["rms_error_auto"]
                                    / joined["rms_error_rk3"] - 1.0)))
    ratio = t_rk3 / t_auto
    measured["stiff campaign RK3 / auto"] = ratio
    for label, wall, frame in (("auto", t_auto, auto),
                               ("runge_kutta3", t_rk3, rk3)):
        counts = frame.groupby(["controller", "integrator"]).size()
        schemes = ", ".join(f"{controller} {scheme} × {count}" for
                            (controller, scheme), count in counts.items())
        ok = int((frame["status"] == "ok").sum())
        first = label == "auto"
        table.row(label, schemes, f"{wall:.1f}",
                  f"{float(frame['wall_time'].sum()):.1f}",
                  f"{ok} / {len(frame)}", f"{ratio:.1f}" if first else "1",
                  f"{100 * change:.3g} %" if first else "–",
                  ("yes" if ratio >= CAMPAIGN_TARGET and change <= RMS_TARGET
                   else "no") if first else "–")
    return table
