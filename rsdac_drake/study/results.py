"""A results folder for one scenario run, written atomically.

Layout of ``OUT/``:

- ``scenario.yaml``: the scenario as run (for reproduction)
- ``metrics.json``: per controller, every metric of docs/metrics.md, the
  divergence verdict, the run's cost and, for RDAC runs, the Theorem 1 /
  Lemma 1 certificate (docs/certificates.md)
- ``summary.md``, ``summary.csv``: the side-by-side table
- ``logs/<controller>.npz``: every logged signal (t, q, v, q_d, v_d, a_d,
  tau, tau_u and the diagnostics; for a sampled controller also t_holds,
  tau_holds, hold_end: each hold of its torque once)
- ``tracking.png``, ``tracking_error.png``, ``error_norm.png``,
  ``torques.png``,
  ``adaptive_gains.png``, ``bound_estimates.png``,
  ``certificate_<controller>.png``, ``parameter_errors.png`` (Slotine-Li)

- ``rsdac_drake_results.json``: the manifest: this program wrote the folder,
  and which files it holds

Everything is written into a hidden sibling folder first and renamed into
place at the end, so an interrupted run never leaves a half-written folder
that looks complete. Folders get mode 0777 and files 0666 less the umask
(0755 and 0644 under the usual umask 022).

An existing folder is replaced only with ``force=True``, and only if it is
a results folder this program wrote (its manifest lists every file in it):
anything else at ``out`` (a plain file, a folder of your own, a results
folder you added files to, the working directory or a folder holding it)
is refused with :class:`OutputFolderError` and left untouched.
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

from ..control.joints import Joint, common_unit
from .folders import (RUN_FOLDER, OutputFolderError, relative_files,
                      set_usual_modes, write_manifest)
from .folders import check_output_folder as _check_folder
from .post_run import notes_markdown

SUMMARY_COLUMNS = (
    ("controller", "controller"),
    ("status", "status"),
    ("rms_error", "RMS ‖e‖ after settling (rad)"),
    ("max_error", "max ‖e‖ after settling (rad)"),
    ("settling_time", "time into the ball (s)"),
    ("peak_torque", "peak |T| (N m)"),
    ("peak_torque_ratio", "peak |T| / limit"),
    ("saturation_fraction", "time saturated (fraction of the run)"),
    ("torque_energy", "∫‖T‖² dt (N² m² s)"),
    ("torque_total_variation_rate", "TV(T) per s"),
    ("certificate", "Theorem 1"),
    ("wall_time", "wall (s)"),
)


def unit_titles(columns, joints=None) -> list[tuple[str, str]]:
    """(key, title) of ``columns`` with the units of their titles, written
    for revolute joints ("(rad)", "(N m)", "(N² m² s)", "(N m/s)"), in
    those of the plant's ``joints`` (:class:`~rsdac_drake.control.joints.
    Joint`, or its ``as_dict()`` as metrics.json keeps it): m and N for a
    robot of prismatic joints, "mixed: rad, m" for a norm over both (see
    :func:`~rsdac_drake.control.joints.common_unit`); as written without
    ``joints``."""
    if not joints:
        return list(columns)
    position = position_unit(joints)
    effort = common_unit(j.effort_unit for j in _as_joints(joints))
    energy = {"N m": "N² m² s", "N": "N² s"}.get(effort,
                                                 effort + ", squared, s")
    units = {"(rad)": f"({position})", "(N m)": f"({effort})",
             "(N² m² s)": f"({energy})", "(N m/s)": f"({effort}/s)"}
    titles = []
    for key, title in columns:
        for old, new in units.items():
            title = title.replace(old, new)
        titles.append((key, title))
    return titles


def position_unit(joints=None) -> str:
    """The unit of ‖e‖ over the plant's ``joints`` (as for
    :func:`unit_titles`; rad without them)."""
    if not joints:
        return "rad"
    return common_unit(j.position_unit for j in _as_joints(joints))


def _as_joints(joints) -> list[Joint]:
    return [Joint(j["name"], j["type"]) if isinstance(j, dict) else j
            for j in joints]


MANIFEST = RUN_FOLDER.manifest
"""The file that marks a results folder as written by this program."""

MANIFEST_PROGRAM = RUN_FOLDER.program


def check_output_folder(out, force: bool) -> Path:
    """Checks that ``out`` can be written by ``run`` / ``compare`` (call it
    before running anything); returns it as an absolute path. The rule is
    :func:`rsdac_drake.study.folders.check_output_folder`'s, shared with
    ``campaign``."""
    return _check_folder(out, force, kind=RUN_FOLDER)


def markdown_cell(value) -> str:
    """A table cell's text with its pipes escaped (GitHub-flavoured
    Markdown splits cells at every unescaped ``|``, code spans included)."""
    return str(value).replace("|", "\\|").replace("\n", " ")


def markdown_rows(header, rows) -> str:
    """A Markdown table: the header, the separator, one line per row; every
    cell escaped, every row as many cells as the header."""
    lines = ["| " + " | ".join(markdown_cell(h) for h in header) + " |",
             "|" + "---|" * len(header)]
    for row in rows:
        if len(row) != len(header):
            raise ValueError(f"a table row has {len(row)} cells, the header "
                             f"{len(header)}: {row!r}")
        lines.append("| " + " | ".join(markdown_cell(c) for c in row) + " |")
    return "\n".join(lines)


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


_PREDICTION_KEYS = ("gamma0", "gamma0_set_by", "gamma", "V_r", "e_s_ball",
                    "e_ball", "e_dot_ball", "sigma_min", "sigma_max",
                    "Q_min", "Q_max", "decay_time")


def certificate_summary(cert) -> dict:
    """The scalar part of a RunCertificate, for metrics.json: the verdict
    (``verdict``, ``cause``, ``reason``, ``where``, ``informative``,
    ``note``), the check's details, the sharpened constants at the top level
    and both sets under ``sharpened`` and ``paper`` (docs/certificates.md)."""
    keys = ("verdict", "cause", "reason", "where", "holds", "informative",
            "note", "joint_range", "envelope_holds", "first_violation_time",
            "signal_bounds_hold", "margin", "max_ratio", "max_ratio_time",
            "max_ratio_paper", "bound_ratio", "hypothesis_end",
            "state_mismatch", "time_to_ball", "max_log_interval", "gamma",
            "gamma0", "Q_min", "Q_max", "V_r", "e_s_ball", "e_ball",
            "e_dot_ball", "a", "b")
    summary = {key: _json_value(getattr(cert, key)) for key in keys}
    summary["saturated"] = bool(np.any(cert.saturation))
    for name in ("sharpened", "paper"):
        prediction = getattr(cert, name)
        summary[name] = {key: _json_value(getattr(prediction, key))
                         for key in _PREDICTION_KEYS}
    return summary


def certificate_cell(summary, unit: str = "rad") -> str:
    """The summary table's Theorem 1 cell for a certificate_summary (or a
    {"verdict", "cause", ...} dict of a run that was not certified); "–"
    for a run without one. ``unit``: that of ‖e‖ (:func:`position_unit`)."""
    if summary is None:
        return "–"
    verdict = summary.get("verdict") or (
        "holds" if summary.get("holds") else "fails")
    where = summary.get("where")
    cause = summary.get("cause") or ""
    if verdict == "holds":
        if summary.get("informative", True):
            return "holds"
        return (f"holds, but the bound ({summary['e_ball']:.3g} {unit}) is "
                "wider than the joint range: not informative")
    at = "" if where is None else (
        f" at t = {where:.3g} s" if verdict == "fails"
        else f" from t = {where:.3g} s")
    return f"{verdict}{at}" + (f" ({cause})" if cause else "")


def _format(value) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def status_cell(entry: dict) -> str:
    """How a run ended, for the summary table: "finished", or "diverged at
    t = … s" / "faulted at t = … s" (the time it stopped; metrics.json's
    ``divergence_reason`` and ``fault`` say why)."""
    status = entry.get("status") or (
        "faulted" if entry.get("fault") else
        "diverged" if entry.get("diverged") else "finished")
    at = entry.get("stopped_at")
    if status == "finished" or at is None:
        return status
    return f"{status} at t = {at:.4g} s"


def stopped_markdown(metrics: dict) -> str:
    """One line per run that did not finish, with why ("" if all did)."""
    lines = []
    for label, entry in metrics["controllers"].items():
        cell = status_cell(entry)
        if cell == "finished":
            continue
        why = entry.get("fault") or entry.get("divergence_reason") or (
            "a non-finite or capped value in the log")
        lines.append(f"- {label}: {cell}: {why}")
    return "\n".join(["Stopped runs (their metrics cover the run up to the "
                       "stop; \"n/a\" where it ended before settle_time):",
                       ""] + lines) if lines else ""


def summary_rows(metrics: dict) -> list[list[str]]:
    """The summary table's rows (strings), one per controller."""
    rows = []
    unit = position_unit(metrics.get("joints"))
    for label, entry in metrics["controllers"].items():
        row = []
        for key, _ in SUMMARY_COLUMNS:
            if key == "controller":
                row.append(label)
            elif key == "certificate":
                row.append(certificate_cell(entry.get("certificate"), unit))
            elif key == "status":
                row.append(status_cell(entry))
            elif key in ("diverged", "wall_time"):
                row.append(_format(entry[key]))
            elif key == "settling_time" and entry["metrics"].get(key) is None:
                row.append("never")
            else:
                row.append(_format(entry["metrics"].get(key)))
        rows.append(row)
    return rows


def joint_units_line(metrics: dict) -> str:
    """Where the joints' units differ, one line naming each joint with its
    position and effort unit (summary.md); else ""."""
    joints = metrics.get("joints") or []
    if len({(j["position_unit"], j["effort_unit"]) for j in joints}) < 2:
        return ""
    return ("Joints (position, effort unit): " + ", ".join(
        f"{j['name']} ({j['position_unit']}, {j['effort_unit']})"
        for j in joints))


def markdown_table(metrics: dict) -> str:
    """The summary table in Markdown (summary.md, and what the command line
    prints), its units those of metrics.json's ``joints``."""
    return markdown_rows([title for _, title in unit_titles(
        SUMMARY_COLUMNS, metrics.get("joints"))], summary_rows(metrics))


def integrator_lines(metrics: dict) -> str:
    """Which integration scheme each controller's run used and why
    (metrics.json's ``integrator``), one line per controller."""
    lines = []
    for label, entry in metrics["controllers"].items():
        choice = entry.get("integrator")
        if choice:
            lines.append(f"{label}: integrator {choice['scheme']} "
                         f"({choice['reason']})")
    return "\n".join(lines)


def write_results(out, scenario, logs: dict, metrics: dict, figures,
                  *, force: bool = False) -> Path:
    """Writes the results folder atomically.

    Args:
        out: the folder to create.
        scenario: the Scenario that ran (dumped as scenario.yaml).
        logs: {controller label: ClosedLoopLog}.
        metrics: the metrics.json content (see :mod:`rsdac_drake.study.cli`).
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
            if getattr(log, "tau_holds", None) is not None:
                # A sampled controller's torque, each hold once.
                arrays.update(t_holds=log.t_holds, tau_holds=log.tau_holds,
                              hold_end=np.float64(log.hold_end))
            np.savez_compressed(staging / "logs" / f"{label}.npz", **arrays)
        # The figures first: a figure that fails is recorded in
        # ``metrics`` (rsdac_drake.study.post_run) before metrics.json is written.
        figures(staging)
        plain = dataclasses.replace(scenario)
        (staging / "scenario.yaml").write_text(
            yaml_dump_typed(plain), encoding="utf-8")
        (staging / "metrics.json").write_text(
            json.dumps(_json_value(metrics), indent=2, allow_nan=False),
            encoding="utf-8")
        table = markdown_table(metrics)
        units = joint_units_line(metrics)
        table += f"\n\n{units}" if units else ""
        stopped = stopped_markdown(metrics)
        events = events_markdown(metrics)
        notes = notes_markdown(metrics)
        integrators = "\n".join(
            f"- {line}" for line in integrator_lines(metrics).splitlines())
        (staging / "summary.md").write_text(
            f"# {metrics['scenario']}\n\n{metrics['description']}\n\n"
            f"{table}\n" + (f"\n{stopped}\n" if stopped else "")
            + (f"\n{events}\n" if events else "")
            + (f"\nIntegrators:\n\n{integrators}\n" if integrators else "")
            + (f"\n{notes}\n" if notes else ""),
            encoding="utf-8")
        with open(staging / "summary.csv", "w", newline="",
                  encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow([key for key, _ in SUMMARY_COLUMNS])
            writer.writerows(summary_rows(metrics))
        files = relative_files(staging)
        write_manifest(staging, RUN_FOLDER, files,
                       scenario=metrics.get("scenario"))
        set_usual_modes(staging)
        out = check_output_folder(out, force)  # again: it may have changed
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-",
                                        dir=out.parent))
            os.replace(out, old / out.name)
            try:
                os.replace(staging, out)
            except BaseException:
                os.replace(old / out.name, out)  # put the old one back
                shutil.rmtree(old, ignore_errors=True)
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return out


# ---- events (rsdac_drake.sim.events) ----------------------------------------------
EVENT_COLUMNS = (
    ("controller", "controller"), ("title", "event"),
    ("peak_error", "peak ‖e‖ after (rad)"),
    ("time_to_ball", "back in the ball after (s)"),
    ("torque_energy", "∫‖T‖² dt in the window"),
    ("peak_torque", "peak |T| in the window (N m)"),
    ("peak_phi_hat", "peak φ̂_r + φ̂_u"),
    ("certificate", "Theorem 1 on the segment after"),
)


def events_markdown(metrics: dict) -> str:
    """The per-event table (one row per controller and event) and the
    faults, or "" when the scenario has no events."""
    rows, faults = [], []
    for label, entry in metrics["controllers"].items():
        for event in entry.get("events", []):
            rows.append([label] + [_format(event.get(key))
                                   for key, _ in EVENT_COLUMNS[1:]])
        if entry.get("fault"):
            faults.append(f"- {label}: {entry['fault']}")
    if not rows:
        return ""
    lines = ["## Events", "",
             markdown_rows([title for _, title in unit_titles(
                 EVENT_COLUMNS, metrics.get("joints"))], rows)]
    if faults:
        lines += ["", "Faults:", ""] + faults
    return "\n".join(lines)
