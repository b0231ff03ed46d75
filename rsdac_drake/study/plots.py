"""Matplotlib figures of closed-loop runs.

Every figure draws a controller in the colour of its kind
(:data:`KIND_COLOURS`: RDAC blue, RDAC with the robust term off orange,
Drake's InverseDynamicsController red, PD + gravity grey, sliding mode
green, Slotine-Li purple, its desired-compensation variant brown), the same
in every scenario; a second run of the same kind (say RDAC sampled) gets
the same colour with another line style. Legends sit outside the axes,
below the panels, so they cover no curve. ``kinds`` ({run name: controller
kind}) tells the figures each run's kind; without it a run's name is taken
as its kind. ``joints`` (:func:`rsdac_drake.control.joints.joints_of` of the plant)
names each joint's panel and gives its units (rad, N m for a revolute
joint; m, N for a prismatic one); without it the joints are revolute,
named joint_1 ... joint_n.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # noqa: E402  (files only; no screen needed)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..control.joints import common_unit, default_joints  # noqa: E402

KIND_COLOURS = {
    "rdac": "#1f77b4",          # blue
    "rdac_nominal": "#ff7f0e",  # orange
    "idc": "#d62728",           # red
    "pd_gravity": "#7f7f7f",    # grey
    "sliding_mode": "#2ca02c",  # green
    "slotine_li": "#9467bd",          # purple
    "slotine_li_desired": "#8c564b",  # brown
}
"""One colour per controller kind, fixed across scenarios and figures."""

_SPARE_COLOURS = ("#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf",
                  "#393b79", "#637939", "#843c39")
_LINE_STYLES = ("-", "--", "-.", ":")


def kind_colour(kind: str) -> str:
    """The colour of a controller kind: :data:`KIND_COLOURS`, or for any
    other kind one of a spare palette chosen by the kind's name (so it too
    is the same in every figure and every scenario)."""
    if kind in KIND_COLOURS:
        return KIND_COLOURS[kind]
    return _SPARE_COLOURS[zlib.crc32(kind.encode()) % len(_SPARE_COLOURS)]


def kind_styles(names, kinds=None) -> dict:
    """{name: dict(color=..., linestyle=...)} for controllers ``names`` in
    order (``kinds``: {name: controller kind}; without it a name is its
    kind): the kind's colour; the second, third ... of one kind dashed,
    dash-dotted, dotted. The one rule every figure styles controllers
    by."""
    kinds = kinds or {}
    seen: dict[str, int] = {}
    styles = {}
    for name in names:
        kind = kinds.get(name, name)
        index = seen.get(kind, 0)
        seen[kind] = index + 1
        styles[name] = dict(color=kind_colour(kind),
                            linestyle=_LINE_STYLES[index % len(_LINE_STYLES)])
    return styles


def run_styles(logs, kinds=None) -> dict:
    """{run name: dict(color=..., linestyle=...)}: :func:`kind_styles` of
    the runs; a diverged run faint and behind the others."""
    logs = list(logs)
    styles = kind_styles([log.name for log in logs], kinds)
    for log in logs:
        if getattr(log, "diverged", False):  # faint, behind the others
            styles[log.name].update(alpha=0.45, zorder=1.5)
    return styles


def _legend_below(fig, axes, ncol=None, **kwargs):
    """One legend for the figure, below the panels (outside every axes, so
    it covers no curve); entries gathered from all ``axes``, each label
    once. It always fits the figure's width: the columns (at most ``ncol``,
    default 4) are cut until it does, and the figure grows by the height the
    legend takes, so the panels keep theirs. Returns the legend (None
    without entries)."""
    handles, labels = [], []
    for ax in np.atleast_1d(axes).ravel():
        for handle, label in zip(*ax.get_legend_handles_labels()):
            if label not in labels and not label.startswith("_"):
                handles.append(handle)
                labels.append(label)
    if not handles:
        return None
    renderer = fig.canvas.get_renderer()
    ncol = max(1, min(len(labels), ncol or 4))
    while True:
        legend = fig.legend(handles, labels, loc="outside lower center",
                            ncol=ncol, fontsize="small", frameon=False,
                            **kwargs)
        width = legend.get_window_extent(renderer).width
        if ncol == 1 or width <= 0.97 * fig.bbox.width:
            break
        legend.remove()
        ncol -= 1
    fig.set_figheight(fig.get_figheight()
                      + legend.get_window_extent(renderer).height / fig.dpi)
    return legend


def _diverged(log) -> bool:
    return bool(getattr(log, "diverged", False))


def _label(log) -> str:
    """The run's name, marked when the run diverged."""
    return log.name + (" (diverged, stopped)" if _diverged(log) else "")


