"""What happens after the simulations, made safe for the logs.

A failure in a certificate, a metric or a plot must not lose the runs: it is
recorded where it happened ("not available: <why>", per controller in
metrics.json, or for a figure at the top level), everything else is still
written, and the command exits with 1. Warnings about a run (e.g. bounds
that kept rising while the torque saturated) go in the same place.
"""

from __future__ import annotations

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
