"""The report of a campaign: ``summary.md`` and the plots (docs/campaigns.md).

From the table of :mod:`rsdac_drake.campaign` (one row per (draw,
controller)):

- per controller, the 5 / 50 / 95 % quantiles of each metric over the runs
  that finished without diverging;
- the per-draw ratio RDAC / IDC of the RMS error and of ∫‖T‖² dt (over the
  draws where both finished), its quantiles and how often RDAC wins (the
  ratios themselves in ``ratios.csv``);
- per controller, the runs that diverged, raised or hit the wall-time limit,
  and the rate at which Theorem 1's certificate holds;
- ``rms_distribution.png``: the empirical CDF of the RMS error per
  controller; ``ratio_vs_dimensions.png``: the RMS ratio against each varied
  dimension; ``win_map.png`` (two varied dimensions): where RDAC wins and by
  how much.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .folders import (CAMPAIGN_FOLDER, atomic_text, atomic_write,
                      register_files)
from .results import markdown_cell, markdown_rows

QUANTILES = (0.05, 0.5, 0.95)
SUMMARY_METRICS = (
    ("rms_error", "RMS ‖e‖ after settling (rad)"),
    ("max_error", "max ‖e‖ after settling (rad)"),
    ("settling_time", "time into the ball (s)"),
    ("peak_torque", "peak |T| (N m)"),
    ("torque_energy", "∫‖T‖² dt"),
    ("torque_total_variation_rate", "TV(T) per s"),
    ("wall_time", "wall (s)"),
)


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
    """A valid Markdown table (:func:`rsdac_drake.results.markdown_rows`)."""
    return markdown_rows([_text(h) for h in header],
                         [[_text(v) for v in row] for row in rows])


def _pair(scenario, frame):
    """The labels of the first RDAC and the first IDC controller."""
    kinds = {c.label: c.kind for c in scenario.controllers}
    present = list(dict.fromkeys(frame["controller"]))
    rdac = next((l for l in present if kinds.get(l) == "rdac"), None)
    idc = next((l for l in present if kinds.get(l) == "idc"), None)
    return rdac, idc


def ratios(frame, rdac: str, idc: str):
    """Per draw: RMS error and ∫‖T‖² of ``rdac`` over those of ``idc``
    (DataFrame indexed by draw; draws where either did not finish are
    left out)."""
    ok = frame[frame["status"] == "ok"]
    a = ok[ok["controller"] == rdac].set_index("draw")
    b = ok[ok["controller"] == idc].set_index("draw")
    common = a.index.intersection(b.index)
    out = a.loc[common, []].copy()
    out["rms_ratio"] = (a.loc[common, "rms_error"]
                        / b.loc[common, "rms_error"])
    out["energy_ratio"] = (a.loc[common, "torque_energy"]
                           / b.loc[common, "torque_energy"])
    return out


def summary_markdown(campaign, scenario, frame) -> str:
    """The text of summary.md."""
    order = list(dict.fromkeys(frame["controller"]))
    lines = [f"# Campaign: {campaign.description or 'campaign'}", "",
             f"Base scenario: {md_cell(campaign.scenario)}; {campaign.draws}"
             f" draws, sampler {campaign.sampler}, seed {campaign.seed}; "
             f"{scenario.duration:g} s per run; {len(frame)} runs in the "
             "table.", "", "## Dimensions", ""]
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
        verdicts = runs["certificate_verdict"]
        verdicts = verdicts[verdicts != ""]
        held = int((verdicts == "holds").sum())
        other = int((verdicts == "not applicable").sum())
        rows.append([label, len(runs), int((runs["status"] == "ok").sum()),
                     int((runs["status"] == "diverged").sum()),
                     int((runs["status"] == "timeout").sum()),
                     int((runs["status"] == "error").sum()),
                     (f"{held} / {len(verdicts)} ({held / len(verdicts):.0%})"
                      + (f", {other} not applicable" if other else ""))
                     if len(verdicts) else "n/a"])
    lines.append(md_table(["controller", "runs", "finished", "diverged",
                           "wall-time limit", "raised",
                           "Theorem 1 holds"], rows))
    lines += ["", "## Quantiles (5 / 50 / 95 %) over finished runs", ""]
    header = ["controller"] + [title for _, title in SUMMARY_METRICS]
    rows = []
    for label in order:
        ok = frame[(frame["controller"] == label) & (frame["status"] == "ok")]
        row = [label]
        for key, _ in SUMMARY_METRICS:
            values = ok[key].dropna().to_numpy(dtype=float)
            row.append(" / ".join(f"{q:.3g}" for q in np.quantile(
                values, QUANTILES)) if values.size else "n/a")
        rows.append(row)
    lines.append(md_table(header, rows))
    rdac, idc = _pair(scenario, frame)
    lines += ["", "## RDAC / IDC per draw", ""]
    if rdac is None or idc is None:
        lines.append("No ratio: the campaign runs no pair of an `rdac` and "
                     "an `idc` controller.")
    else:
        r = ratios(frame, rdac, idc)
        rows = []
        for key, title in (("rms_ratio", "RMS ‖e‖"),
                           ("energy_ratio", "∫‖T‖² dt")):
            values = r[key].to_numpy(dtype=float)
            values = values[np.isfinite(values)]
            rows.append([f"{title} of {rdac} / {idc}", values.size] + (
                [f"{q:.3g}" for q in np.quantile(values, QUANTILES)]
                + [f"{np.mean(values < 1.0):.1%}"] if values.size
                else ["n/a"] * 4))
        lines.append(md_table(["ratio", "draws", "5 %", "50 %", "95 %",
                               "draws with ratio < 1"], rows))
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


def write_plots(out: Path, campaign, scenario, frame) -> list[Path]:
    """The campaign's PNGs in ``out``; returns their paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    written = []
    order = list(dict.fromkeys(frame["controller"]))
    from .plots import kind_colour
    kinds = {c.label: c.kind for c in scenario.controllers}
    seen = {}
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label in order:
        kind = kinds.get(label, label)
        seen[kind] = seen.get(kind, -1) + 1  # same kind: another dash
        values = np.sort(frame[(frame["controller"] == label)
                               & (frame["status"] == "ok")]["rms_error"]
                         .dropna().to_numpy(dtype=float))
        if values.size:
            ax.step(values, np.arange(1, values.size + 1) / values.size,
                    where="post", label=f"{label} ({values.size} runs)",
                    color=kind_colour(kind),
                    linestyle=("-", "--", "-.", ":")[seen[kind] % 4])
    ax.set_xscale("log")
    ax.set_xlabel("RMS ‖e‖ after settling (rad)")
    ax.set_ylabel("fraction of draws")
    ax.set_title("RMS tracking error over the campaign's draws")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    written.append(_save(fig, out, "rms_distribution.png"))
    plt.close(fig)

    rdac, idc = _pair(scenario, frame)
    if rdac is None or idc is None:
        return written
    r = ratios(frame, rdac, idc)
    values = frame[frame["controller"] == rdac].set_index("draw")
    dims = [d.name for d in campaign.dimensions]
    if not len(r):
        return written
    cols = min(3, len(dims))
    rows = int(np.ceil(len(dims) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows),
                             squeeze=False)
    log = {d.name: d.log for d in campaign.dimensions}
    for ax, name in zip(axes.flat, dims):
        ax.scatter(values.loc[r.index, name], r["rms_ratio"], s=10,
                   alpha=0.7)
        if log[name]:
            _log_axis(ax.xaxis, ax.set_xscale)
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_xlabel(name, fontsize=8)
        ax.set_ylabel(f"RMS ratio {rdac} / {idc}", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    for ax in list(axes.flat)[len(dims):]:
        ax.set_visible(False)
    fig.suptitle(f"per-draw RMS ‖e‖ ratio (< 1: {rdac} tracks better)")
    fig.tight_layout()
    written.append(_save(fig, out, "ratio_vs_dimensions.png"))
    plt.close(fig)

    if len(dims) == 2:
        fig, ax = plt.subplots(figsize=(6.0, 4.8))
        log_ratio = np.log10(r["rms_ratio"].to_numpy(dtype=float))
        limit = max(float(np.nanmax(np.abs(log_ratio))), 1e-3)
        points = ax.scatter(values.loc[r.index, dims[0]],
                            values.loc[r.index, dims[1]], c=log_ratio,
                            cmap="coolwarm", vmin=-limit, vmax=limit, s=40)
        bar = fig.colorbar(points, ax=ax)
        bar.set_label(f"log10 RMS ratio {rdac} / {idc} (blue: {rdac} wins)")
        ax.set_xlabel(dims[0])
        ax.set_ylabel(dims[1])
        if log[dims[0]]:
            _log_axis(ax.xaxis, ax.set_xscale)
        if log[dims[1]]:
            _log_axis(ax.yaxis, ax.set_yscale)
        ax.set_title(f"where {rdac} wins, and by how much")
        fig.tight_layout()
        written.append(_save(fig, out, "win_map.png"))
        plt.close(fig)
    return written


def write_report(out, campaign, scenario, frame) -> str:
    """Writes summary.md and the plots into ``out``; returns the summary."""
    out = Path(out)
    text = summary_markdown(campaign, scenario, frame)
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
    write_plots(out, campaign, scenario, frame)
    return text