def _joints(joints, n: int) -> list:
    """``joints`` (n of them) or n default revolute joints."""
    if joints is None:
        return default_joints(n)
    joints = list(joints)
    if len(joints) != n:
        raise ValueError(f"plots: {len(joints)} joints given for runs with "
                         f"{n}; pass joints_of(plant) of the plant run")
    return joints


def _joint_panel(ax, i: int, joint, symbol: str, unit: str) -> None:
    """Names joint ``i``'s panel (its plant name and type in the title) and
    labels its y axis ``symbol_i (unit)``."""
    ax.set_title(f"joint {i + 1}: {joint.name} ({joint.type})",
                 fontsize="small", loc="left")
    ax.set_ylabel(f"{symbol}_{i + 1} ({unit})")


def _norm_unit(joints) -> str:
    """The unit of ‖e‖ over ``joints`` (neutral when they mix rad and m)."""
    return common_unit(j.position_unit for j in joints)


def _ylim_without_diverged(ax, logs, values) -> None:
    """When some run diverged, sets the y range from the runs that did not
    (``values(log)``: the plotted data), so a blow-up does not flatten the
    others; the diverged curve runs off the axes."""
    if not any(_diverged(log) for log in logs):
        return
    kept = [np.asarray(values(log), dtype=float) for log in logs
            if not _diverged(log)]
    kept = [v[np.isfinite(v)] for v in kept]
    kept = [v for v in kept if v.size]
    if not kept:
        return
    low = min(float(v.min()) for v in kept)
    high = max(float(v.max()) for v in kept)
    pad = 0.08 * (high - low) or 0.1 * max(abs(high), 1e-9)
    ax.set_ylim(low - pad, high + pad)
    off = []
    for log in logs:
        if _diverged(log):
            v = np.asarray(values(log), dtype=float)
            if np.any(~np.isfinite(v)) or np.any(v > high + pad) \
                    or np.any(v < low - pad):
                off.append(log.name)
    if off:
        ax.text(0.005, 0.96, f"clipped: {', '.join(off)} (diverged) runs "
                "off the axis", transform=ax.transAxes, ha="left", va="top",
                fontsize="x-small", color="0.25", gid="clipped",
                bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none",
                          alpha=0.8))


def _log_ylim_after_start(ax, logs, values) -> None:
    """A log y range from the data after each run's first sample (so an
    e(0) = 0, drawn at 1e-12, does not stretch the axis down), up to the
    top of the runs that did not diverge (a blow-up runs off the axes)."""
    later = [np.asarray(values(log), dtype=float)[1:] for log in logs]
    low = [v[np.isfinite(v) & (v > 1e-12)] for v in later]
    low = [float(v.min()) for v in low if v.size]
    kept = [np.asarray(values(log), dtype=float) for log in logs
            if not _diverged(log)] or [np.asarray(values(log), dtype=float)
                                       for log in logs]
    top = [v[np.isfinite(v)] for v in kept]
    top = [float(v.max()) for v in top if v.size]
    if low and top and max(top) > 0.0:
        ax.set_ylim(min(low) / 1.5, max(top) * 1.5)


