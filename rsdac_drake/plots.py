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


def _mark_level(ax, level, label, color, data_top, slot=0) -> bool:
    """A horizontal level on a log axis kept on the data: a dashed line if
    the level is within 2× of the data's top (``data_top``), else an arrow
    at the top edge with a note giving the value (off scale; ``slot``
    places several notes side by side). True if it drew a note."""
    if not np.isfinite(level):
        return False
    if level <= 2.0 * data_top:
        ax.axhline(level, color=color, linestyle="--", linewidth=1.0,
                   label=label)
        return False
    x = 0.99 - 0.34 * (slot % 3)
    ax.annotate(f"{label}: off scale ↑", xy=(x, 1.0),
                xycoords="axes fraction", xytext=(x, 0.86 - 0.1 * (slot // 3)),
                textcoords="axes fraction", ha="right", va="top",
                fontsize="small", color=color,
                bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none",
                          alpha=0.8),
                arrowprops=dict(arrowstyle="->", color=color, lw=1.0,
                                relpos=(1.0, 1.0)))
    return True


def plot_certificate(cert, path) -> Path:
    """Writes a PNG of a :class:`~rsdac_drake.certificate.RunCertificate`:
    V(t) under its Theorem 1 envelope (sharpened constants; the paper's
    dotted), ‖e_s‖ and ‖e‖ under theirs (Theorem 1 and Lemma 1), and the
    actual uncertainty ‖ΔR_r + T_u‖ under the bound R_r a + R_u b; the
    ultimate levels as dashed lines, or as an arrow and a note when off the
    data's scale; the verdict (holds / fails / not applicable, and whether
    the bound is informative) in the title. Returns the path."""
    fig, axes = plt.subplots(4, 1, figsize=(9, 10.5), sharex=True,
                             constrained_layout=True)
    t = cert.t
    tiny = 1e-12

    def log_panel(ax, value, envelope, ball, value_label, envelope_label,
                  ball_label, ylabel, paper_envelope=None):
        ax.semilogy(t, np.maximum(value, tiny), color="C0", label=value_label)
        ax.semilogy(t, np.maximum(envelope, tiny), color="C3",
                    label=envelope_label)
        top = max(float(np.max(value)), float(np.max(envelope)))
        if paper_envelope is not None:
            ax.semilogy(t, np.maximum(paper_envelope, tiny), color="C1",
                        linestyle=":", label="paper's envelope")
            top = max(top, float(np.max(paper_envelope)))
        _mark_level(ax, ball, ball_label, "C2", top)
        if cert.where is not None and cert.verdict != "holds":
            ax.axvline(cert.where, color="k", linestyle=":", linewidth=1.0)
        ax.set_ylabel(ylabel)
        ax.legend(loc="lower left", fontsize="small", ncol=2,
                  framealpha=0.8)
        ax.grid(True, which="both", alpha=0.3)

    log_panel(axes[0], cert.V, cert.V_envelope, cert.V_r, "V (run)",
              "envelope (Theorem 1, sharpened)", f"V_r = {cert.V_r:.3g}",
              "V", paper_envelope=cert.V_envelope_paper)
    log_panel(axes[1], cert.e_s_norm, cert.e_s_envelope, cert.e_s_ball,
              "‖e_s‖ (run)", "sqrt(2 V_env / σ_min)",
              f"ball {cert.e_s_ball:.3g}", "‖e_s‖ (rad/s)")
    log_panel(axes[2], cert.e_norm, cert.e_envelope, cert.e_ball,
              "‖e‖ (run)", "envelope (Lemma 1)", f"ball {cert.e_ball:.3g} "
              "rad" + ("" if cert.informative else " (not informative)"),
              "‖e‖ (rad)")
    ax = axes[3]
    ax.plot(t, cert.uncertainty_norm, color="C0", linewidth=0.8,
            label="‖ΔR_r + T_u‖ (actual)")
    ax.plot(t, cert.bound, color="C3", label="R_r a + R_u b (bound)")
    if cert.hypothesis_end is not None:
        ax.axvline(cert.hypothesis_end, color="k", linestyle=":",
                   linewidth=1.0, label="bound first exceeded")
    ax.set_ylabel("torque (N m)")
    ax.set_ylim(bottom=0.0)
    ax.legend(loc="best", fontsize="small", ncol=2, framealpha=0.8)
    ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    verdict = cert.verdict_text
    fig.suptitle(f"Theorem 1 {verdict}\n"
                 f"γ₀′ = {cert.gamma0:.3g} 1/s (sharpened; the paper's γ₀ "
                 f"= {cert.paper.gamma0:.3g}), γ = {cert.gamma:.3g}, "
                 f"max V/V_env = {cert.max_ratio:.3g}", fontsize="medium")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---- scenario figures --------------------------------------------------------
def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_tracking(logs, path) -> Path:
    """Each joint's q(t) for every run, against q_d(t)."""
    logs = list(logs)
    n = logs[0].q.shape[1]
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.9 * n + 0.8), sharex=True,
                             constrained_layout=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(logs[0].t, logs[0].q_d[:, i], "k--", lw=1.2, label="q_d")
        for log in logs:
            ax.plot(log.t, log.q[:, i], lw=1.0, label=log.name)
        ax.set_ylabel(f"q_{i + 1} (rad)")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize="small", ncol=3)
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle("Joint tracking")
    return _save(fig, path)


