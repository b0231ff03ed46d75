"""Every number a user types is finite and in range, the key named: a walk
over every numeric field of the scenario, campaign and event schemas (found
by introspection, so a field added later is covered too)."""


import dataclasses
import math
import re
import typing
from typing import List, Union

import pytest
import yaml
from pydrake.systems.analysis import SimulatorConfig

from rsdac_drake.study.campaign import CAMPAIGN_RULES, Campaign, load_campaign
from rsdac_drake.control.finite import check_fields, check_numbers
from rsdac_drake.study.scenarios import (FIELD_RULES, Scenario, ScenarioError,
                                   load_scenario)


class Tagged(dict):
    """A mapping written with a YAML tag (!Sinusoids, !Payload, ...)."""

    def __init__(self, tag, items):
        super().__init__(items)
        self.tag = tag


class Dumper(yaml.SafeDumper):
    pass


Dumper.add_representer(Tagged, lambda dumper, data: dumper.represent_mapping(
    "!" + data.tag, dict(data)))

NUMERIC = (float, int)


def _is_numeric(hint) -> bool:
    if hint in NUMERIC:
        return True
    if typing.get_origin(hint) in (list, List):
        return _is_numeric(typing.get_args(hint)[0])
    if typing.get_origin(hint) is Union:
        options = [a for a in typing.get_args(hint) if a is not type(None)]
        return len(options) == 1 and _is_numeric(options[0])
    return False


def _fields(schema):
    if schema is SimulatorConfig:
        return [(f.name, f.type) for f in SimulatorConfig.__fields__]
    hints = typing.get_type_hints(schema)
    return [(f.name, hints[f.name]) for f in dataclasses.fields(schema)]


def _is_struct(hint) -> bool:
    return dataclasses.is_dataclass(hint) or hint is SimulatorConfig


def numeric_leaves(schema, path=(), owner=None):
    """Yields (path, class name, field, hint) for every numeric field
    reachable from ``schema``; a path item is a key, an index 0, or a
    (tag, key) for a member of a tagged union."""
    for name, hint in _fields(schema):
        yield from _leaves_of(hint, path + (name,), schema.__name__, name)


def _leaves_of(hint, path, owner, name):
    if _is_numeric(hint):
        yield path, owner, name, hint
        return
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is Union:
        options = [a for a in args if a is not type(None)]
        for option in options:
            if _is_struct(option):
                tag = option.__name__ if len(options) > 1 else None
                yield from numeric_leaves(option, path + ((tag,),))
        return
    if origin in (list, List):
        yield from _leaves_of(args[0], path + (0,), owner, name)
        return
    if _is_struct(hint):
        yield from numeric_leaves(hint, path)


def _set(document, path, value):
    """Sets ``path`` in the raw YAML ``document``, creating what is missing
    (a tagged member gets its tag, an event a valid time)."""
    target, steps = document, list(path)
    while len(steps) > 1:
        step, following = steps[0], steps[1]
        steps = steps[1:]
        if isinstance(following, tuple):  # a member of a union
            tag = following[0]
            child = Tagged(tag, {"at": 0.1} if tag in EVENTS else {}) \
                if tag else {}
            steps = steps[1:]
        else:
            child = [] if isinstance(following, int) else {}
        if isinstance(target, list):
            if len(target) <= step:
                target.append(child)
            target = target[step]
        else:
            target = target.setdefault(step, child)
    if isinstance(target, list):
        target[steps[0]:steps[0] + 1] = [value]
    else:
        target[steps[0]] = value


EVENTS = ("Payload", "SensorDropout", "Derate", "Impact", "Restart")


def _key(path) -> str:
    text = ""
    for step in path:
        if isinstance(step, tuple):
            continue
        if isinstance(step, int):
            text += f"[{step}]"
        else:
            text += ("." if text else "") + step
    return text


def _named(key) -> str:
    """An error naming ``key`` (or one entry of it, key[i])."""
    return rf"'{re.escape(key)}(\[\d+\])*' must be"


BASE = {"duration": 0.5, "settle_time": 0.1}
SCENARIO_LEAVES = list(numeric_leaves(Scenario))


def test_the_walk_reaches_nested_tagged_and_drake_fields():
    keys = {_key(path) for path, *_ in SCENARIO_LEAVES}
    # A few of every kind, found by the walk (not listed by it).
    for key in ("duration", "trajectory.q0", "trajectory.durations",
                "trajectory.waypoints", "uncertainty.sinusoids[0].amplitude",
                "uncertainty.random.period", "controllers[0].gains.mu",
                "controllers[0].slotine_li.gamma", "simulator.accuracy",
                "robot.mismatch.com_offset", "events[0].factor",
                "events[0].offset", "events[0].torque", "initial_error"):
        assert key in keys, key
    assert len(keys) > 60


def _write(tmp_path, document, name="s.yaml"):
    path = tmp_path / name
    path.write_text(yaml.dump(document, Dumper=Dumper, sort_keys=False),
                    encoding="utf-8")
    return path


def test_the_base_file_is_valid(tmp_path):
    load_scenario(_write(tmp_path, dict(BASE)))