def plot_comparison(logs, path, title: str = "", kinds=None,
                    joints=None) -> Path:
    """Writes a PNG comparing runs: ‖e(t)‖ on a log scale, each joint's error,
    and each joint's torque T_i(t). ``logs`` is a sequence of
    :class:`~rsdac_drake.sim.closed_loop.ClosedLoopLog`. Returns the path."""
    logs = list(logs)
    styles = run_styles(logs, kinds)
    n = logs[0].q.shape[1]
    joints = _joints(joints, n)
    fig, axes = plt.subplots(1 + 2 * n, 1, figsize=(9, 2.2 * (1 + 2 * n)),
                             sharex=True, layout="constrained")
    ax = axes[0]
    for log in logs:
        ax.semilogy(log.t, np.maximum(np.linalg.norm(log.e, axis=1), 1e-12),
                    label=_label(log), **styles[log.name])
    _log_ylim_after_start(ax, logs, lambda log: np.linalg.norm(log.e, axis=1))
    ax.set_ylabel(f"‖e‖ ({_norm_unit(joints)})")
    ax.grid(True, which="both", alpha=0.3)
    for i in range(n):
        ax = axes[1 + i]
        for log in logs:
            ax.plot(log.t, log.e[:, i], label=_label(log), **styles[log.name])
        _joint_panel(ax, i, joints[i], "e", joints[i].position_unit)
        ax.grid(True, alpha=0.3)
    for i in range(n):
        ax = axes[1 + n + i]
        for log in logs:
            ax.plot(log.t, log.tau[:, i], label=_label(log), **styles[log.name])
        _joint_panel(ax, i, joints[i], "T", joints[i].effort_unit)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    if title:
        fig.suptitle(title)
    _legend_below(fig, axes[:1])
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
    """Writes a PNG of a :class:`~rsdac_drake.analysis.certificate.RunCertificate`:
    V(t) under its Theorem 1 envelope (sharpened constants; the paper's
    dotted), ‖e_s‖ and ‖e‖ under theirs (Theorem 1 and Lemma 1), and the
    actual uncertainty ‖ΔR_r + T_u‖ under the bound R_r a + R_u b; the
    ultimate levels as dashed lines, or as an arrow and a note when off the
    data's scale; the verdict (holds / fails / not applicable, and whether
    the bound is informative) in the title. Where the theorem does not
    apply (verdict "not applicable" from ``cert.where``) no envelope or
    ultimate level is drawn from there on (none at all when it does not
    apply from the start), and each panel says so. Returns the path."""
    fig, axes = plt.subplots(4, 1, figsize=(9, 10.5), sharex=True,
                             constrained_layout=True)
    t = cert.t
    tiny = 1e-12
    # Where the envelopes mean something: all of the run, the part before
    # the theorem stops applying, or none of it.
    applies = np.ones(t.shape, dtype=bool)
    if cert.verdict == "not applicable":
        applies = t < (cert.where if cert.where is not None else t[0])
    none = not applies.any()
    note = ("no envelope" + ("" if none or applies.all()
                             else f" from t = {cert.where:.4g} s")
            + f": Theorem 1 does not apply ({cert.cause})")

    def log_panel(ax, value, envelope, ball, value_label, envelope_label,
                  ball_label, ylabel, paper_envelope=None):
        ax.semilogy(t, np.maximum(value, tiny), color="C0", label=value_label)
        top = float(np.max(value))
        if not none:
            ax.semilogy(t[applies], np.maximum(envelope, tiny)[applies],
                        color="C3", label=envelope_label)
            top = max(top, float(np.max(envelope[applies])))
            if paper_envelope is not None:
                ax.semilogy(t[applies],
                            np.maximum(paper_envelope, tiny)[applies],
                            color="C1", linestyle=":",
                            label="paper's envelope")
                top = max(top, float(np.max(paper_envelope[applies])))
        if applies.all():
            _mark_level(ax, ball, ball_label, "C2", top)
        else:
            ax.text(0.99, 0.96, note, transform=ax.transAxes, ha="right",
                    va="top", fontsize="small", color="0.2",
                    gid="not-applicable", bbox=dict(
                        boxstyle="round,pad=0.3", fc="#fff3cd", ec="0.5"))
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
                 f"= {cert.paper.gamma0:.3g}), γ = {cert.gamma:.3g}"
                 + ("" if none else f", max V/V_env = {cert.max_ratio:.3g}"
                    + ("" if applies.all() else " (over the whole run)")),
                 fontsize="medium")
    return _save(fig, path)


