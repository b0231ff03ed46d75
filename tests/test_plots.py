"""The scenario figures: one colour per controller kind in every figure and
scenario, legends outside the axes, the adaptive-gain figure without the
robust-term-off run, per-joint tracking errors."""

from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest

from rsdac_drake.study import plots


def _log(name, n=3, scale=1.0, robust=True, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.0, 201)
    q_d = np.sin(t)[:, None] * np.ones(n)
    e = scale * 0.01 * np.sin(3 * t + rng.uniform(size=n)[:, None]).T
    state = np.column_stack([np.linspace(0, scale, 201)] * 6)
    return SimpleNamespace(
        name=name, t=t, q=q_d + e, q_d=q_d, e=e,
        tau=np.cos(t)[:, None] * np.arange(1, n + 1),
        diagnostics={"adaptive_state": state,
                     "robust_torque": (1.0 if robust else 0.0) * e,
                     "bound_estimates": state[:, :2]})


@pytest.fixture
def figures(monkeypatch):
    """Keeps every figure the plot functions save (they close them)."""
    saved = {}
    original = plots._save

    def keep(fig, path):
        fig.canvas.draw()  # lays the figure out, as savefig will
        renderer = fig.canvas.get_renderer()
        fig.boxes = {
            "legends": [legend.get_window_extent(renderer)
                        for legend in fig.legends],
            "axes": [ax.get_window_extent(renderer) for ax in fig.axes
                     if ax.get_visible()]}
        saved[path.name if hasattr(path, "name") else str(path)] = fig
        return original(fig, path)
    monkeypatch.setattr(plots, "_save", keep)
    return saved


def test_one_colour_per_kind_whatever_the_scenario():
    a = plots.run_styles([_log("idc"), _log("rdac"), _log("pd_gravity")])
    b = plots.run_styles([_log("rdac"), _log("sliding_mode"), _log("idc")])
    assert a["rdac"]["color"] == b["rdac"]["color"] == \
        plots.KIND_COLOURS["rdac"]
    assert a["idc"]["color"] == b["idc"]["color"] == plots.KIND_COLOURS["idc"]
    assert len(set(plots.KIND_COLOURS.values())) == len(plots.KIND_COLOURS)
    # Named runs take their kind's colour; a second run of a kind another
    # line style.
    c = plots.run_styles([_log("fast"), _log("slow")],
                         {"fast": "rdac", "slow": "rdac"})
    assert c["fast"]["color"] == c["slow"]["color"] == \
        plots.KIND_COLOURS["rdac"]
    assert c["fast"]["linestyle"] != c["slow"]["linestyle"]
    # A kind the table does not know still gets the same colour each time.
    assert plots.kind_colour("slotine_li") == plots.kind_colour("slotine_li")


def _overlaps(a, b):
    return not (a.x1 <= b.x0 or b.x1 <= a.x0 or a.y1 <= b.y0 or b.y1 <= a.y0)


def test_every_figure_keeps_its_legend_off_the_curves(tmp_path, figures):
    logs = [_log("rdac"), _log("rdac_nominal", robust=False, scale=20),
            _log("idc", scale=10)]
    kinds = {log.name: log.name for log in logs}
    certificates = {"rdac": SimpleNamespace(t=logs[0].t,
                                            uncertainty_norm=logs[0].t)}
    plots.plot_tracking(logs, tmp_path / "tracking.png", kinds)
    plots.plot_tracking_errors(logs, tmp_path / "tracking_error.png", kinds)
    plots.plot_error_norms(logs, tmp_path / "error_norm.png", {"rdac": 0.02},
                           kinds=kinds)
    plots.plot_torques(logs, tmp_path / "torques.png", [5, 5, np.inf], kinds)
    plots.plot_adaptive_gains(logs, tmp_path / "adaptive_gains.png", kinds)
    plots.plot_bound_estimates(logs, certificates,
                               tmp_path / "bound_estimates.png", kinds)
    assert len(figures) == 6
    for name, fig in figures.items():
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"
        (box,) = fig.boxes["legends"]
        for ax in fig.axes:
            assert ax.get_legend() is None, name
        for ax_box in fig.boxes["axes"]:
            assert not _overlaps(box, ax_box), name
        for ax in fig.axes:
            for line in ax.get_lines():
                label = line.get_label().split(":")[0]
                if label in plots.KIND_COLOURS:
                    assert matplotlib.colors.same_color(
                        line.get_color(), plots.KIND_COLOURS[label]), name