def _bad_value(hint, value):
    if hint in NUMERIC or typing.get_origin(hint) is Union:
        return value
    inner = typing.get_args(hint)[0]
    return [_bad_value(inner, value)]


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf],
                         ids=["nan", "inf", "-inf"])
def test_every_scenario_number_rejects_nan_and_infinity(tmp_path, value):
    for path, owner, name, hint in SCENARIO_LEAVES:
        document = dict(BASE)
        _set(document, path, _bad_value(hint, value))
        if path[0] == "duration":
            document.pop("settle_time")
        file = _write(tmp_path, document)
        key = _key(path)
        with pytest.raises(ScenarioError) as info:
            load_scenario(file)
        message = str(info.value)
        assert re.search(_named(key), message), (key, message)
        assert str(file) in message


def _out_of_range(rule):
    return {">= 0": -1.0, "> 0": 0.0}[rule]


def test_every_ranged_scenario_number_is_checked(tmp_path):
    by_owner = {(owner, name): (path, hint)
                for path, owner, name, hint in SCENARIO_LEAVES}
    for (owner, name), rule in FIELD_RULES.items():
        path, hint = by_owner[(owner, name)]  # every rule names a field
        bad = _out_of_range(rule)
        if hint is int:
            bad = int(bad)
        document = dict(BASE)
        _set(document, path, _bad_value(hint, bad))
        with pytest.raises(ScenarioError, match=_named(_key(path))):
            load_scenario(_write(tmp_path, document))


CAMPAIGN = {"scenario": "two_link_fast", "draws": 2, "seed": 1,
            "dimensions": [{"name": "gains.mu", "range": [5.0, 10.0]}]}


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf],
                         ids=["nan", "inf", "-inf"])
def test_every_campaign_number_rejects_nan_and_infinity(tmp_path, value):
    leaves = list(numeric_leaves(Campaign))
    assert {_key(p) for p, *_ in leaves} >= {
        "draws", "duration", "dimensions[0].range", "dimensions[0].choices"}
    for path, owner, name, hint in leaves:
        document = {**CAMPAIGN,
                    "dimensions": [dict(d) for d in CAMPAIGN["dimensions"]]}
        _set(document, path, _bad_value(hint, value))
        file = _write(tmp_path, document, "c.yaml")
        with pytest.raises(ScenarioError) as info:
            load_campaign(file)
        assert re.search(_named(_key(path)), str(info.value)), str(info.value)
    for (owner, name), rule in CAMPAIGN_RULES.items():
        document = {**CAMPAIGN, name: -1}
        with pytest.raises(ScenarioError, match=f"'{name}' must be"):
            load_campaign(_write(tmp_path, document, "c.yaml"))


def test_check_numbers_and_check_fields():
    assert check_numbers([1.0, [2.0, 0.0]], "k", ">= 0") == [1.0, [2.0, 0.0]]
    with pytest.raises(ValueError, match=r"'k' must be finite numbers >= 0; "
                       r"got \[1.0, -2.0\]"):
        check_numbers([1.0, -2.0], "k", ">= 0")
    with pytest.raises(ValueError, match="'k' must be a finite number > 0"):
        check_numbers(0.0, "k", "> 0")

    @dataclasses.dataclass
    class Inner:
        x: float = 1.0

    @dataclasses.dataclass
    class Outer:
        inner: List[Inner] = dataclasses.field(
            default_factory=lambda: [Inner(), Inner(math.nan)])

    with pytest.raises(ValueError, match=r"'inner\[1\]\.x' must be"):
        check_fields(Outer(), {})


@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_public_api_refuses_non_finite_numbers(value):
    from rsdac_drake import SinusoidalDisturbance, SinusoidalTrajectory
    with pytest.raises(ValueError, match="q0"):
        SinusoidalTrajectory([value, 0.0], [0.1, 0.1], [1.0, 1.0])
    for name in ("amplitude", "frequency", "phase", "offset"):
        args = {"amplitude": [1.0], "frequency": [1.0], "phase": 0.0,
                "offset": 0.0, name: [value]}
        with pytest.raises(ValueError,
                           match=f"SinusoidalDisturbance.{name}' must be"):
            SinusoidalDisturbance(**args)


@pytest.mark.parametrize("value", [math.nan, math.inf, -1.0])
def test_simulate_closed_loop_checks_its_numbers_before_drake(tmp_path,
                                                              value):
    from user_arm import three_link_urdf

    from rsdac_drake import (PdGravityController, SinusoidalTrajectory,
                             load_plant, simulate_closed_loop)
    url = str(three_link_urdf(tmp_path))
    controller = PdGravityController(load_plant(url), [10.0] * 3, [1.0] * 3)
    trajectory = SinusoidalTrajectory([0.0] * 3, [0.1] * 3, [0.5] * 3)
    with pytest.raises(ValueError, match=r"'simulator_config.accuracy' must "
                       r"be a finite number > 0"):
        simulate_closed_loop(url, controller, trajectory, duration=0.1,
                             simulator_config=SimulatorConfig(
                                 accuracy=value))
    with pytest.raises(ValueError, match=r"'time_step' must be a finite "
                       r"number >= 0"):
        simulate_closed_loop(url, controller, trajectory, duration=0.1,
                             time_step=value)