# ---- scenario figures --------------------------------------------------------
def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_tracking(logs, path, kinds=None, joints=None) -> Path:
    """Each joint's q(t) for every run, against q_d(t)."""
    logs = list(logs)
    styles = run_styles(logs, kinds)
    n = logs[0].q.shape[1]
    joints = _joints(joints, n)
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.9 * n + 1.2), sharex=True,
                             layout="constrained", squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(logs[0].t, logs[0].q_d[:, i], color="k", ls="--", lw=1.2,
                label="q_d (desired)", zorder=3)
        for log in logs:
            ax.plot(log.t, log.q[:, i], lw=1.0, label=_label(log),
                    **styles[log.name])
        _ylim_without_diverged(ax, logs, lambda log: np.concatenate(
            [log.q[:, i], log.q_d[:, i]]))
        _joint_panel(ax, i, joints[i], "q", joints[i].position_unit)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle("Joint tracking (tracking_error.png: the error per joint)")
    _legend_below(fig, axes, ncol=min(len(logs) + 1, 6))
    return _save(fig, path)


def plot_tracking_errors(logs, path, kinds=None, joints=None) -> Path:
    """Each joint's tracking error e_i(t) = q_i - q_{d,i} for every run:
    where controllers that all look on the trajectory in
    :func:`plot_tracking` differ. The y range is set by the runs after the
    first tenth of the run; where the initial transient goes off the axes a
    note in the panel says so, with its peak."""
    logs = list(logs)
    styles = run_styles(logs, kinds)
    n = logs[0].q.shape[1]
    joints = _joints(joints, n)
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.9 * n + 1.2), sharex=True,
                             layout="constrained", squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        peak, early, until = 0.0, 0.0, 0.0
        for log in logs:
            ax.plot(log.t, log.e[:, i], lw=0.9, label=_label(log),
                    **styles[log.name])
            cut = log.t[0] + 0.1 * (log.t[-1] - log.t[0])
            late = log.e[log.t >= cut, i]
            if late.size and np.all(np.isfinite(late)) and not _diverged(log):
                peak = max(peak, float(np.max(np.abs(late))))
                first = np.abs(log.e[log.t < cut, i])
                if first.size and float(first.max()) > early:
                    early, until = float(first.max()), float(cut)
        unit = joints[i].position_unit
        if peak > 0.0:
            ax.set_ylim(-1.15 * peak, 1.15 * peak)
            if early > 1.15 * peak:
                ax.text(0.995, 0.96, f"initial transient off the axes: "
                        f"|e_{i + 1}| up to {early:.3g} {unit} before t = "
                        f"{until:.3g} s", transform=ax.transAxes, ha="right",
                        va="top", fontsize="x-small", color="0.25",
                        gid="transient", bbox=dict(
                            boxstyle="round,pad=0.2", fc="white", ec="none",
                            alpha=0.8))
        ax.axhline(0.0, color="k", lw=0.6)
        _joint_panel(ax, i, joints[i], "e", unit)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle("Tracking error per joint, e = q - q_d")
    _legend_below(fig, axes, ncol=min(len(logs), 6))
    return _save(fig, path)


def plot_error_norms(logs, path, ultimate_bounds=None, kinds=None,
                     events=None, joints=None) -> Path:
    """‖e(t)‖ on a log scale for every run, and the ultimate ‖e‖ bound of
    Theorem 1 + Lemma 1 where a certificate gives one (``ultimate_bounds``:
    {run name: radius}): dashed if near the data, else an arrow at the top
    with the value (the axis stays on the data). Dotted vertical lines mark
    the ``events`` (rsdac_drake.sim.events). The y range is the data's after
    the first sample (an e(0) = 0 does not stretch it down to 1e-12)."""
    logs = list(logs)
    styles = run_styles(logs, kinds)
    joints = _joints(joints, logs[0].q.shape[1])
    unit = _norm_unit(joints)
    fig, ax = plt.subplots(figsize=(9, 4.6), layout="constrained")
    for event in events or []:
        ax.axvline(event.at, color="0.4", ls=":", lw=1.0)
        ax.text(event.at, 1.0, f" {type(event).__name__}", rotation=90,
                va="top", ha="left", fontsize="x-small", color="0.3",
                transform=ax.get_xaxis_transform())
    lines = {}
    top = 0.0
    for log in logs:
        norm = np.maximum(np.linalg.norm(log.e, axis=1), 1e-12)
        line, = ax.semilogy(log.t, norm, label=_label(log),
                            **styles[log.name])
        lines[log.name] = line
        finite = norm[np.isfinite(norm)]
        if finite.size and not _diverged(log):
            top = max(top, float(np.max(finite)))
    _log_ylim_after_start(ax, logs, lambda log: np.linalg.norm(log.e, axis=1))
    # The certificates' ultimate ‖e‖ bounds: a line when near the data,
    # else an arrow with the value, so the axis stays on the data.
    marked = [(name, radius) for name, radius in
              (ultimate_bounds or {}).items() if name in lines
              and radius is not None and np.isfinite(radius)]
    slot = 0
    for name, radius in marked:
        slot += _mark_level(ax, radius,
                            f"{name}: ultimate bound {radius:.3g} {unit}",
                            lines[name].get_color(), top, slot)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"‖e‖ ({unit})")
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title("Tracking error norm")
    _legend_below(fig, [ax])
    return _save(fig, path)


