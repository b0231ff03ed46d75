"""Table 8, stiff loops: ``integration_scheme: auto`` (the default)
against today's RK3 at 1e-4 and an accurate RK3 at 1e-7 on the stiff
light-wrist arm of tests/stiff_arm.py, then against RK3 on every shipped
scenario and the two demos (ratios, RMS ‖e‖ differences)."""

from __future__ import annotations

import sys
import tempfile

import numpy as np
from pydrake.systems.analysis import SimulatorConfig

from rsdac_drake import (RobustAdaptiveController, UnstructuredUncertainty,
                         load_plant, make_idc, simulate_closed_loop)
from rsdac_drake.control.params import RdacParams
from rsdac_drake.study.scenarios import (list_scenarios, load_scenario,
                                         run_scenario, scenarios_path)

from .runner import (LOG_PERIOD, TESTS, Table, demo_cases, make,
                     rms_second_half, timed)

RK3_TODAY = SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-4,
                            max_step_size=0.01)
RK3_REFERENCE = SimulatorConfig(integration_scheme="runge_kutta3",
                                accuracy=1e-7, max_step_size=0.01)
STIFF_TARGETS = {"speed_up": 10.0, "rms": 0.005, "shipped": 1.1}


def _stiff_arm_run(kind, duration, config):
    sys.path.insert(0, str(TESTS))
    from stiff_arm import stiff_arm_trajectory, write_stiff_arm
    folder = tempfile.mkdtemp(prefix="stiff_arm-")
    nominal_url, true_url = write_stiff_arm(folder)
    trajectory = stiff_arm_trajectory()
    nominal = load_plant(nominal_url)
    controller = (make_idc(nominal, RdacParams(), trajectory.eval(0.0)[0])
                  if kind == "idc" else RobustAdaptiveController(
                      nominal, RdacParams()))
    return simulate_closed_loop(
        true_url, controller, trajectory, duration=duration,
        uncertainty=UnstructuredUncertainty(4, viscous=0.5, coulomb=1.0),
        initial_error=np.full(4, 0.02), simulator_config=config,
        log_period=LOG_PERIOD)


def stiff_table(duration, scenario_duration, measured):
    """``auto`` (the default) against today's RK3 at 1e-4 and an accurate
    RK3 at 1e-7: on the stiff light-wrist arm of tests/stiff_arm.py, then
    on every shipped scenario (at most ``scenario_duration`` simulated
    seconds each, all its controllers) and the two demos. CPU seconds of
    the whole call, one run each, interleaved."""
    stiff_arm_table(duration, measured)
    return shipped_table(duration, scenario_duration, measured)


def stiff_arm_table(duration, measured):
    """The stiff arm's rows of :func:`stiff_table`."""
    table = Table(f"Stiff loops: auto against RK3 ({duration:g} s, the "
                   "stiff arm of tests/stiff_arm.py)",
                   ["loop", "auto ran", "auto (s)", "steps",
                    "RK3 1e-4 (s)", "steps", "RK3 / auto",
                    "RMS ‖e‖ auto", "RMS ‖e‖ RK3 1e-7", "RMS off by",
                    "met"])
    for kind in ("rdac", "idc"):
        auto, t_auto = timed(lambda: _stiff_arm_run(kind, duration, None))
        rk3, t_rk3 = timed(lambda: _stiff_arm_run(kind, duration,
                                                   RK3_TODAY))
        ref = _stiff_arm_run(kind, duration, RK3_REFERENCE)
        rms, rms_ref = (rms_second_half(log, duration) for log in
                        (auto, ref))
        off = abs(rms / rms_ref - 1.0)
        ratio = t_rk3 / t_auto
        met = off <= STIFF_TARGETS["rms"] and (
            kind != "rdac" or ratio >= STIFF_TARGETS["speed_up"])
        measured[f"stiff arm {kind} RK3 / auto"] = ratio
        table.row(f"stiff arm, {kind}", auto.integrator.scheme,
                  f"{t_auto:.2f}", auto.num_steps, f"{t_rk3:.2f}",
                  rk3.num_steps, f"{ratio:.1f}", f"{rms:.6g}",
                  f"{rms_ref:.6g}", f"{100 * off:.3f} %",
                  "yes" if met else "no")
    return table


def shipped_table(duration, scenario_duration, measured):
    """The shipped scenarios' and the demos' rows of :func:`stiff_table`."""
    table = Table(f"Stiff loops: auto against today's RK3 on the shipped "
                   f"scenarios (at most {scenario_duration:g} s each) and "
                   f"the demos ({duration:g} s)",
                   ["set-up", "auto ran", "auto (s)", "RK3 1e-4 (s)",
                    "auto / RK3", "largest RMS ‖e‖ difference", "met"])

    def scenario_runs(name, config):
        scenario = load_scenario(scenarios_path() / f"{name}.yaml")
        if not scenario.events:  # events are placed in the full run
            scenario.duration = min(scenario.duration, scenario_duration)
        if config is not None:
            scenario.simulator = config
        return run_scenario(scenario, warn=lambda message: None)

    def demo_runs(robot, config):
        setup, params = demo_cases()[robot]
        nominal = load_plant(setup.robot.nominal_url)
        logs = {}
        for kind in ("rdac", "idc"):
            logs[kind] = simulate_closed_loop(
                setup.robot.true_url,
                make(kind, nominal, params, setup, duration),
                setup.trajectory, duration=duration,
                uncertainty=setup.make_uncertainty(),
                initial_error=setup.initial_error, simulator_config=config)
        return logs

    cases = [(f"demo {robot}", lambda config, robot=robot:
              demo_runs(robot, config)) for robot in ("two_link", "iiwa14")]
    cases += [(name, lambda config, name=name: scenario_runs(name, config))
              for name, _ in list_scenarios()]
    worst = 0.0
    for label, runs in cases:
        auto, t_auto = timed(lambda: runs(None))
        rk3, t_rk3 = timed(lambda: runs(RK3_TODAY))
        span = {key: float(log.t[-1]) for key, log in rk3.items()}
        off = max(abs(rms_second_half(auto[key], span[key])
                      / rms_second_half(rk3[key], span[key]) - 1.0)
                  for key in rk3)
        ratio = t_auto / t_rk3
        worst = max(worst, ratio)
        schemes = sorted({log.integrator.scheme for log in auto.values()})
        table.row(label, ", ".join(schemes), f"{t_auto:.2f}", f"{t_rk3:.2f}",
                  f"{ratio:.2f}", f"{100 * off:.3g} %",
                  "yes" if ratio <= STIFF_TARGETS["shipped"]
                  and off <= STIFF_TARGETS["rms"] else "no")
    measured["shipped auto / RK3, worst"] = worst
    return table
