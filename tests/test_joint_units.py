"""Joint names and units from the plant: a small robot written here, with a
revolute shoulder and a prismatic quill, gets rad / N m on the one and
m / N on the other in every per-joint label, a neutral unit on ‖e‖, and its
joint names in the panels and in metrics.json."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from rsdac_drake.study import plots
from rsdac_drake.control.joints import Joint, common_unit, joints_of
from rsdac_drake.sim.robots import load_plant

URDF = """<?xml version="1.0"?>
<robot name="quill_arm">
  <link name="base"/>
  <joint name="weld" type="fixed"><parent link="world"/>
    <child link="base"/></joint>
  <link name="arm">
    <inertial><origin xyz="0.2 0 0"/><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <link name="slider">
    <inertial><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit effort="40" velocity="5" lower="-2" upper="2"/>
  </joint>
  <joint name="quill" type="prismatic">
    <parent link="arm"/><child link="slider"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>
    <limit effort="60" velocity="1" lower="-0.2" upper="0.1"/>
  </joint>
  <transmission type="SimpleTransmission" name="t1">
    <actuator name="m1"/><joint name="shoulder"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="t2">
    <actuator name="m2"/><joint name="quill"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
</robot>
"""


@pytest.fixture
def quill_arm(tmp_path):
    path = tmp_path / "quill_arm.urdf"
    path.write_text(URDF)
    return load_plant(path.as_uri())


def test_joints_of_names_types_and_units(quill_arm):
    joints = joints_of(quill_arm)
    assert joints == [Joint("shoulder", "revolute"),
                      Joint("quill", "prismatic")]
    assert [(j.position_unit, j.velocity_unit, j.effort_unit)
            for j in joints] == [("rad", "rad/s", "N m"), ("m", "m/s", "N")]
    assert joints[1].as_dict() == {
        "name": "quill", "type": "prismatic", "position_unit": "m",
        "velocity_unit": "m/s", "effort_unit": "N"}
    assert common_unit(["rad", "rad"]) == "rad"
    assert common_unit(["rad", "m"]) == "mixed: rad, m"


def _log(name):
    t = np.linspace(0.0, 1.0, 101)
    q_d = np.column_stack([np.sin(t), 0.05 * np.sin(t)])
    e = 0.01 * np.column_stack([np.cos(3 * t), np.sin(2 * t)])
    return SimpleNamespace(name=name, t=t, q=q_d + e, q_d=q_d, e=e,
                           tau=np.column_stack([np.cos(t), 5 * np.cos(t)]),
                           diagnostics={})


@pytest.fixture
def figures(monkeypatch):
    saved = {}
    original = plots._save

    def keep(fig, path):
        saved[path.name] = fig
        return original(fig, path)
    monkeypatch.setattr(plots, "_save", keep)
    return saved


def test_every_per_joint_label_has_its_joints_unit_and_name(
        quill_arm, tmp_path, figures):
    joints = joints_of(quill_arm)
    logs = [_log("rdac")]
    plots.plot_tracking(logs, tmp_path / "tracking.png", joints=joints)
    plots.plot_tracking_errors(logs, tmp_path / "tracking_error.png",
                               joints=joints)
    plots.plot_torques(logs, tmp_path / "torques.png", [400.0, 600.0],
                       joints=joints)
    plots.plot_error_norms(logs, tmp_path / "error_norm.png",
                           {"rdac": 0.5}, joints=joints)
    for name, symbol in (("tracking.png", "q"), ("tracking_error.png", "e")):
        axes = figures[name].axes
        assert [ax.get_ylabel() for ax in axes] == [f"{symbol}_1 (rad)",
                                                    f"{symbol}_2 (m)"]
        assert [ax.get_title(loc="left") for ax in axes] == [
            "joint 1: shoulder (revolute)", "joint 2: quill (prismatic)"]
    axes = figures["torques.png"].axes
    assert [ax.get_ylabel() for ax in axes] == ["T_1 (N m)", "T_2 (N)"]
    # The far limits' notes carry the joint's unit.
    assert [t.get_text() for t in axes[1].texts] == [
        "effort limit ±600 N (off scale)"]
    assert [t.get_text() for t in axes[0].texts] == [
        "effort limit ±400 N m (off scale)"]
    assert "Commanded torques and forces" in \
        figures["torques.png"]._suptitle.get_text()
    ax = figures["error_norm.png"].axes[0]
    assert ax.get_ylabel() == "‖e‖ (mixed: rad, m)"
    assert any("ultimate bound 0.5 mixed: rad, m" in t.get_text()
               for t in ax.texts)
    with pytest.raises(ValueError, match="1 joints given for runs with 2"):
        plots.plot_tracking(logs, tmp_path / "x.png", joints=joints[:1])