def _mark_effort_limit(ax, limit, data, unit: str = "N m") -> None:
    """±``limit`` as dotted lines when within 2× of the torques plotted
    (``data``), else a note at the top of the panel, so a limit far above
    the torques (the iiwa's 320 N m against tens) does not flatten them."""
    finite = [np.abs(v[np.isfinite(v)]) for v in data]
    top = max((float(v.max()) for v in finite if v.size), default=0.0)
    if top > 0.0 and limit > 2.0 * top:
        ax.text(0.995, 0.96, f"effort limit ±{limit:.4g} {unit} (off scale)",
                transform=ax.transAxes, ha="right", va="top",
                fontsize="x-small", color="0.25",
                bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none",
                          alpha=0.8))
        return
    for sign in (-1, 1):
        ax.axhline(sign * limit, color="k", ls=":", lw=1,
                   label="effort limit")


def _mark_limit_in_force(ax, t, limit) -> None:
    """±the effort limit in force (a step where an event derates it)."""
    for sign in (-1, 1):
        ax.plot(t, sign * limit, color="k", ls=":", lw=1,
                drawstyle="steps-post", label="effort limit in force")


def _derated_limit(logs, effort_limits, i):
    """(t, joint i's limit in force) of the first run whose events derate
    it, or None."""
    from ..sim.events import limits_in_force
    for log in logs:
        if getattr(log, "events", None):
            limit = limits_in_force(log.events, log.t, effort_limits)[:, i]
            if np.any(limit != effort_limits[i]):
                return log.t, limit
    return None


def plot_torques(logs, path, effort_limits=None, kinds=None,
                 joints=None) -> Path:
    """Each joint's commanded torque for every run, with the effort limits
    when given: dotted lines when within 2× of the torques, else a note
    with the value (the axis stays on the data). Where events derate a
    limit (``!Derate``) the line is the limit in force at each time. A
    sampled controller's torque is drawn from its holds, as steps."""
    logs = list(logs)
    styles = run_styles(logs, kinds)
    n = logs[0].tau.shape[1]
    joints = _joints(joints, n)
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.9 * n + 1.2), sharex=True,
                             layout="constrained", squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        unit = joints[i].effort_unit
        for log in logs:
            holds = getattr(log, "tau_holds", None)
            if holds is not None and holds.shape[0]:
                # A sampled controller's holds, each once, as steps (the
                # log's period would see one hold in every few).
                ax.plot(np.append(log.t_holds, log.hold_end),
                        np.append(holds[:, i], holds[-1, i]), lw=0.9,
                        drawstyle="steps-post", label=_label(log),
                        **styles[log.name])
                continue
            ax.plot(log.t, log.tau[:, i], lw=0.9, label=_label(log),
                    **styles[log.name])
        derated = (None if effort_limits is None
                   else _derated_limit(logs, effort_limits, i))
        if derated is not None:
            _mark_limit_in_force(ax, *derated)
        elif effort_limits is not None and np.isfinite(effort_limits[i]):
            _mark_effort_limit(ax, float(effort_limits[i]), [
                log.tau[:, i] for log in logs if not _diverged(log)], unit)
        _ylim_without_diverged(ax, logs, lambda log: log.tau[:, i])
        _joint_panel(ax, i, joints[i], "T", unit)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle("Commanded torques and forces" if any(
        j.type == "prismatic" for j in joints) else "Commanded torques")
    _legend_below(fig, axes, ncol=min(len(logs) + 1, 6))
    return _save(fig, path)


