"""The scenario figures: one colour per controller kind in every figure and
scenario, legends outside the axes, the adaptive-gain figure without the
robust-term-off run, per-joint tracking errors."""

from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest

from rsdac_drake import plots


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
