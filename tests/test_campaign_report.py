"""campaign_report on a campaign table built by hand: every number of
summary.md, the CDF's data and the ratio plot's points, against values
computed by hand below (runs that diverged, faulted, raised, hit the
time limit or never entered the ball count, at +∞)."""

import numpy as np
import pytest

from rsdac_drake.study import campaign as cp
from rsdac_drake.study.campaign_report import (dimension_label, ratio_figure,
                                         ratios, rms_distribution_figure,
                                         summary_markdown)
from rsdac_drake.study.scenarios import ControllerConfig, Scenario

from markdown_tables import check_table, tables

INF = float("inf")
NAN = float("nan")
MU = [5.0, 8.0, 11.0, 14.0, 17.0, 20.0]  # gains.mu of draws 0..5


def _row(draw, controller, status, rms, settling, energy, wall,
         verdict=""):
    # A run that did not finish gets bogus finite metrics: they must not
    # count as values.
    return {"draw": draw, "gains.mu": MU[draw], "controller": controller,
            "status": status, "reason": "" if status == "ok" else "why",
            "diverged": status == "diverged", "rms_error": rms,
            "max_error": 2.0 * rms, "settling_time": settling,
            "peak_torque": 1000.0 * rms, "torque_energy": energy,
            "torque_total_variation_rate": 10.0 * energy,
            "wall_time": wall, "certificate_verdict": verdict}


ROWS = (
    # rdac: four finished (draw 3 never enters the ball), one diverged, one
    # stopped by the time limit.
    [_row(0, "rdac", "ok", 0.01, 0.5, 10.0, 1.0, "holds"),
     _row(1, "rdac", "ok", 0.02, 0.7, 20.0, 2.0, "holds"),
     _row(2, "rdac", "ok", 0.04, 1.1, 40.0, 3.0, "holds"),
     _row(3, "rdac", "ok", 0.03, NAN, 30.0, 4.0, "fails"),
     _row(4, "rdac", "diverged", 2.5, 0.1, 1.0, 5.0),
     _row(5, "rdac", "timeout", 0.001, 0.1, 1.0, 6.0)]
    # idc: two finished, three diverged, one faulted.
    + [_row(0, "idc", "ok", 0.02, 0.9, 40.0, 1.0),
       _row(1, "idc", "diverged", 3.0, 0.1, 1.0, 1.0),
       _row(2, "idc", "diverged", 3.0, 0.1, 1.0, 1.0),
       _row(3, "idc", "faulted", 0.001, 0.1, 1.0, 1.0),
       _row(4, "idc", "diverged", 3.0, NAN, NAN, 1.0),
       _row(5, "idc", "ok", 0.01, 0.4, 4.0, 1.0)]
    # pd_gravity: nothing finished; draw 5 raised (no wall time).
    + [_row(d, "pd_gravity", "diverged", 0.001, 0.1, 1.0, 2.0)
       for d in range(5)]
    + [_row(5, "pd_gravity", "error", NAN, NAN, NAN, NAN)])


@pytest.fixture
def hand():
    campaign = cp.Campaign(
        description="by hand", scenario="two_link", draws=6,
        dimensions=[cp.Dimension(name="gains.mu", range=[5.0, 20.0])],
        controllers=["rdac", "idc", "pd_gravity"])
    scenario = Scenario(controllers=[ControllerConfig(kind=k) for k in
                                     ("rdac", "idc", "pd_gravity")],
                        duration=1.0)
    frame = cp.make_table(campaign, ROWS, ["rdac", "idc", "pd_gravity"])
    return campaign, scenario, frame


def _body(table):
    return {row[0]: row[1:] for row in table[2:]}


