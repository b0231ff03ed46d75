"""Matplotlib figures of closed-loop runs."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # noqa: E402  (files only; no screen needed)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_comparison(logs, path, title: str = "") -> Path:
    """Writes a PNG comparing runs: ‖e(t)‖ on a log scale, each joint's error,
    and each joint's torque T_i(t). ``logs`` is a sequence of
    :class:`~rsdac_drake.closed_loop.ClosedLoopLog`. Returns the path."""
    logs = list(logs)
    n = logs[0].q.shape[1]
    fig, axes = plt.subplots(1 + 2 * n, 1, figsize=(9, 2.2 * (1 + 2 * n)),
                             sharex=True, constrained_layout=True)
    ax = axes[0]
    for log in logs:
        ax.semilogy(log.t, np.maximum(np.linalg.norm(log.e, axis=1), 1e-12),
                    label=log.name)
    ax.set_ylabel("‖e‖ (rad)")
    ax.legend(loc="upper right", fontsize="small")
    ax.grid(True, which="both", alpha=0.3)
    for i in range(n):
        ax = axes[1 + i]
        for log in logs:
            ax.plot(log.t, log.e[:, i], label=log.name)
        ax.set_ylabel(f"e_{i + 1} (rad)")
        ax.grid(True, alpha=0.3)
    for i in range(n):
        ax = axes[1 + n + i]
        for log in logs:
            ax.plot(log.t, log.tau[:, i], label=log.name)
        ax.set_ylabel(f"T_{i + 1} (N m)")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    if title:
        fig.suptitle(title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