def test_adaptive_gains_leave_out_the_robust_term_off_run(tmp_path, figures):
    logs = [_log("rdac"), _log("rdac_nominal", robust=False, scale=200)]
    plots.plot_adaptive_gains(logs, tmp_path / "g.png",
                              {"rdac": "rdac", "rdac_nominal": "rdac_nominal"})
    fig = figures["g.png"]
    labels = {line.get_label() for ax in fig.axes for line in ax.get_lines()}
    assert labels == {"rdac"}
    # b̂ = â here: one column, and the title says so; every axis has a unit.
    assert len([ax for ax in fig.axes if ax.get_visible()]) == 3
    assert "b̂ = â" in fig._suptitle.get_text()
    assert "rdac_nominal" in fig._suptitle.get_text()
    for ax in fig.axes:
        assert "N m" in ax.get_ylabel()
    # Different b̂: two columns.
    other = _log("rdac")
    other.diagnostics["adaptive_state"][:, 3:] *= 0.5
    plots.plot_adaptive_gains([other], tmp_path / "h.png")
    fig = figures["h.png"]
    assert len([ax for ax in fig.axes if ax.get_visible()]) == 6
    # Only robust-term-off runs: no figure.
    assert plots.plot_adaptive_gains([logs[1]], tmp_path / "i.png",
                                     {"rdac_nominal": "rdac_nominal"}) is None


def test_tracking_errors_show_each_joint_where_the_runs_differ(tmp_path,
                                                               figures):
    logs = [_log("rdac", n=7), _log("idc", n=7, scale=10)]
    plots.plot_tracking_errors(logs, tmp_path / "e.png")
    fig = figures["e.png"]
    assert len(fig.axes) == 7
    for i, ax in enumerate(fig.axes):
        lines = {line.get_label(): line for line in ax.get_lines()}
        np.testing.assert_array_equal(lines["idc"].get_ydata(),
                                      logs[1].e[:, i])
        low, high = ax.get_ylim()  # the larger error fills the panel
        assert high >= np.abs(logs[1].e[20:, i]).max() and high < 0.2


def test_a_diverged_run_does_not_flatten_the_others(tmp_path, figures):
    good, bad = _log("rdac"), _log("fast", scale=1.0)
    bad.diverged = True
    bad.e[-20:] *= 1e4
    bad.q = bad.q_d + bad.e
    bad.tau[-20:] *= 1e5
    bad.diagnostics["adaptive_state"][-20:] *= 1e3
    kinds = {"rdac": "rdac", "fast": "rdac"}
    plots.plot_tracking_errors([good, bad], tmp_path / "e.png", kinds)
    plots.plot_torques([good, bad], tmp_path / "t.png", None, kinds)
    plots.plot_adaptive_gains([good, bad], tmp_path / "g.png", kinds)
    for name in ("e.png", "t.png", "g.png"):
        fig = figures[name]
        labels = {line.get_label() for ax in fig.axes
                  for line in ax.get_lines()}
        assert "fast (diverged, stopped)" in labels, name
        for ax in fig.axes:
            if ax.get_visible():
                low, high = ax.get_ylim()
                assert high - low < 50.0, (name, ax.get_ylabel())


