"""What a user types on the command line and in campaign files: the settle
time against the run's end, shipped campaigns run small, campaigns that
find their scenario from anywhere, and errors that name the file."""


import textwrap

import pytest

from rsdac_drake.study import cli
from rsdac_drake.study.campaign import CampaignError, load_campaign
from rsdac_drake.study.scenarios import ScenarioError, load_scenario

SCENARIO = """\
duration: 0.5
settle_time: {settle}
controllers: [{{kind: idc}}]
log_period: 0.01
"""


@pytest.mark.parametrize("settle", [0.5, 1.0])
def test_a_settle_time_at_or_past_the_end_is_refused(tmp_path, settle):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(settle=settle), encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert str(path) in message
    assert f"'settle_time' ({settle:g} s) is at or past the end" in message
    assert "('duration' 0.5 s)" in message
    assert "set settle_time below the duration" in message


def test_duration_on_the_command_line_is_checked_against_settle_time(
        tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(settle=0.25), encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main(["run", str(path), "--duration", "0.2",
                     "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert "'settle_time' (0.25 s) is at or past the end of the run " \
        "('duration' 0.2 s)" in error
    assert "--settle-time" in error and str(path) in error
    assert not out.exists()
    # The fix the message gives works.
    assert cli.main(["run", str(path), "--duration", "0.2", "--settle-time",
                     "0.1", "--out", str(out)]) == 0
    assert "settle_time: 0.1" in (out / "scenario.yaml").read_text()


def test_a_campaign_duration_is_checked_against_settle_time(tmp_path):
    path = tmp_path / "c.yaml"
    text = textwrap.dedent("""\
        scenario: two_link_xi_boundary_layer
        draws: 2
        dimensions:
          - {name: gains.mu, range: [5.0, 10.0]}
        duration: 1.0
        """)
    path.write_text(text, encoding="utf-8")
    with pytest.raises(CampaignError, match=r"'settle_time' \(2 s\) is at or "
                       r"past the end of the run \('duration' 1 s\)"):
        load_campaign(path)
    path.write_text(text + "settle_time: 0.5\n", encoding="utf-8")
    campaign, scenario = load_campaign(path)
    assert (scenario.duration, scenario.settle_time) == (1.0, 0.5)


# ---- campaign files --------------------------------------------------------------
def test_a_copied_shipped_campaign_still_finds_its_scenario(tmp_path):
    from rsdac_drake.study.campaign import campaigns_path
    copy = tmp_path / "iiwa14_box.yaml"
    copy.write_text((campaigns_path() / "iiwa14_box.yaml").read_text(
        encoding="utf-8"), encoding="utf-8")
    campaign, scenario = load_campaign(copy)
    shipped = load_scenario(campaigns_path() / "scenarios" / "iiwa14_box.yaml")
    assert scenario.description == shipped.description
    assert scenario.robot.nominal_model == shipped.robot.nominal_model


CAMPAIGN = """\
scenario: {scenario}
draws: 2
dimensions:
  - {{name: gains.mu, range: [5.0, 10.0]}}
duration: 1.0
settle_time: 0.5
"""


@pytest.mark.parametrize("scenario", [
    "two_link_fast", "package://rsdac_drake/scenarios/two_link_fast.yaml"])
def test_a_campaign_names_its_scenario_from_anywhere(tmp_path, scenario):
    path = tmp_path / "c.yaml"
    path.write_text(CAMPAIGN.format(scenario=scenario), encoding="utf-8")
    _, loaded = load_campaign(path)
    assert loaded.description == load_scenario("two_link_fast").description
    assert loaded.duration == 1.0


def test_an_unknown_scenario_name_lists_the_shipped_ones(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(CAMPAIGN.format(scenario="two_link_slow"),
                    encoding="utf-8")
    with pytest.raises(CampaignError, match=r"no scenario named "
                       r"'two_link_slow'; shipped scenarios: .*iiwa14_box"
                       r".*two_link_fast"):
        load_campaign(path)


def test_unquoted_brackets_get_the_quoting_hint(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(
        "scenario: two_link_fast\ndraws: 2\ndimensions:\n"
        "  - {name: robot.mismatch.mass_scale[link2], range: [0.7, 1.3]}\n",
        encoding="utf-8")
    with pytest.raises(CampaignError) as info:
        load_campaign(path)
    message = str(info.value)
    assert str(path) in message and "not valid YAML" in message
    assert "quote a dimension name with brackets" in message
    # Quoted, the same file loads.
    path.write_text(path.read_text().replace(
        "robot.mismatch.mass_scale[link2]",
        '"robot.mismatch.mass_scale[link2]"') + "duration: 1.0\n"
        "settle_time: 0.5\n", encoding="utf-8")
    _, scenario = load_campaign(path)


def test_draws_on_the_command_line_overrides_the_file(monkeypatch,
                                                      tmp_path, capsys):
    import rsdac_drake.study.campaign as campaign_module
    seen = {}

    class Stop(Exception):
        pass

    def spy(campaign, scenario, out, **kwargs):
        seen["draws"] = campaign.draws
        seen["rows"] = len(campaign_module.draw_values(campaign))
        raise Stop

    monkeypatch.setattr(campaign_module, "run_campaign", spy)
    with pytest.raises(Stop):
        cli.main(["campaign", "two_link_gain_sweep", "--draws", "3",
                  "--out", str(tmp_path / "out")])
    assert seen == {"draws": 3, "rows": 3}
    assert cli.main(["campaign", "two_link_gain_sweep", "--draws", "0",
                     "--out", str(tmp_path / "out")]) == 2
    assert "--draws must be >= 1; got 0" in capsys.readouterr().err


# ---- joints by number or by name ------------------------------------------------
def _named_arm(folder):
    """The user's three-link arm (tests/user_arm.py) with named joints."""
    from user_arm import three_link_urdf
    path = three_link_urdf(folder)
    text = path.read_text(encoding="utf-8")
    for old, new in (("j1", "shoulder"), ("j2", "elbow"), ("j3", "wrist")):
        text = text.replace(f'joint name="{old}"', f'joint name="{new}"')
    path.write_text(text, encoding="utf-8")
    return path


ARM_SCENARIO = """\
robot: {{nominal_model: {model}}}
trajectory: !Sinusoids {{q0: [0.1, 0.2, 0.3]}}
controllers: [{{kind: idc}}]
duration: 0.5
settle_time: 0.2
log_period: 0.01
"""


def test_joint_names_follow_drakes_order(tmp_path):
    from rsdac_drake import load_plant
    from rsdac_drake.sim.events import joint_names
    assert joint_names(load_plant(str(_named_arm(tmp_path)))) == [
        "shoulder", "elbow", "wrist"]


def test_events_select_joints_by_name(tmp_path):
    from rsdac_drake import load_plant
    from rsdac_drake.sim.events import EventSchedule
    model = _named_arm(tmp_path)
    path = tmp_path / "s.yaml"
    path.write_text(ARM_SCENARIO.format(model=model) + (
        "events:\n  - !Derate {at: 0.2, factor: 0.5, joints: [wrist, 1]}\n"),
        encoding="utf-8")
    scenario = load_scenario(path)
    assert scenario.events[0].joints == ["wrist", 1]
    schedule = EventSchedule(scenario.events, scenario.duration)
    plant = load_plant(str(model))
    from pydrake.multibody.tree import ModelInstanceIndex
    schedule.check_plant(plant, ModelInstanceIndex(2))
    assert list(schedule._joints(scenario.events[0])) == [2, 0]
    # An unknown name: the valid ones and the numbering, and the file.
    path.write_text(ARM_SCENARIO.format(model=model) + (
        "events:\n  - !SensorDropout {at: 0.2, duration: 0.1, "
        "joints: [wrist_3]}\n"), encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert str(path) in message
    assert "the robot has no joint 'wrist_3'; its joints: shoulder, elbow, " \
        "wrist (or a number 1..3)" in message
    path.write_text(ARM_SCENARIO.format(model=model) + (
        "events:\n  - !SensorDropout {at: 0.2, duration: 0.1, "
        "joints: [wrist, 3]}\n"), encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"name one joint twice"):
        load_scenario(path)
    # One joint by number and by name in two overlapping dropouts.
    path.write_text(ARM_SCENARIO.format(model=model) + (
        "events:\n  - !SensorDropout {at: 0.2, duration: 0.1, joints: [3]}\n"
        "  - !SensorDropout {at: 0.25, duration: 0.1, joints: [wrist]}\n"),
        encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"events\[1\] .*overlaps "
                       r"events\[0\] .* on joint\(s\) 3"):
        load_scenario(path)


def _arm_campaign(tmp_path, name):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(ARM_SCENARIO.format(model=_named_arm(tmp_path)),
                        encoding="utf-8")
    path = tmp_path / "c.yaml"
    path.write_text(f"scenario: s.yaml\ndraws: 2\ndimensions:\n"
                    f"  - {{name: \"{name}\", range: [0.0, 0.1]}}\n",
                    encoding="utf-8")
    return path


@pytest.mark.parametrize("name, index", [
    ("initial_error[elbow]", "initial_error[1]"),
    ("initial_error[2]", "initial_error[2]"),
    ("trajectory.q0[wrist]", "trajectory.q0[2]")])
def test_campaign_dimensions_select_joints_by_name(tmp_path, name, index):
    campaign, scenario = load_campaign(_arm_campaign(tmp_path, name))
    assert campaign.dimensions[0].name == index
    assert len(scenario.initial_error or [0, 0, 0]) == 3


@pytest.mark.parametrize("name, message", [
    ("initial_error[wrist_3]", r"no joint 'wrist_3'; its joints: shoulder, "
     r"elbow, wrist \(or a number 0..2\); a campaign dimension counts joints "
     r"from 0"),
    ("initial_error[3]", r"joint 3 does not exist; the robot has joints 0..2 "
     r"\(counted from 0\) or by name: shoulder, elbow, wrist")])
def test_campaign_joint_errors_say_the_convention(tmp_path, name, message):
    with pytest.raises(CampaignError, match=message):
        load_campaign(_arm_campaign(tmp_path, name))
