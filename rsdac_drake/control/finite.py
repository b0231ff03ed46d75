"""The one rule for numbers a user gives: finite (no NaN, no ±inf) and in
range, checked before anything is built, with the key named.

:func:`check_numbers` checks one value (a number or a nested list of
numbers); :func:`check_fields` walks a dataclass tree (scenarios, campaigns,
events, Drake config structs such as ``SimulatorConfig``) and applies it to
every numeric field, with the range rule a table gives for that field.
"""


import dataclasses
import math
import numbers

RULES = {
    "finite": ("", lambda x: True),
    ">= 0": (" >= 0", lambda x: x >= 0.0),
    "> 0": (" > 0", lambda x: x > 0.0),
}
"""The range rules: name -> (the text an error says, the test)."""


def _flat(value):
    if isinstance(value, (list, tuple)):
        for item in value:
            yield from _flat(item)
    else:
        yield value


def check_numbers(value, key: str, rule: str = "finite", *,
                  error=ValueError):
    """Returns ``value`` (a number, or a possibly nested list of numbers)
    if every number in it is finite and obeys ``rule`` (a key of
    :data:`RULES`); else raises ``error`` with a message naming ``key``,
    the rule and the value. Booleans and non-numbers are left to the type
    checks (they are not numbers here)."""
    text, test = RULES[rule]
    for x in _flat(value):
        if isinstance(x, bool) or not isinstance(x, numbers.Real):
            continue
        if not math.isfinite(float(x)) or not test(float(x)):
            many = isinstance(value, (list, tuple))
            raise error(f"'{key}' must be "
                        f"{'finite numbers' if many else 'a finite number'}"
                        f"{text}; got {value!r}")
    return value


def _config_fields(obj):
    """(name, value) of a dataclass's or a Drake config struct's fields."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return [(f.name, getattr(obj, f.name))
                for f in dataclasses.fields(obj)]
    fields = getattr(type(obj), "__fields__", None)
    if fields:
        return [(f.name, getattr(obj, f.name)) for f in fields]
    return None


def check_fields(obj, rules: dict, where: str = "", *, error=ValueError):
    """Checks every numeric field of ``obj`` (a dataclass or a Drake config
    struct), recursively through nested structs and lists of them, with
    :func:`check_numbers`. ``rules`` maps ``(ClassName, field)`` to a rule
    name (default ``"finite"``); the error names the key path (e.g.
    ``uncertainty.sinusoids[0].amplitude``)."""
    fields = _config_fields(obj)
    if fields is None:
        return
    name = type(obj).__name__
    for field, value in fields:
        key = f"{where}{field}"
        if value is None or isinstance(value, (str, bool)):
            continue
        if _config_fields(value) is not None:
            check_fields(value, rules, key + ".", error=error)
        elif isinstance(value, (list, tuple)) and any(
                _config_fields(v) is not None for v in value):
            for i, item in enumerate(value):
                check_fields(item, rules, f"{key}[{i}].", error=error)
        else:
            check_numbers(value, key, rules.get((name, field), "finite"),
                          error=error)


SIMULATOR_RULES = {
    ("SimulatorConfig", "max_step_size"): "> 0",
    ("SimulatorConfig", "accuracy"): "> 0",
    ("SimulatorConfig", "start_time"): ">= 0",
    ("SimulatorConfig", "target_realtime_rate"): ">= 0",
}
"""The ranges of Drake's ``SimulatorConfig`` (a scenario's ``simulator``,
``simulate_closed_loop``'s ``simulator_config``)."""
