"""What happens after the simulations, made safe for the logs.

A failure in a certificate, a metric or a plot must not lose the runs: it is
recorded where it happened ("not available: <why>", per controller in
metrics.json, or for a figure at the top level), everything else is still
written, and the command exits with 1. Warnings about a run (e.g. bounds
that kept rising while the torque saturated) go in the same place.
"""

from __future__ import annotations

from ..analysis.metrics import all_metrics
from ..sim.events import limits_in_force

NOT_AVAILABLE = "not_available"
WARNINGS = "warnings"


def why(error: BaseException) -> str:
    """"not available: <ErrorType>: <message>" (one line)."""
    text = " ".join(str(error).split())
    return f"not available: {type(error).__name__}: {text}"


def record_not_available(entry: dict, what: str,
                         error: BaseException) -> str:
    """Records in ``entry`` (a controller's metrics.json entry, or the
    metrics.json content for a figure) that ``what`` failed with ``error``;
    returns the text recorded."""
    text = why(error)
    entry.setdefault(NOT_AVAILABLE, {})[what] = text
    return text


def guarded(entry: dict, what: str, function, *args, default=None,
            **kwargs):
    """``function(*args, **kwargs)``, or ``default`` after recording its
    failure (any Exception) in ``entry`` as :func:`record_not_available`."""
    try:
        return function(*args, **kwargs)
    except Exception as error:  # noqa: BLE001 - recorded, never lost
        record_not_available(entry, what, error)
        return default


def score_run(log, scenario, limits) -> dict:
    """The metrics of one run (:data:`~rsdac_drake.analysis.metrics.
    METRIC_KEYS`), scored the same way by ``run``, ``compare`` and every
    campaign draw: the torque metrics from the torque samples a sampled
    controller held (``log.torque_samples()``), saturation against the limit
    in force at each of them (``limits`` the rated ones, None: no limits),
    the scenario's ``settle_time`` as it is (a run that ended before it has
    None after-settling metrics), and ``diverged`` true also when the run
    was stopped as diverged."""
    torque = log.torque_samples()
    in_force = (None if limits is None else
                limits_in_force(log.events, torque.t, limits))
    values = all_metrics(log.t, log.e, log.tau, scenario.settle_time,
                         scenario.ball_radius, in_force, scenario.error_cap,
                         torque=torque)
    values["diverged"] = bool(values["diverged"] or log.diverged)
    return values


def run_status(log, metrics: dict) -> str:
    """"finished", "diverged" (stopped at the error cap, a failed
    integration, or a metric past the cap) or "faulted" (stopped by a
    refused NaN) for a run and its :func:`score_run` metrics."""
    if log.fault:
        return "faulted"
    return ("diverged" if log.diverged or metrics.get("diverged")
            else "finished")


def record_warning(entry: dict, text: str) -> None:
    """Records a warning about a run in its metrics.json entry."""
    entry.setdefault(WARNINGS, []).append(text)


def anything_not_available(metrics: dict) -> bool:
    """True if some part of the results could not be computed."""
    return bool(metrics.get(NOT_AVAILABLE)) or any(
        entry.get(NOT_AVAILABLE)
        for entry in metrics.get("controllers", {}).values())


def notes_lines(metrics: dict) -> list[str]:
    """"- <controller>: <what> not available: ..." and "- <controller>:
    warning: ..." lines for summary.md (and the command line), [] if none."""
    lines = [f"- {what} {text}"
             for what, text in metrics.get(NOT_AVAILABLE, {}).items()]
    for label, entry in metrics.get("controllers", {}).items():
        lines += [f"- {label}: {what} {text}"
                  for what, text in entry.get(NOT_AVAILABLE, {}).items()]
        lines += [f"- {label}: warning: {text}"
                  for text in entry.get(WARNINGS, [])]
    return lines


def notes_markdown(metrics: dict) -> str:
    """The "Notes" section of summary.md, or "" when there is nothing."""
    lines = notes_lines(metrics)
    return "\n".join(["## Notes", ""] + lines) if lines else ""


def saturated_samples(log):
    """Per logged sample, True where the plant did not get the commanded
    torque because of a limit: ``diagnostics["saturated"]`` (the scenario's
    limits), or with events the applied torque (less the impact pulses)
    differing from the commanded one (a derated drive). None if the log
    says nothing about limits."""
    import numpy as np
    flags = None
    saturated = log.diagnostics.get("saturated")
    if saturated is not None:
        flags = np.any(np.asarray(saturated) > 0.5, axis=1)
    applied = log.diagnostics.get("applied_torque")
    if applied is not None:
        impact = log.diagnostics.get("impact", 0.0)
        clipped = np.any(np.asarray(applied) - impact != log.tau, axis=1)
        flags = clipped if flags is None else flags | clipped
    return flags


def windup_warning(log) -> str | None:
    """A warning when the adaptive bounds kept rising while the torque was
    saturated (integrator windup of eqs. (7), (8)), else None.

    With S = Σ ĝ (``adaptive_state``, [â, b̂]) at the logged samples, the
    rise while saturated is Σ_k max(0, S_{k+1} − S_k) over the intervals
    that start at a saturated sample. It warns when that rise is more than
    half of the bounds' whole rise max S − S_0 (and that is > 0): most of
    what the bounds learned, they learned from error the torque could not
    remove."""
    import numpy as np
    g = log.diagnostics.get("adaptive_state")
    flags = saturated_samples(log)
    if g is None or flags is None or len(log.t) < 2 or not flags.any():
        return None
    S = np.asarray(g, dtype=float).sum(axis=1)
    rise = np.maximum(np.diff(S), 0.0)
    while_saturated = float(np.sum(rise[flags[:-1]]))
    total = float(np.max(S) - S[0])
    if not (total > 0.0 and while_saturated > 0.5 * total):
        return None
    fraction = float(np.mean(flags))
    return (f"the adaptive bounds rose by {while_saturated:.3g} (Σ ĝ from "
            f"{S[0]:.3g} to {np.max(S):.3g}) while the torque was saturated "
            f"({fraction:.0%} of the samples): integrator windup of the "
            "adaptation; set anti_windup: true in the gains (docs/theory.md,"
            " Anti-windup)")
