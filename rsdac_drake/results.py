"""A results folder for one scenario run, written atomically.

Layout of ``OUT/``:

- ``scenario.yaml``: the scenario as run (for reproduction)
- ``metrics.json``: per controller, every metric of docs/metrics.md, the
  divergence verdict, the run's cost and, for RDAC runs, the Theorem 1 /
  Lemma 1 certificate (docs/theory.md)
- ``summary.md``, ``summary.csv``: the side-by-side table
- ``logs/<controller>.npz``: every logged signal (t, q, v, q_d, v_d, a_d,
  tau, tau_u and the diagnostics)
- ``tracking.png``, ``error_norm.png``, ``torques.png``,
  ``adaptive_gains.png``, ``bound_estimates.png``,
  ``certificate_<controller>.png``

Everything is written into a hidden sibling folder first and renamed into
place at the end, so an interrupted run never leaves a half-written folder
that looks complete. An existing folder is replaced only with
``force=True``.
"""

import csv
import dataclasses
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

SUMMARY_COLUMNS = (
    ("controller", "controller"),
    ("diverged", "diverged"),
    ("rms_error", "RMS ‖e‖ after settling (rad)"),
    ("max_error", "max ‖e‖ after settling (rad)"),
    ("settling_time", "time into the ball (s)"),
    ("peak_torque", "peak |T| (N m)"),
    ("peak_torque_ratio", "peak |T| / limit"),
    ("saturation_fraction", "time saturated"),
    ("torque_energy", "∫‖T‖² dt"),
    ("torque_total_variation_rate", "TV(T) per s"),
    ("certificate", "Theorem 1"),
    ("wall_time", "wall (s)"),
)


def check_output_folder(out, force: bool) -> Path:
    """Raises FileExistsError if ``out`` exists and ``force`` is False
    (call it before running anything)."""
    out = Path(out)
    if out.exists() and not force:
        raise FileExistsError(
            f"results folder {out} exists; choose another --out or pass "
            "--force to replace it")
    return out


def _json_value(value):
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, np.ndarray):
        return [_json_value(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [_json_value(v) for v in value]
    if isinstance(value, dict):
        return {k: _json_value(v) for k, v in value.items()}
    return value


def certificate_summary(cert) -> dict:
    """The scalar part of a RunCertificate, for metrics.json."""
    keys = ("holds", "signal_bounds_hold", "margin", "max_ratio",
            "max_ratio_time", "bound_ratio", "time_to_ball", "gamma",
            "gamma0", "Q_min", "Q_max", "V_r", "e_s_ball", "e_ball",
            "e_dot_ball", "a", "b")
    return {key: _json_value(getattr(cert, key)) for key in keys}


def _format(value) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def summary_rows(metrics: dict) -> list[list[str]]:
    """The summary table's rows (strings), one per controller."""
    rows = []
    for label, entry in metrics["controllers"].items():
        row = []
        for key, _ in SUMMARY_COLUMNS:
            if key == "controller":
                row.append(label)
            elif key == "certificate":
                cert = entry.get("certificate")
                row.append("n/a" if cert is None else
                           "holds" if cert["holds"] else "VIOLATED")
            elif key in ("diverged", "wall_time"):
                row.append(_format(entry[key]))
            else:
                row.append(_format(entry["metrics"].get(key)))
        rows.append(row)
    return rows


def markdown_table(metrics: dict) -> str:
    header = [title for _, title in SUMMARY_COLUMNS]
    lines = ["| " + " | ".join(header) + " |",
             "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in summary_rows(metrics)]
    return "\n".join(lines)


def write_results(out, scenario, logs: dict, metrics: dict, figures,
                  *, force: bool = False) -> Path:
    """Writes the results folder atomically.

    Args:
        out: the folder to create.
        scenario: the Scenario that ran (dumped as scenario.yaml).
        logs: {controller label: ClosedLoopLog}.
        metrics: the metrics.json content (see :mod:`rsdac_drake.cli`).
        figures: a callable ``figures(folder)`` that writes the PNGs into
            the folder it is given.
        force: replace an existing folder.
    """
    out = check_output_folder(out, force)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-",
                                    dir=out.parent))
    try:
        (staging / "logs").mkdir()
        for label, log in logs.items():
            arrays = {key: getattr(log, key) for key in
                      ("t", "q", "v", "q_d", "v_d", "a_d", "tau", "tau_u")}
            arrays.update(log.diagnostics)
            np.savez_compressed(staging / "logs" / f"{label}.npz", **arrays)
        plain = dataclasses.replace(scenario)
        (staging / "scenario.yaml").write_text(
            yaml_dump_typed(plain), encoding="utf-8")
        (staging / "metrics.json").write_text(
            json.dumps(_json_value(metrics), indent=2, allow_nan=False),
            encoding="utf-8")
        table = markdown_table(metrics)
        events = events_markdown(metrics)
        (staging / "summary.md").write_text(
            f"# {metrics['scenario']}\n\n{metrics['description']}\n\n"
            f"{table}\n" + (f"\n{events}\n" if events else ""),
            encoding="utf-8")
        with open(staging / "summary.csv", "w", newline="",
                  encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow([key for key, _ in SUMMARY_COLUMNS])
            writer.writerows(summary_rows(metrics))
        figures(staging)
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-",
                                        dir=out.parent))
            os.replace(out, old / out.name)
            os.replace(staging, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return out


# ---- events (rsdac_drake.events) ----------------------------------------------
EVENT_COLUMNS = (
    ("controller", "controller"), ("title", "event"),
    ("peak_error", "peak ‖e‖ after (rad)"),
    ("time_to_ball", "back in the ball after (s)"),
    ("torque_energy", "∫‖T‖² dt in the window"),
    ("peak_torque", "peak |T| in the window (N m)"),
    ("peak_phi_hat", "peak φ̂_r + φ̂_u"),
    ("certificate", "Theorem 1 on the segment after"),
)


def _cell(value) -> str:
    """A Markdown table cell: formatted, pipes escaped, no newlines."""
    if value is True or value is False:
        text = "holds" if value else "VIOLATED"
    else:
        text = _format(value)
    return text.replace("|", "\\|").replace("\n", " ")


def events_markdown(metrics: dict) -> str:
    """The per-event table (one row per controller and event) and the
    faults, or "" when the scenario has no events."""
    rows, faults = [], []
    for label, entry in metrics["controllers"].items():
        for event in entry.get("events", []):
            rows.append([_cell(label)] + [_cell(event.get(key))
                                           for key, _ in EVENT_COLUMNS[1:]])
        if entry.get("fault"):
            faults.append(f"- {label}: {entry['fault']}")
    if not rows:
        return ""
    header = [_cell(title) for _, title in EVENT_COLUMNS]
    lines = ["## Events", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    if faults:
        lines += ["", "Faults:", ""] + faults
    return "\n".join(lines)
