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


def plot_certificate(cert, path) -> Path:
    """Writes a PNG of a :class:`~rsdac_drake.certificate.RunCertificate`:
    V(t) under its Theorem 1 envelope (log scale, with the ultimate level
    V_r), ‖e_s‖ and ‖e‖ under theirs (Theorem 1 and Lemma 1), and the actual
    uncertainty ‖ΔR_r + T_u‖ under the fitted bound R_r a + R_u b. Returns
    the path."""
    fig, axes = plt.subplots(4, 1, figsize=(9, 10.5), sharex=True,
                             constrained_layout=True)
    t = cert.t
    tiny = 1e-12

    def log_panel(ax, value, envelope, ball, value_label, envelope_label,
                  ball_label, ylabel):
        ax.semilogy(t, np.maximum(value, tiny), color="C0", label=value_label)
        ax.semilogy(t, np.maximum(envelope, tiny), color="C3",
                    label=envelope_label)
        ax.axhline(ball, color="C2", linestyle="--", linewidth=1.0,
                   label=ball_label)
        ax.set_ylabel(ylabel)
        ax.legend(loc="best", fontsize="small", ncol=3, framealpha=0.8)
        ax.grid(True, which="both", alpha=0.3)

    log_panel(axes[0], cert.V, cert.V_envelope, cert.V_r, "V (run)",
              "envelope (Theorem 1)", f"V_r = {cert.V_r:.3g}", "V")
    log_panel(axes[1], cert.e_s_norm, cert.e_s_envelope, cert.e_s_ball,
              "‖e_s‖ (run)", "sqrt(2 V_env / Q_min)",
              f"ball {cert.e_s_ball:.3g}", "‖e_s‖ (rad/s)")
    log_panel(axes[2], cert.e_norm, cert.e_envelope, cert.e_ball,
              "‖e‖ (run)", "envelope (Lemma 1)", f"ball {cert.e_ball:.3g}",
              "‖e‖ (rad)")
    ax = axes[3]
    ax.plot(t, cert.uncertainty_norm, color="C0", linewidth=0.8,
            label="‖ΔR_r + T_u‖ (actual)")
    ax.plot(t, cert.bound, color="C3", label="R_r a + R_u b (fitted bound)")
    ax.set_ylabel("torque (N m)")
    ax.set_ylim(bottom=0.0)
    ax.legend(loc="best", fontsize="small", ncol=2, framealpha=0.8)
    ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    verdict = "holds" if cert.holds else "VIOLATED"
    ball = ("never" if cert.time_to_ball is None
            else f"{cert.time_to_ball:.2f} s")
    fig.suptitle(f"Theorem 1 {verdict}: max V/V_env = {cert.max_ratio:.3g}, "
                 f"γ₀ = {cert.gamma0:.3g} 1/s, γ = {cert.gamma:.3g}, "
                 f"in V ≤ V_r from {ball}")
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


def plot_error_norms(logs, path, ultimate_bounds=None, events=None) -> Path:
    """‖e(t)‖ on a log scale for every run; dashed, the paper's ultimate
    bound on ‖e‖ where known (``ultimate_bounds``: {run name: radius});
    dotted vertical lines at the ``events`` (rsdac_drake.events)."""
    fig, ax = plt.subplots(figsize=(9, 4.2), constrained_layout=True)
    for event in events or []:
        ax.axvline(event.at, color="0.4", ls=":", lw=1.0)
        ax.text(event.at, 1.0, f" {type(event).__name__}", rotation=90,
                va="top", ha="left", fontsize="x-small", color="0.3",
                transform=ax.get_xaxis_transform())
    for log in logs:
        line, = ax.semilogy(log.t, np.maximum(np.linalg.norm(log.e, axis=1),
                                              1e-12), label=log.name)
        radius = (ultimate_bounds or {}).get(log.name)
        if radius is not None and np.isfinite(radius):
            ax.axhline(radius, color=line.get_color(), ls="--", lw=1.0,
                       label=f"{log.name}: Theorem 1 + Lemma 1 ball")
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