def test_summary_counts_every_run(hand):
    campaign, scenario, frame = hand
    text = summary_markdown(campaign, scenario, frame)
    assert ("18 runs in the table (6 finished, 9 diverged, 1 faulted, "
            "1 time limit, 1 raised)") in text
    found = tables(text)
    assert len(found) == 4
    for table in found:
        check_table(table)
    dims, outcomes, quantile, ratio = found
    assert _body(dims) == {"gains.mu": ["[5, 20]", "5", "20"]}
    assert outcomes[0] == ["controller", "runs", "finished", "diverged",
                           "time limit", "raised", "faulted",
                           "Theorem 1 holds"]
    assert _body(outcomes) == {
        "rdac": ["6", "4", "1", "1", "0", "0", "3 / 4 (75%)"],
        "idc": ["6", "2", "3", "0", "0", "1", "n/a"],
        "pd_gravity": ["6", "0", "5", "0", "1", "0", "n/a"]}
    # Quantiles by hand: numpy's linear rule at h = (n - 1) q = 0.25, 2.5,
    # 4.75 for n = 6 runs, a run that did not finish (or never entered the
    # ball) at +inf. rdac RMS sorted: .01 .02 .03 .04 inf inf -> .0125,
    # .035, inf; settling: .5 .7 1.1 inf inf inf -> .55, never, never.
    assert quantile[0][:2] == ["controller", "runs"]
    assert _body(quantile) == {
        "rdac": ["4 finished, 1 diverged, 0 faulted, 1 time limit",
                 "0.0125 / 0.035 / ∞", "0.025 / 0.07 / ∞",
                 "0.55 / never / never", "12.5 / 35 / ∞",
                 "12.5 / 35 / ∞", "125 / 350 / ∞", "1.25 / 3.5 / 5.75"],
        # idc RMS: .01 .02 inf x4 -> .0125, inf, inf; energy 4 40 inf x4
        # -> 4 + .25 * 36 = 13; settling .4 .9 inf x4 -> .525.
        "idc": ["2 finished, 3 diverged, 1 faulted",
                "0.0125 / ∞ / ∞", "0.025 / ∞ / ∞", "0.525 / never / never",
                "12.5 / ∞ / ∞", "13 / ∞ / ∞", "130 / ∞ / ∞", "1 / 1 / 1"],
        # Nothing finished: every quantile is inf, "never" for the ball; the
        # wall time as measured (2 x5, the raised run's missing one inf).
        "pd_gravity": ["0 finished, 5 diverged, 0 faulted, 1 raised"]
        + ["∞ / ∞ / ∞"] * 2 + ["never / never / never"]
        + ["∞ / ∞ / ∞"] * 3 + ["2 / 2 / ∞"]}
    assert "n/a" not in "".join(map(str, quantile))
    # Per-draw RMS ratios: .5 (draw 0), 0 (draws 1, 2, 3: idc failed), NaN
    # (draw 4: both), inf (draw 5: rdac timed out). Defined, sorted: 0 0 0
    # .5 inf; h = 0.2, 2, 3.8 -> 0, 0, inf; 4 of 5 below 1. Energy: .25,
    # 0, 0, 0, NaN, inf: the same pattern.
    assert _body(ratio) == {
        "RMS ‖e‖ of rdac / idc": ["6", "1", "3", "1", "1", "0", "0", "∞",
                                  "4 / 5 (80.0%)"],
        "∫‖T‖² dt of rdac / idc": ["6", "1", "3", "1", "1", "0", "0", "∞",
                                   "4 / 5 (80.0%)"]}
    per_draw = ratios(frame, "rdac", "idc")
    assert per_draw["rms_ratio"].tolist()[:4] == [0.5, 0.0, 0.0, 0.0]
    assert np.isnan(per_draw.loc[4, "rms_ratio"])
    assert per_draw.loc[5, "rms_ratio"] == INF
    assert per_draw.loc[0, "energy_ratio"] == 0.25
    assert per_draw.loc[3, "idc_status"] == "faulted"