def _robust_term_on(log, kinds) -> bool:
    kind = (kinds or {}).get(log.name, log.name)
    if kind == "rdac_nominal":
        return False
    robust = log.diagnostics.get("robust_torque")
    return robust is None or bool(np.any(robust != 0.0))


_GAIN_UNITS = ("N m", "N m per unit of ‖x_e‖", "N m per unit of ‖x_e‖²")


def _gain_unit(j: int) -> str:
    return _GAIN_UNITS[j] if j < 3 else f"N m per unit of ‖x_e‖^{j}"


def plot_adaptive_gains(logs, path, kinds=None) -> Path | None:
    """The adapted bound gains of every run whose robust term is on: â_j(t)
    (φ̂_r = Σ_j â_j ‖x_e‖^j, so â_j in N m per unit of ‖x_e‖^j) and b̂_j(t)
    (φ̂_u, likewise), a panel per gain. A run with the robust term off
    (``rdac_nominal``) is left out: its gains adapt but act on nothing.
    When b̂ = â throughout in every run (the two laws coincide when
    λ_u = λ_r, ω_u = ω_r, p = 2 and b̂(0) = â(0), as by default), one
    column is drawn and the title says so. None if no run has gains."""
    logs = [log for log in logs if "adaptive_state" in log.diagnostics]
    shown = [log for log in logs if _robust_term_on(log, kinds)]
    left_out = [log.name for log in logs if log not in shown]
    if not shown:
        return None
    styles = run_styles(logs, kinds)
    n_b = max(log.diagnostics["adaptive_state"].shape[1] - 3 for log in shown)
    same = all(
        log.diagnostics["adaptive_state"].shape[1] == 6 and np.allclose(
            log.diagnostics["adaptive_state"][:, :3],
            log.diagnostics["adaptive_state"][:, 3:], rtol=1e-9, atol=1e-12)
        for log in shown)
    rows = 3 if same else max(3, n_b)
    cols = 1 if same else 2
    fig, axes = plt.subplots(rows, cols, figsize=(9 if same else 11,
                                                  2.2 * rows + 1.3),
                             sharex=True, layout="constrained", squeeze=False)
    for log in shown:
        state = log.diagnostics["adaptive_state"]
        for j in range(3):
            axes[j, 0].plot(log.t, state[:, j], label=_label(log),
                            **styles[log.name])
        if not same:
            for j in range(state.shape[1] - 3):
                axes[j, 1].plot(log.t, state[:, 3 + j], label=_label(log),
                                **styles[log.name])
    for j in range(3):
        _ylim_without_diverged(
            axes[j, 0], shown,
            lambda log: log.diagnostics["adaptive_state"][:, j])
    if not same:
        for j in range(n_b):
            _ylim_without_diverged(
                axes[j, 1], shown,
                lambda log: log.diagnostics["adaptive_state"][:, 3 + j])
    for j in range(rows):
        name = f"â_{j} = b̂_{j}" if same else f"â_{j}"
        if j < 3:
            axes[j, 0].set_ylabel(f"{name}\n({_gain_unit(j)})", fontsize=9)
        else:
            axes[j, 0].set_visible(False)
        if not same:
            if j < n_b:
                axes[j, 1].set_ylabel(f"b̂_{j}\n({_gain_unit(j)})",
                                      fontsize=9)
            else:
                axes[j, 1].set_visible(False)
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    if not same:
        axes[0, 0].set_title("â: bound gains of ΔR_r (φ̂_r = R_r â)",
                             fontsize=10)
        axes[0, 1].set_title("b̂: bound gains of T_u (φ̂_u = R_u b̂)",
                             fontsize=10)
    title = "Adapted bound gains"
    if same:
        title += (" (b̂ = â throughout: with λ_u = λ_r, ω_u = ω_r, p = 2 "
                  "and b̂(0) = â(0) the two laws are the same)")
    if left_out:
        title += (f"\nnot shown: {', '.join(left_out)} (robust term off: "
                  "its gains adapt but act on nothing)")
    fig.suptitle(title, fontsize=10)
    _legend_below(fig, axes)
    return _save(fig, path)


