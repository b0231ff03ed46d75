"""Units where a run's summary and its certificate print a norm over the
joints: the summary and events tables, the Theorem 1 cell, the
certificate's verdict and joint range, on the four-joint arm of
tests/arm4.py and its prismatic variant."""

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from arm4 import arm4_urdf, write_arm4
from markdown_tables import tables
from rsdac_drake.analysis.certificate import (certify_run, joint_range,
                                              joint_units)
from rsdac_drake.analysis.metrics import METRIC_KEYS
from rsdac_drake.control.joints import Joint
from rsdac_drake.sim.closed_loop import make_controller, simulate_closed_loop
from rsdac_drake.sim.robots import load_plant, load_true_plant
from rsdac_drake.sim.trajectories import SinusoidalTrajectory
from rsdac_drake.control.params import RdacParams
from rsdac_drake.study.results import (certificate_cell, events_markdown,
                                       markdown_table)

REVOLUTE = Joint("j1", "revolute")
PRISMATIC = Joint("slide", "prismatic")


def _metrics(joints):
    entry = {key: 0.5 for key in METRIC_KEYS}
    entry.update(diverged=False)
    return {"scenario": "s", "description": "d",
            "joints": [j.as_dict() for j in joints],
            "controllers": {"rdac": {
                "metrics": entry, "diverged": False, "wall_time": 1.0,
                "certificate": {"verdict": "holds", "informative": False,
                                "e_ball": 7.0},
                "events": [{"title": "kick", "peak_error": 0.1,
                            "peak_torque": 3.0}]}}}


@pytest.mark.parametrize("joints, position, effort", [
    ([REVOLUTE, REVOLUTE], "rad", "N m"),
    ([REVOLUTE, PRISMATIC], "mixed: rad, m", "mixed: N m, N"),
    ([PRISMATIC], "m", "N"),
])
def test_the_tables_print_the_joints_units(joints, position, effort):
    metrics = _metrics(joints)
    (table,) = tables(markdown_table(metrics))
    header = table[0]
    assert f"RMS ‖e‖ after settling ({position})" in header
    assert f"max ‖e‖ after settling ({position})" in header
    assert f"peak \\|T\\| ({effort})" in header
    energy = {"N m": "N² m² s", "N": "N² s"}.get(effort,
                                                 effort + ", squared, s")
    assert f"∫‖T‖² dt ({energy})" in header
    theorem = table[2][header.index("Theorem 1")]
    assert theorem == (f"holds, but the bound (7 {position}) is wider than "
                       "the joint range: not informative")
    (events,) = tables(events_markdown(metrics))
    assert f"peak ‖e‖ after ({position})" in events[0]
    assert f"peak \\|T\\| in the window ({effort})" in events[0]


def test_without_joints_the_units_are_revolute():
    metrics = _metrics([])
    del metrics["joints"]
    header = tables(markdown_table(metrics))[0][0]
    assert "RMS ‖e‖ after settling (rad)" in header
    assert "peak \\|T\\| (N m)" in header
    assert certificate_cell({"verdict": "holds", "informative": False,
                             "e_ball": 7.0}).startswith(
        "holds, but the bound (7 rad)")


def _plant(text):
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(text, "urdf")
    plant.Finalize()
    return plant


def test_the_joint_range_of_an_unlimited_slide_is_unbounded():
    # A continuous j1 spans 2π; j2, j4 are limited to ±3 rad, the slide j3
    # to [−0.1, 0.2] m; without its limits the slide has no range.
    limited = _plant(arm4_urdf(prismatic=True, continuous=True))
    assert joint_range(limited) == pytest.approx(
        np.linalg.norm([2 * np.pi, 6.0, 0.3, 6.0]))
    assert joint_units(limited) == ("mixed: rad, m", "mixed: N m, N")
    free = _plant(arm4_urdf(prismatic=True).replace(
        'lower="-0.1" upper="0.2"', ""))
    assert joint_range(free) == np.inf
    revolute = _plant(arm4_urdf(continuous=True))
    assert joint_range(revolute) == pytest.approx(
        np.linalg.norm([2 * np.pi, 6.0, 6.0, 6.0]))
    assert joint_units(revolute) == ("rad", "N m")


def test_the_certificate_of_a_prismatic_arm_speaks_its_units(tmp_path):
    nominal_path, true_path = write_arm4(tmp_path, prismatic=True)
    nominal = load_plant(str(nominal_path))
    true_plant, true_context = load_true_plant(str(true_path))
    params = RdacParams()
    trajectory = SinusoidalTrajectory([0.0, 0.3, 0.05, -0.3],
                                      np.full(4, 0.05), np.full(4, 0.5))
    log = simulate_closed_loop(str(true_path),
                               make_controller("rdac", nominal, params),
                               trajectory, duration=0.3)
    fitted = certify_run(log, true_plant, nominal, params,
                         true_context=true_context)
    # Bounds 1e4 times the fitted ones hold and make the ball wide.
    wide = certify_run(log, true_plant, nominal, params,
                       true_context=true_context,
                       bounds=(1e4 * fitted.a, 1e4 * fitted.b))
    assert wide.verdict == "holds"
    assert (wide.position_unit, wide.effort_unit) == ("mixed: rad, m",
                                                      "mixed: N m, N")
    unit = "mixed: rad, m"
    assert wide.verdict_text.startswith(
        f"holds (ultimate ‖e‖ bound {wide.e_ball:.3g} {unit}, joint range "
        f"{wide.joint_range:.3g} {unit})" if wide.informative else
        f"holds, but the bound ({wide.e_ball:.3g} {unit}) is wider than the "
        f"joint range ({wide.joint_range:.3g} {unit}): not informative")
    assert " rad)" not in wide.verdict_text