def test_an_effort_limit_far_above_the_torques_does_not_flatten_them(
        tmp_path, figures):
    log = _log("rdac")
    near = 1.5 * float(np.abs(log.tau[:, 0]).max())
    far = 100.0 * float(np.abs(log.tau).max())
    n = log.tau.shape[1]
    plots.plot_torques([log], tmp_path / "torques.png",
                       [near] + [far] * (n - 1), {"rdac": "rdac"})
    axes = figures["torques.png"].axes
    # Near: the ± lines are drawn and the panel shows them.
    levels = sorted(line.get_ydata()[0] for line in axes[0].get_lines()
                    if line.get_label() == "effort limit")
    assert levels == [-near, near]
    assert axes[0].get_ylim()[1] >= near
    # Far: no line, the panel stays on the data, a note gives the value.
    for i, ax in enumerate(axes[1:n], start=1):
        assert not [line for line in ax.get_lines()
                    if line.get_label() == "effort limit"]
        assert ax.get_ylim()[1] < 2.0 * float(np.abs(log.tau[:, i]).max()) + 1e-9
        assert any(f"±{far:.4g} N m" in text.get_text() for text in ax.texts)


# ---- readable with many controllers, failed runs and any joint type -------------
SEVEN = {"rdac": "rdac", "rdac_1khz": "rdac", "rdac_1khz_paper": "rdac",
         "rdac_nominal": "rdac_nominal", "idc": "idc",
         "pd_gravity": "pd_gravity", "sliding_mode_effort": "sliding_mode"}


def _inside(box, fig):
    return (box.x0 >= -0.5 and box.y0 >= -0.5
            and box.x1 <= fig.bbox.x1 + 0.5 and box.y1 <= fig.bbox.y1 + 0.5)


@pytest.mark.parametrize("count", [1, 3, 7])
def test_legends_fit_the_figure_with_up_to_seven_controllers(
        tmp_path, figures, count):
    logs = [_log(name, seed=k) for k, name in enumerate(list(SEVEN)[:count])]
    for log in logs[1::3]:
        log.diverged = True  # the longest labels: "... (diverged, stopped)"
    kinds = {log.name: SEVEN[log.name] for log in logs}
    plots.plot_tracking(logs, tmp_path / "tracking.png", kinds)
    plots.plot_tracking_errors(logs, tmp_path / "tracking_error.png", kinds)
    plots.plot_torques(logs, tmp_path / "torques.png", None, kinds)
    plots.plot_error_norms(logs, tmp_path / "error_norm.png", kinds=kinds)
    for name, fig in figures.items():
        (box,) = fig.boxes["legends"]
        assert _inside(box, fig), (name, box, fig.bbox)
        entries = fig.legends[0].get_texts()
        assert len(entries) == count + (name == "tracking.png"), name
        for ax_box in fig.boxes["axes"]:
            assert not _overlaps(box, ax_box), name


def test_bound_estimates_dash_the_second_of_a_kind_and_clip_a_blow_up(
        tmp_path, figures):
    logs = [_log("rdac"), _log("rdac_1khz", seed=1),
            _log("rdac_1khz_paper", seed=2)]
    bad = logs[2]
    bad.diverged = True
    bad.diagnostics["bound_estimates"] = bad.diagnostics[
        "bound_estimates"].copy()
    bad.diagnostics["bound_estimates"][-5:] = 6800.0
    certificates = {log.name: SimpleNamespace(
        t=log.t, uncertainty_norm=0.5 * log.t) for log in logs[:2]}
    plots.plot_bound_estimates(logs, certificates, tmp_path / "b.png",
                               {log.name: "rdac" for log in logs})
    ax = figures["b.png"].axes[0]
    lines = {line.get_gid(): line for line in ax.get_lines()}
    assert [lines[f"adapted:{log.name}"].get_linestyle() for log in logs] \
        == ["-", "--", "-."]
    assert lines["actual:rdac_1khz"].get_linestyle() == "--"
    for line in lines.values():
        assert matplotlib.colors.same_color(line.get_color(),
                                            plots.KIND_COLOURS["rdac"])
    # The healthy runs set the axis (adapted φ̂ ≤ 2 here); the spike is
    # clipped and noted.
    assert ax.get_ylim()[1] < 10.0
    assert any("rdac_1khz_paper (diverged)" in t.get_text()
               for t in ax.texts)
    assert lines["adapted:rdac_1khz_paper"].get_label().startswith(
        "rdac_1khz_paper (diverged, stopped)")
    # A run without a certificate (events) still gets its adapted bound.
    assert "actual not computed for rdac_1khz_paper" in ax.get_title()
    assert plots.plot_bound_estimates(logs[:1], {}, tmp_path / "c.png",
                                      {"rdac": "rdac"}) is not None