def plot_bound_estimates(logs, certificates, path, kinds=None) -> Path | None:
    """What the adaptation does: φ̂_r + φ̂_u (the bound the robust term uses,
    thick) of every run that logs it, against the actual uncertainty
    ‖ΔR_r + T_u‖ computed from the true plant (thin, faint) where a
    certificate gives it (``certificates``: {run name: RunCertificate}; a
    run without one, e.g. with events, gets the adapted bound only and the
    title says so). Each run in its style (:func:`run_styles`: a second run
    of a kind dashed); a diverged run's blow-up runs off the axis, noted.
    None if no run logs the bound."""
    logs = [log for log in logs if "bound_estimates" in log.diagnostics]
    if not logs:
        return None
    certificates = certificates or {}
    styles = run_styles(logs, kinds)
    fig, ax = plt.subplots(figsize=(9, 4.8), layout="constrained")
    for log in logs:
        phi = log.diagnostics["bound_estimates"].sum(axis=1)
        style = dict(styles[log.name])
        ax.plot(log.t, phi, lw=1.6, label=f"{_label(log)}: φ̂_r + φ̂_u "
                "(adapted)", gid=f"adapted:{log.name}", **style)
        cert = certificates.get(log.name)
        if cert is not None:
            style["alpha"] = 0.5 * style.get("alpha", 1.0)
            ax.plot(cert.t, cert.uncertainty_norm, lw=0.8,
                    label=f"{log.name}: ‖ΔR_r + T_u‖ (actual)",
                    gid=f"actual:{log.name}", **style)

    def values(log):
        phi = log.diagnostics["bound_estimates"].sum(axis=1)
        cert = certificates.get(log.name)
        return phi if cert is None else np.concatenate(
            [phi, np.asarray(cert.uncertainty_norm, dtype=float)])
    _ylim_without_diverged(ax, logs, values)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("torque (N m)")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    title = "Adapted bound against the actual uncertainty"
    missing = [log.name for log in logs if log.name not in certificates]
    if missing:
        import textwrap
        title += "\n" + textwrap.fill(
            f"actual not computed for {', '.join(missing)} (no certificate "
            "for the run: with events, sampled or diverged)", 100)
    ax.set_title(title, fontsize="medium")
    _legend_below(fig, [ax], ncol=2)
    return _save(fig, path)


def parameter_relative_error(theta_hat, theta) -> np.ndarray:
    """‖θ̂(t) − θ‖ / ‖θ‖ for each row of ``theta_hat`` (K, p)."""
    theta = np.asarray(theta, dtype=float)
    return (np.linalg.norm(np.asarray(theta_hat) - theta, axis=1)
            / np.linalg.norm(theta))


def plot_parameter_errors(logs, true_parameters, path,
                          kinds=None) -> Path | None:
    """Slotine-Li's parameter estimates against the true robot's θ: the
    relative error ‖θ̂(t) − θ‖ / ‖θ‖ of every run that logs
    ``parameter_estimates`` and whose θ is known (``true_parameters``:
    {run name: θ}). None if no run has both."""
    pairs = [(log, true_parameters[log.name]) for log in logs
             if log.name in (true_parameters or {})
             and "parameter_estimates" in log.diagnostics]
    if not pairs:
        return None
    styles = run_styles([log for log, _ in pairs], kinds)
    fig, ax = plt.subplots(figsize=(9, 4.8), layout="constrained")
    for log, theta in pairs:
        ax.plot(log.t, parameter_relative_error(
            log.diagnostics["parameter_estimates"], theta),
            label=_label(log), **styles[log.name])
    ax.set_xlabel("t (s)")
    ax.set_ylabel("‖θ̂ − θ‖ / ‖θ‖")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.set_title("Parameter estimates against the true robot's lumped "
                 "parameters (θ̂(0) = θ₀, the nominal model)")
    _legend_below(fig, [ax])
    return _save(fig, path)
