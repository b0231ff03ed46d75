"""The report of a campaign: ``summary.md`` and the plots (docs/campaigns.md).

From the table of :mod:`rsdac_drake.study.campaign` (one row per (draw,
controller)). No run is left out of a statistic: a run that diverged,
faulted, raised or hit the time limit, and a finished run that never
entered the ball, counts as +∞ (worse than any finished value; "never" for
the time into the ball):

- per controller, the 5 / 50 / 95 % quantiles of each metric over all its
  runs (:func:`quantiles`: numpy's linear interpolation, +∞ where it
  touches a run that counts as +∞);
- the per-draw ratio RDAC / IDC of the RMS error and of ∫‖T‖² dt
  (:func:`ratios`: 0 where only IDC failed, +∞ where only RDAC failed,
  undefined and counted where both failed), its quantiles and how often
  RDAC wins (the ratios themselves in ``ratios.csv``);
- per controller, the runs that finished, diverged, faulted, raised or hit
  the time limit (:func:`outcome_counts`), and the rate at which
  Theorem 1's certificate holds;
- ``rms_distribution.png``: the empirical CDF of the RMS error per
  controller over all its runs, the ones that count as +∞ drawn as a step
  off the right edge with their count; ``ratio_vs_dimensions.png``: the RMS
  ratio against each varied dimension (0 and +∞ at the bottom and top
  edges); ``win_map.png`` (two varied dimensions): where RDAC wins and by
  how much.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .folders import (CAMPAIGN_FOLDER, atomic_text, atomic_write,
                      register_files)
from .results import markdown_cell, markdown_rows, unit_titles

QUANTILES = (0.05, 0.5, 0.95)
SUMMARY_METRICS = (
    ("rms_error", "RMS ‖e‖ after settling (rad)"),
    ("max_error", "max ‖e‖ after settling (rad)"),
    ("settling_time", "time into the ball (s)"),
    ("peak_torque", "peak |T| (N m)"),
    ("torque_energy", "∫‖T‖² dt (N² m² s)"),
    ("torque_total_variation_rate", "TV(T) per s (N m/s)"),
    ("wall_time", "wall (s)"),
)
OUTCOMES = (("ok", "finished"), ("diverged", "diverged"),
            ("timeout", "time limit"), ("error", "raised"),
            ("faulted", "faulted"))
"""The statuses of a run, in the order the tables show them."""
MEASURED = ("wall_time",)
"""Metrics every run has as measured (a run that did not finish still took
its wall time); every other metric of a run that did not finish is +∞."""


def _text(value) -> str:
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return "n/a"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def md_cell(value) -> str:
    """A value as a Markdown table cell (pipes escaped, no line breaks)."""
    return markdown_cell(_text(value))


def md_table(header, rows) -> str:
    """A valid Markdown table (:func:`rsdac_drake.study.results.markdown_rows`)."""
    return markdown_rows([_text(h) for h in header],
                         [[_text(v) for v in row] for row in rows])


def outcome_counts(runs) -> dict:
    """{status: number of ``runs`` with it} for every status of
    :data:`OUTCOMES` (and any other status the table holds)."""
    counts = {status: 0 for status, _ in OUTCOMES}
    for status in runs["status"]:
        counts[status] = counts.get(status, 0) + 1
    return counts


def outcome_text(runs) -> str:
    """"n finished, n diverged, n faulted" (and the runs that raised or hit
    the time limit, when there are any)."""
    counts = outcome_counts(runs)
    names = dict(OUTCOMES)
    parts = [f"{counts[s]} {names[s]}" for s in ("ok", "diverged",
                                                  "faulted")]
    parts += [f"{count} {names.get(status, status)}"
              for status, count in counts.items()
              if status not in ("ok", "diverged", "faulted") and count]
    return ", ".join(parts)


def ranked(runs, key: str) -> np.ndarray:
    """Metric ``key`` of every run, ready to rank: the value of a finished
    run, +∞ for a run that did not finish (diverged, faulted, raised, hit
    the time limit) and for a non-finite value (a finished run that
    never entered the ball has no time into it: +∞, "never"). A
    :data:`MEASURED` metric keeps its value for every run."""
    values = runs[key].to_numpy(dtype=float, na_value=np.nan)
    keep = np.isfinite(values)
    if key not in MEASURED:
        keep &= (runs["status"] == "ok").to_numpy()
    return np.where(keep, values, np.inf)


def quantiles(values, levels=QUANTILES) -> list[float]:
    """The ``levels`` quantiles of ``values`` (+∞ allowed): numpy's default
    linear interpolation between the order statistics x_(lo), x_(hi) at
    h = (n − 1) q, +∞ when the interpolation touches a +∞ (so a run that
    counts as +∞ is worse than any finite value)."""
    x = np.sort(np.asarray(values, dtype=float))
    out = []
    for q in levels:
        h = (x.size - 1) * q
        lo, hi = int(np.floor(h)), int(np.ceil(h))
        if np.isinf(x[hi]):
            out.append(np.inf)
        else:
            out.append(float(x[lo] + (h - lo) * (x[hi] - x[lo])))
    return out


def _value_text(value: float, key: str = "") -> str:
    """A quantile or ratio as text: +∞ is "never" for the time into the
    ball, "∞" otherwise."""
    if np.isinf(value):
        return "never" if key == "settling_time" else "∞"
    return f"{value:.3g}"


def _pair(scenario, frame):
    """The labels of the first RDAC and the first IDC controller."""
    kinds = {c.label: c.kind for c in scenario.controllers}
    present = list(dict.fromkeys(frame["controller"]))
    rdac = next((l for l in present if kinds.get(l) == "rdac"), None)
    idc = next((l for l in present if kinds.get(l) == "idc"), None)
    return rdac, idc


def _ratio(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a / b of two :func:`ranked` arrays: a finite over +∞ is 0, +∞ over a
    finite is +∞, +∞ over +∞ is undefined (NaN)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        out = a / b
    out = np.where(np.isfinite(a) & np.isinf(b), 0.0, out)
    out = np.where(np.isinf(a) & np.isinf(b), np.nan, out)
    return out


def ratios(frame, rdac: str, idc: str):
    """Per draw that ran both: the status of each, and the RMS error and
    ∫‖T‖² of ``rdac`` over those of ``idc`` (DataFrame indexed by draw) on
    :func:`ranked` values: 0 where only ``idc`` did not finish, +∞ where
    only ``rdac`` did not, NaN where neither finished."""
    a = frame[frame["controller"] == rdac].set_index("draw")
    b = frame[frame["controller"] == idc].set_index("draw")
    common = a.index.intersection(b.index)
    a, b = a.loc[common], b.loc[common]
    out = a.loc[:, []].copy()
    out[f"{rdac}_status"] = a["status"]
    out[f"{idc}_status"] = b["status"]
    out["rms_ratio"] = _ratio(ranked(a, "rms_error"), ranked(b, "rms_error"))
    out["energy_ratio"] = _ratio(ranked(a, "torque_energy"),
                                 ranked(b, "torque_energy"))
    return out


def ratio_counts(values) -> dict:
    """How many per-draw ratios are finite, 0 because only the second
    controller failed ("zero"), +∞ because only the first did ("inf"), and
    undefined because both did ("neither")."""
    values = np.asarray(values, dtype=float)
    return {"both": int(np.sum(np.isfinite(values) & (values > 0.0))),
            "zero": int(np.sum(values == 0.0)),
            "inf": int(np.sum(np.isinf(values))),
            "neither": int(np.sum(np.isnan(values)))}


QUANTILE_NOTE = (
    "Quantiles over every run of the controller (numpy's linear "
    "interpolation): a run that did not finish (diverged, faulted, raised "
    "or hit the time limit) counts as ∞, worse than any finished run, "
    "and a quantile that reaches it is ∞; in the time into the ball such a "
    "run, and a finished run that never entered the ball to stay, is "
    "\"never\". The wall time is as measured for every run.")


def metric_titles(joints=None) -> list[tuple[str, str]]:
    """(key, column title) of :data:`SUMMARY_METRICS`, in the units of the
    plant's ``joints`` (rad and N m without them; m and N for a robot of
    prismatic joints; "mixed: rad, m" for a norm over both)."""
    return unit_titles(SUMMARY_METRICS, joints)


def summary_markdown(campaign, scenario, frame, joints=None) -> str:
    """The text of summary.md (units from the plant's ``joints``,
    :func:`metric_titles`)."""
    order = list(dict.fromkeys(frame["controller"]))
    lines = [f"# Campaign: {campaign.description or 'campaign'}", "",
             f"Base scenario: {md_cell(campaign.scenario)}; {campaign.draws}"
             f" draws, sampler {campaign.sampler}, seed {campaign.seed}; "
             f"{scenario.duration:g} s per run; {len(frame)} runs in the "
             f"table ({outcome_text(frame)}).", "", "## Dimensions", ""]
    lines.append(md_table(
        ["dimension", "range or choices", "sampled min", "sampled max"],
        [[d.name, (f"[{d.range[0]:g}, {d.range[1]:g}]"
                   + (" (log)" if d.log else "")) if d.range else
          ", ".join(f"{c:g}" for c in d.choices),
          float(frame[d.name].min()) if len(frame) else None,
          float(frame[d.name].max()) if len(frame) else None]
         for d in campaign.dimensions]))
    lines += ["", "## Outcomes", ""]
    rows = []
    for label in order:
        runs = frame[frame["controller"] == label]
        counts = outcome_counts(runs)
        verdicts = runs["certificate_verdict"]
        verdicts = verdicts[verdicts != ""]
        held = int((verdicts == "holds").sum())
        other = int((verdicts == "not applicable").sum())
        rows.append([label, len(runs)] + [counts[s] for s, _ in OUTCOMES]
                    + [(f"{held} / {len(verdicts)} "
                        f"({held / len(verdicts):.0%})"
                        + (f", {other} not applicable" if other else ""))
                       if len(verdicts) else "n/a"])
    lines.append(md_table(["controller", "runs"]
                          + [name for _, name in OUTCOMES]
                          + ["Theorem 1 holds"], rows))
    lines += ["", "## Quantiles (5 / 50 / 95 %) over all runs", "",
              QUANTILE_NOTE, ""]
    titles = metric_titles(joints)
    header = ["controller", "runs"] + [title for _, title in titles]
    rows = []
    for label in order:
        runs = frame[frame["controller"] == label]
        row = [label, outcome_text(runs)]
        for key, _ in titles:
            values = ranked(runs, key)
            row.append(" / ".join(_value_text(q, key)
                                  for q in quantiles(values))
                       if values.size else "n/a")
        rows.append(row)
    lines.append(md_table(header, rows))
    rdac, idc = _pair(scenario, frame)
    lines += ["", "## RDAC / IDC per draw", ""]
    if rdac is None or idc is None:
        lines.append("No ratio: the campaign runs no pair of an `rdac` and "
                     "an `idc` controller.")
    else:
        r = ratios(frame, rdac, idc)
        lines += [f"Per draw, on the values above: where only {idc} did "
                  f"not finish the ratio is 0 ({rdac} better), where only "
                  f"{rdac} did not it is ∞, where neither finished it is "
                  "undefined (counted, and left out of the quantiles and "
                  "the share).", ""]
        rows = []
        for key, title in (("rms_ratio", "RMS ‖e‖"),
                           ("energy_ratio", "∫‖T‖² dt")):
            values = r[key].to_numpy(dtype=float)
            counts = ratio_counts(values)
            defined = values[~np.isnan(values)]
            wins = int(np.sum(defined < 1.0))
            rows.append([f"{title} of {rdac} / {idc}", values.size,
                         counts["both"], counts["zero"], counts["inf"],
                         counts["neither"]] + (
                [_value_text(q) for q in quantiles(defined)]
                + [f"{wins} / {defined.size} ({wins / defined.size:.1%})"]
                if defined.size else ["n/a"] * 4))
        lines.append(md_table(
            ["ratio", "draws", "both finished", f"only {rdac} finished (0)",
             f"only {idc} finished (∞)", "neither finished (undefined)",
             "5 %", "50 %", "95 %", "draws with ratio < 1"], rows))
    lines.append("")
    return "\n".join(lines)


def _log_axis(axis, set_scale) -> None:
    """A log axis for a log-sampled dimension, plain numbers, no minor
    labels."""
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter
    set_scale("log")
    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(ScalarFormatter())
    axis.set_minor_formatter(NullFormatter())


def _save(fig, out: Path, name: str) -> Path:
    """Saves ``fig`` as ``out/name`` (listed in the manifest first, then
    written atomically)."""
    register_files(out, CAMPAIGN_FOLDER, [name])
    atomic_write(out / name, lambda tmp: fig.savefig(tmp, dpi=110,
                                                     format="png"))
    return out / name


# A dimension's readable name and unit (None: no unit), by its key.
_DIMENSION_NAMES = {
    "mass_scale": ("mass scale", "× nominal"),
    "com_offset": ("centre-of-mass offset", "m"),
    "payload_mass": ("payload mass", "kg"),
    "payload_radius": ("payload radius", "m"),
    "payload_offset": ("payload offset", "m"),
    "joint_damping": ("joint damping", "N m s/rad"),
    "viscous": ("viscous friction", "N m s/rad"),
    "coulomb": ("Coulomb friction", "N m"),
    "coulomb_velocity": ("Coulomb velocity scale", "rad/s"),
    "initial_error": ("initial error", "rad"),
    "error_cap": ("divergence cap on ‖e‖", "rad"),
    "ball_radius": ("ball radius", "rad"),
    "settle_time": ("settle time", "s"),
    "duration": ("duration", "s"),
    "sample_period": ("sample period", "s"),
    "time_step": ("plant time step", "s"),
    "position_std": ("position noise std", "rad"),
    "velocity_std": ("velocity noise std", "rad/s"),
    "period": ("period", "s"),
    "mu": ("gain μ", "1/s"),
    "k_a": ("gain k_a", "N m s/rad"),
    "lambda_r": ("adaptation gain λ_r", None),
    "lambda_u": ("adaptation gain λ_u", None),
    "omega_r": ("leakage ω_r", None),
    "omega_u": ("leakage ω_u", None),
    "xi_alpha": ("ξ(0) = α", "N m rad/s"),
    "xi_beta": ("ξ's decay rate β", "1/s"),
}


# Per-joint keys whose unit is the joint's (rsdac_drake.control.joints.Joint).
_JOINT_UNITS = {
    "initial_error": lambda j: j.position_unit,
    "viscous": lambda j: f"{j.effort_unit} s/{j.position_unit}",
    "coulomb": lambda j: j.effort_unit,
}


def dimension_label(name: str, joints=None) -> str:
    """An axis label for dimension ``name``: a readable name with its unit,
    then the key path (e.g. "mass scale, l2 (× nominal)" over
    "robot.mismatch.mass_scale[l2]"); the key path alone for a key this
    table does not know. With the plant's ``joints``
    (:func:`rsdac_drake.control.joints.joints_of`) a per-joint key names its joint
    and takes its unit (m for a prismatic joint's initial error)."""
    from .campaign_worker import parse_path
    try:
        tokens = parse_path(name)
    except ValueError:
        return name
    known = [i for i, t in enumerate(tokens)
             if isinstance(t, str) and t in _DIMENSION_NAMES]
    if not known:
        return name
    readable, unit = _DIMENSION_NAMES[tokens[known[-1]]]
    key = tokens[known[-1]]
    after = tokens[known[-1] + 1:]
    if after:
        which = after[0]
        if isinstance(which, int) and joints is not None \
                and which < len(joints):
            readable += f", joint {which + 1} ({joints[which].name})"
            if key in _JOINT_UNITS:
                unit = _JOINT_UNITS[key](joints[which])
        else:
            readable += (f", joint {which + 1}" if isinstance(which, int)
                         else f", {which}")
    return (f"{readable} ({unit})" if unit else readable) + f"\n{name}"


def rms_distribution_figure(scenario, frame):
    """The empirical CDF of the RMS error per controller over all its runs
    (a matplotlib Figure): the finished runs as a step, the runs that count
    as +∞ (:func:`ranked`) as the rest of the step, off the right edge,
    marked there with ▸ and their count in the legend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.transforms import blended_transform_factory
    from .plots import kind_styles
    order = list(dict.fromkeys(frame["controller"]))
    styles = kind_styles(order, {c.label: c.kind
                                 for c in scenario.controllers})
    values = {label: np.sort(ranked(frame[frame["controller"] == label],
                                    "rms_error")) for label in order}
    finite = np.concatenate([v[np.isfinite(v)] for v in values.values()]
                            + [np.zeros(0)])
    finite = finite[finite > 0.0]
    low, high = ((float(finite.min()) / 1.5, float(finite.max()) * 1.5)
                 if finite.size else (1e-3, 1.0))
    fig, ax = plt.subplots(figsize=(6.8, 4.6), layout="constrained")
    edge = blended_transform_factory(ax.transAxes, ax.transData)
    for label in order:
        v = values[label]
        done = v[np.isfinite(v)]
        n, k = v.size, done.size
        failed = n - k
        text = f"{label}: {outcome_text(frame[frame['controller'] == label])}"
        if failed:
            text += f"; {failed} at +∞ (▸ right edge)"
        ax.step(np.concatenate([done, [high]]) if k else [low, high],
                np.concatenate([np.arange(1, k + 1) / n, [k / n]])
                if k else [0.0, 0.0], where="post", label=text,
                gid=f"cdf:{label}", **styles[label])
        if failed:
            ax.plot([1.0], [k / n], marker=">", markersize=8,
                    transform=edge, clip_on=False, linestyle="none",
                    color=styles[label]["color"], gid=f"cdf-inf:{label}")
    ax.set_xscale("log")
    ax.set_xlim(low, high)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel("RMS ‖e‖ after settling (rad)")
    ax.set_ylabel("fraction of runs")
    ax.set_title("RMS tracking error over the campaign's draws\n"
                 "(a run that did not finish counts at +∞: the step to 1 "
                 "is off the right edge)", fontsize="medium")
    ax.grid(True, which="both", alpha=0.3)
    fig.legend(loc="outside lower center", fontsize="small", frameon=False,
               ncol=1)
    return fig


def _joints(scenario):
    """The nominal plant's joints (None if the model does not load)."""
    from ..control.joints import joints_of
    from ..sim.robots import load_plant
    from .scenarios import model_location
    try:
        return joints_of(load_plant(model_location(scenario)))
    except Exception:  # noqa: BLE001 - labels fall back to the key's unit
        return None


def ratio_figure(campaign, scenario, frame, joints=None):
    """The per-draw RMS ratio RDAC / IDC against each varied dimension (a
    matplotlib Figure, or None without a pair): finite ratios as points, 0
    (only IDC failed) as ▼ on the bottom edge, +∞ (only RDAC failed) as ▲
    on the top edge, the counts in the title."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.transforms import blended_transform_factory
    rdac, idc = _pair(scenario, frame)
    dims = [d.name for d in campaign.dimensions]
    if rdac is None or idc is None or not dims:
        return None
    r = ratios(frame, rdac, idc)
    if not len(r):
        return None
    values = frame[frame["controller"] == rdac].set_index("draw")
    ratio = r["rms_ratio"].to_numpy(dtype=float)
    counts = ratio_counts(ratio)
    positive = ratio[np.isfinite(ratio) & (ratio > 0.0)]
    cols = min(3, len(dims))
    rows = int(np.ceil(len(dims) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.4 * cols,
                                                  3.4 * rows + 1.0),
                             squeeze=False, layout="constrained")
    log = {d.name: d.log for d in campaign.dimensions}
    for ax, name in zip(axes.flat, dims):
        x = values.loc[r.index, name].to_numpy(dtype=float)
        ok = np.isfinite(ratio) & (ratio > 0.0)
        ax.scatter(x[ok], ratio[ok], s=10, alpha=0.7, gid="ratio:finite")
        edge = blended_transform_factory(ax.transData, ax.transAxes)
        for mask, y, marker, tag in ((ratio == 0.0, 0.0, "v", "zero"),
                                     (np.isinf(ratio), 1.0, "^", "inf")):
            if mask.any():
                ax.plot(x[mask], np.full(mask.sum(), y), marker=marker,
                        linestyle="none", color="C3", transform=edge,
                        clip_on=False, gid=f"ratio:{tag}")
        if log[name]:
            _log_axis(ax.xaxis, ax.set_xscale)
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.set_yscale("log")
        if positive.size:
            ax.set_ylim(float(positive.min()) / 1.5,
                        float(positive.max()) * 1.5)
        ax.set_xlabel(dimension_label(name, joints), fontsize=8)
        ax.set_ylabel(f"RMS ‖e‖ {rdac} / {idc} (ratio)", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    for ax in list(axes.flat)[len(dims):]:
        ax.set_visible(False)
    fig.suptitle(
        f"per-draw RMS ‖e‖ ratio (< 1: {rdac} tracks better); "
        f"{len(r)} draws: {counts['both']} both finished, {counts['zero']} "
        f"only {rdac} finished (0, ▼ bottom edge),\n{counts['inf']} only "
        f"{idc} finished (∞, ▲ top edge), {counts['neither']} neither "
        "finished (no ratio, not drawn)", fontsize="medium")
    return fig


def write_plots(out: Path, campaign, scenario, frame,
                joints=None) -> list[Path]:
    """The campaign's PNGs in ``out`` (axis units from the plant's
    ``joints``, loaded from the scenario when not given); returns their
    paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    written = []
    fig = rms_distribution_figure(scenario, frame)
    written.append(_save(fig, out, "rms_distribution.png"))
    plt.close(fig)

    if joints is None:
        joints = _joints(scenario)
    fig = ratio_figure(campaign, scenario, frame, joints)
    if fig is None:
        return written
    written.append(_save(fig, out, "ratio_vs_dimensions.png"))
    plt.close(fig)

    rdac, idc = _pair(scenario, frame)
    r = ratios(frame, rdac, idc)
    dims = [d.name for d in campaign.dimensions]
    log = {d.name: d.log for d in campaign.dimensions}
    values = frame[frame["controller"] == rdac].set_index("draw")
    ratio = r["rms_ratio"].to_numpy(dtype=float)
    if len(dims) == 2:
        counts = ratio_counts(ratio)
        shown = r.index[np.isfinite(ratio) & (ratio > 0.0)]
        fig, ax = plt.subplots(figsize=(6.0, 5.0), layout="constrained")
        log_ratio = np.log10(r.loc[shown, "rms_ratio"].to_numpy(dtype=float))
        limit = max(float(np.max(np.abs(log_ratio))) if log_ratio.size
                    else 0.0, 1e-3)
        points = ax.scatter(values.loc[shown, dims[0]],
                            values.loc[shown, dims[1]], c=log_ratio,
                            cmap="coolwarm", vmin=-limit, vmax=limit, s=40)
        for tag, marker, colour, text in (
                ("zero", "v", "b", f"only {rdac} finished"),
                ("inf", "^", "r", f"only {idc} finished"),
                ("neither", "x", "k", "neither finished")):
            mask = {"zero": ratio == 0.0, "inf": np.isinf(ratio),
                    "neither": np.isnan(ratio)}[tag]
            if mask.any():
                where = r.index[mask]
                ax.scatter(values.loc[where, dims[0]],
                           values.loc[where, dims[1]], marker=marker,
                           c=colour, s=40, label=f"{text} ({mask.sum()})")
        if counts["zero"] or counts["inf"] or counts["neither"]:
            ax.legend(fontsize="small", loc="best")
        bar = fig.colorbar(points, ax=ax)
        bar.set_label(f"log10 RMS ratio {rdac} / {idc} (blue: {rdac} wins)")
        ax.set_xlabel(dimension_label(dims[0], joints))
        ax.set_ylabel(dimension_label(dims[1], joints))
        if log[dims[0]]:
            _log_axis(ax.xaxis, ax.set_xscale)
        if log[dims[1]]:
            _log_axis(ax.yaxis, ax.set_yscale)
        ax.set_title(f"where {rdac} wins, and by how much")
        written.append(_save(fig, out, "win_map.png"))
        plt.close(fig)
    return written


def write_report(out, campaign, scenario, frame) -> str:
    """Writes summary.md and the plots into ``out``; returns the summary."""
    out = Path(out)
    joints = _joints(scenario)
    text = summary_markdown(campaign, scenario, frame, joints)
    register_files(out, CAMPAIGN_FOLDER, ["summary.md"])
    atomic_text(out / "summary.md", text)
    rdac, idc = _pair(scenario, frame)
    if rdac is not None and idc is not None:
        per_draw = ratios(frame, rdac, idc)
        values = frame[frame["controller"] == rdac].set_index("draw")
        table = values.loc[per_draw.index,
                           [d.name for d in campaign.dimensions]]
        table = table.join(per_draw).reset_index()
        register_files(out, CAMPAIGN_FOLDER, ["ratios.csv"])
        atomic_write(out / "ratios.csv",
                     lambda tmp: table.to_csv(tmp, index=False))
    write_plots(out, campaign, scenario, frame, joints)
    return text