def test_error_norm_axis_starts_from_the_data_after_e0(tmp_path, figures):
    log = _log("rdac")
    log.e[0] = 0.0  # e(0) = 0: drawn at 1e-12
    plots.plot_error_norms([log], tmp_path / "n.png")
    low, high = figures["n.png"].axes[0].get_ylim()
    norm = np.linalg.norm(log.e, axis=1)
    assert low == pytest.approx(norm[1:][norm[1:] > 0].min() / 1.5)
    assert high == pytest.approx(norm.max() * 1.5)


def test_tracking_error_notes_a_clipped_initial_transient(tmp_path, figures):
    log = _log("rdac", n=2)
    log.e[:5, 1] = 0.2  # far above the rest of the run (≤ 0.01)
    plots.plot_tracking_errors([log], tmp_path / "e.png")
    axes = figures["e.png"].axes
    notes = [t.get_text() for t in axes[1].texts if t.get_gid() == "transient"]
    assert notes == ["initial transient off the axes: |e_2| up to 0.2 rad "
                     "before t = 0.2 s"]
    assert not [t for t in axes[0].texts if t.get_gid() == "transient"]


def _certificate(verdict, where):
    t = np.linspace(0.0, 1.0, 101)
    V = 2.0 * np.exp(-t)
    return SimpleNamespace(
        t=t, V=V, V_envelope=np.exp(-t), V_envelope_paper=1.2 * np.exp(-t),
        V_r=0.01, e_s_norm=V, e_s_envelope=np.exp(-t), e_s_ball=0.1,
        e_norm=V, e_envelope=np.exp(-t), e_ball=0.1, informative=True,
        uncertainty_norm=t, bound=2 * t, hypothesis_end=None,
        verdict=verdict, where=where, cause="sampled controller",
        verdict_text=f"{verdict} from t = 0 s (sampled controller)",
        gamma0=1.0, gamma=1.0, paper=SimpleNamespace(gamma0=0.5),
        max_ratio=2.0)


def test_a_not_applicable_certificate_draws_no_envelope(tmp_path, figures):
    plots.plot_certificate(_certificate("not applicable", 0.0),
                           tmp_path / "certificate_a.png")
    fig = figures["certificate_a.png"]
    for ax in fig.axes[:3]:
        labels = [line.get_label() for line in ax.get_lines()]
        assert not [l for l in labels if "envelope" in l or "sqrt" in l], \
            labels
        assert any(t.get_gid() == "not-applicable" and "Theorem 1 does not "
                   "apply (sampled controller)" in t.get_text()
                   for t in ax.texts)
    assert "max V/V_env" not in fig._suptitle.get_text()
    # Not applicable from t = 0.5: the envelope up to there only.
    plots.plot_certificate(_certificate("not applicable", 0.5),
                           tmp_path / "certificate_b.png")
    ax = figures["certificate_b.png"].axes[0]
    envelope = [line for line in ax.get_lines()
                if line.get_label().startswith("envelope")][0]
    assert envelope.get_xdata().max() < 0.5
    plots.plot_certificate(_certificate("holds", None),
                           tmp_path / "certificate_c.png")
    ax = figures["certificate_c.png"].axes[0]
    assert not [t for t in ax.texts if t.get_gid() == "not-applicable"]