def test_cdf_counts_the_runs_that_did_not_finish(hand):
    import matplotlib.pyplot as plt
    _, scenario, frame = hand
    fig = rms_distribution_figure(scenario, frame)
    try:
        ax = fig.axes[0]
        lines = {line.get_gid(): line for line in ax.get_lines()}
        high = ax.get_xlim()[1]
        # idc: 2 of 6 finished: the step reaches 2/6 and runs to the right
        # edge; the 4 others are the step to 1 off the edge, marked there.
        step = lines["cdf:idc"]
        assert np.allclose(step.get_xdata(), [0.01, 0.02, high])
        assert np.allclose(step.get_ydata(), [1 / 6, 2 / 6, 2 / 6])
        assert np.allclose(lines["cdf-inf:idc"].get_ydata(), [2 / 6])
        assert np.allclose(lines["cdf:rdac"].get_ydata(),
                           [1 / 6, 2 / 6, 3 / 6, 4 / 6, 4 / 6])
        assert np.allclose(lines["cdf:pd_gravity"].get_ydata(), [0.0, 0.0])
        assert np.allclose(lines["cdf-inf:pd_gravity"].get_ydata(), [0.0])
        # The line styles: one kind each, solid.
        assert step.get_linestyle() == "-"
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        assert labels[1] == ("idc: 2 finished, 3 diverged, 1 faulted; "
                             "4 at +∞ (▸ right edge)")
        assert labels[2].startswith("pd_gravity: 0 finished, 5 diverged")
        fig.canvas.draw()
        box = fig.legends[0].get_window_extent()
        assert box.x0 >= 0 and box.y0 >= 0
        assert box.x1 <= fig.bbox.x1 and box.y1 <= fig.bbox.y1
    finally:
        plt.close(fig)


def test_ratio_plot_draws_zero_and_infinite_ratios_on_the_edges(hand):
    import matplotlib.pyplot as plt
    campaign, scenario, frame = hand
    fig = ratio_figure(campaign, scenario, frame)
    try:
        ax = fig.axes[0]
        lines = {line.get_gid(): line for line in ax.get_lines()}
        assert np.allclose(lines["ratio:zero"].get_xdata(), MU[1:4])
        assert np.allclose(lines["ratio:inf"].get_xdata(), [MU[5]])
        finite = [c for c in ax.collections if c.get_gid() == "ratio:finite"]
        assert np.allclose(finite[0].get_offsets(), [[MU[0], 0.5]])
        title = fig._suptitle.get_text()
        assert "6 draws: 1 both finished, 3 only rdac finished" in title
        assert "1 only idc finished" in title and "1 neither" in title
        assert ax.get_xlabel() == "gain μ (1/s)\ngains.mu"
        fig.canvas.draw()
        top = fig._suptitle.get_window_extent()
        for panel in fig.axes:
            assert panel.get_window_extent().y1 <= top.y0 + 1.0
    finally:
        plt.close(fig)


def test_dimension_labels_name_the_unit():
    assert dimension_label("robot.mismatch.mass_scale[l2]") == \
        "mass scale, l2 (× nominal)\nrobot.mismatch.mass_scale[l2]"
    assert dimension_label("initial_error[1]") == \
        "initial error, joint 2 (rad)\ninitial_error[1]"
    assert dimension_label("uncertainty.friction.viscous[0]").startswith(
        "viscous friction, joint 1 (N m s/rad)")
    assert dimension_label("something.new") == "something.new"


def test_dimension_labels_take_the_joints_name_and_unit():
    from rsdac_drake.control.joints import Joint
    joints = [Joint("shoulder"), Joint("quill", "prismatic")]
    assert dimension_label("initial_error[1]", joints) == \
        "initial error, joint 2 (quill) (m)\ninitial_error[1]"
    assert dimension_label("uncertainty.friction.viscous[1]", joints) == (
        "viscous friction, joint 2 (quill) (N s/m)\n"
        "uncertainty.friction.viscous[1]")
    assert dimension_label("uncertainty.friction.coulomb[0]", joints) == (
        "Coulomb friction, joint 1 (shoulder) (N m)\n"
        "uncertainty.friction.coulomb[0]")


def test_summary_units_follow_the_joints(hand):
    from rsdac_drake.control.joints import Joint
    campaign, scenario, frame = hand
    quill = [Joint("quill", "prismatic"), Joint("z", "prismatic")]
    header = tables(summary_markdown(campaign, scenario, frame, quill))[2][0]
    assert header[2:7] == ["RMS ‖e‖ after settling (m)",
                           "max ‖e‖ after settling (m)",
                           "time into the ball (s)", "peak \\|T\\| (N)",
                           "∫‖T‖² dt (N² s)"]
    mixed = [Joint("shoulder"), Joint("quill", "prismatic")]
    header = tables(summary_markdown(campaign, scenario, frame, mixed))[2][0]
    assert header[2] == "RMS ‖e‖ after settling (mixed: rad, m)"
    assert header[5] == "peak \\|T\\| (mixed: N m, N)"