def plot_error_norms(logs, path, ultimate_bounds=None) -> Path:
    """‖e(t)‖ on a log scale for every run, and the ultimate ‖e‖ bound of
    Theorem 1 + Lemma 1 where a certificate gives one (``ultimate_bounds``:
    {run name: radius}): dashed if near the data, else an arrow at the top
    with the value (the axis stays on the data)."""
    fig, ax = plt.subplots(figsize=(9, 4.2), constrained_layout=True)
    lines = {}
    top = 0.0
    for log in logs:
        norm = np.maximum(np.linalg.norm(log.e, axis=1), 1e-12)
        line, = ax.semilogy(log.t, norm, label=log.name)
        lines[log.name] = line
        top = max(top, float(np.max(norm)))
    # The certificates' ultimate ‖e‖ bounds: a line when near the data,
    # else an arrow with the value, so the axis stays on the data.
    marked = [(name, radius) for name, radius in
              (ultimate_bounds or {}).items() if name in lines
              and radius is not None and np.isfinite(radius)]
    slot = 0
    for name, radius in marked:
        slot += _mark_level(ax, radius,
                            f"{name}: ultimate bound {radius:.3g} rad",
                            lines[name].get_color(), top, slot)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("‖e‖ (rad)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title("Tracking error norm")
    return _save(fig, path)


def plot_torques(logs, path, effort_limits=None) -> Path:
    """Each joint's commanded torque for every run, with the effort limits
    when given."""
    logs = list(logs)
    n = logs[0].tau.shape[1]
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.9 * n + 0.8), sharex=True,
                             constrained_layout=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        for log in logs:
            ax.plot(log.t, log.tau[:, i], lw=0.9, label=log.name)
        if effort_limits is not None:
            for sign in (-1, 1):
                ax.axhline(sign * effort_limits[i], color="k", ls=":", lw=1)
        ax.set_ylabel(f"T_{i + 1} (N m)")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize="small", ncol=3)
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle("Commanded torques" + (" (dotted: effort limits)"
                                        if effort_limits is not None else ""))
    return _save(fig, path)


def plot_adaptive_gains(logs, path) -> Path | None:
    """â(t) and b̂(t) of every run that has them (None if none does)."""
    logs = [log for log in logs if "adaptive_state" in log.diagnostics]
    if not logs:
        return None
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True,
                             constrained_layout=True)
    for log in logs:
        state = log.diagnostics["adaptive_state"]
        for j in range(3):
            axes[0].plot(log.t, state[:, j], label=f"{log.name}: â_{j}")
        for j in range(state.shape[1] - 3):
            axes[1].plot(log.t, state[:, 3 + j], label=f"{log.name}: b̂_{j}")
    axes[0].set_ylabel("â")
    axes[1].set_ylabel("b̂")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small", ncol=3)
    axes[1].set_xlabel("t (s)")
    fig.suptitle("Adaptive bound gains")
    return _save(fig, path)


def plot_bound_estimates(logs, certificates, path) -> Path | None:
    """What the adaptation does: φ̂_r + φ̂_u (the bound the robust term uses)
    against the actual uncertainty ‖ΔR_r + T_u‖ computed from the true plant
    (``certificates``: {run name: RunCertificate}). None if no run has
    both."""
    pairs = [(log, certificates[log.name]) for log in logs
             if log.name in certificates and "bound_estimates" in
             log.diagnostics]
    if not pairs:
        return None
    fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
    for log, cert in pairs:
        phi = log.diagnostics["bound_estimates"].sum(axis=1)
        line, = ax.plot(log.t, phi, label=f"{log.name}: φ̂_r + φ̂_u")
        ax.plot(cert.t, cert.uncertainty_norm, color=line.get_color(),
                ls="--", lw=1.0, label=f"{log.name}: ‖ΔR_r + T_u‖ (actual)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("N m")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title("Adapted bound against the actual uncertainty")
    return _save(fig, path)
