"""Compare the sampled law's remedies (docs/notes/2026-12-18-sampled-remedies.md,
"What was tried").

    python scripts/sampled_remedies.py [--variant NAME ...] [--case NAME ...]

For each variant and case it prints one Markdown table row: whether the run
stayed bounded (or when it left the 3 rad error cap, or whether it ran
away inside it: bounds above 1000 or ‖e‖ above 1 rad), the RMS and max ‖e‖
after the settling time, the torque's total variation (at the log's
samples), and the largest bound over the first and the last third.

Variants: ``paper`` (sampling_remedy=False), ``boundary_layer``,
``dead_zone`` (the default, with its safety net), and three that are not
selectable in the library, made here by replacing one of its functions:
``dead_zone_no_net`` (the dead zone without its safety net),
``dead_zone_full`` (L* = 0: all the measured chattering removed),
``dead_zone_half`` (L* = ½), and ``dead_zone_model`` (the dead zone
predicted from the model instead of measured:
δ = 2 h Φ̂ / (2 m − h k_a), m the smallest λ_min(M₀(q_d)) along the
trajectory).

Cases: ``light_1ms`` (60 s), ``light_2ms`` (20 s), ``light_4ms`` (10 s):
the three-link arm of tests/light_arm.py with the light-arm gains
(docs/sampled.md);
``four_link_1ms`` (30 s): the four-link arm of tests/light_arm.py with the
same gains; the shipped scenarios' sampled RDAC controllers
(``xi_continuous``, ``xi_discontinuous``, ``recipe_minimum_jerk``, their own
durations, or ``--scenario-duration``); ``demo_two_link``, ``demo_iiwa14``: the demo set-ups sampled at
1 kHz, 4 s, RMS over the second half (as scripts/benchmark.py's closed-loop
table). About 4 minutes of CPU for everything.
"""

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

import numpy as np

import rsdac_drake.control.law as law
import rsdac_drake.control.sample_inertia as sample_inertia
import rsdac_drake.control.sampled_robust_term as sampled_robust_term
from rsdac_drake import (RdacParams, RobustAdaptiveController,
                         load_plant, simulate_closed_loop)
from rsdac_drake.study.demo import iiwa_params, iiwa_setup, two_link_setup
from rsdac_drake.control.dynamics import ManipulatorDynamics
from rsdac_drake.analysis.metrics import rms_error, max_error, torque_total_variation
from rsdac_drake.study.scenarios import load_scenario, run_scenario, scenarios_path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from light_arm import (  # noqa: E402
    FOUR_LINK_TRAJECTORY, LIGHT_ARM_TRAJECTORY, STUDY_PARAMS,
    study_initial_error, study_uncertainty, write_four_link_arm,
    write_light_arm)

VARIANTS = ("paper", "boundary_layer", "dead_zone", "dead_zone_no_net",
            "dead_zone_full", "dead_zone_half", "dead_zone_model")
CASES = ("light_1ms", "light_2ms", "light_4ms", "four_link_1ms",
         "xi_continuous", "xi_discontinuous", "recipe_minimum_jerk",
         "demo_two_link", "demo_iiwa14")
SCENARIOS = {"xi_continuous": "two_link_xi_continuous",
             "xi_discontinuous": "two_link_xi_discontinuous",
             "recipe_minimum_jerk": "two_link_recipe_minimum_jerk"}
ORIGINAL = {"chatter_dead_zone": sampled_robust_term.chatter_dead_zone,
            "smallest": sample_inertia.SampleInertia.smallest,
            "chatter_loop_gain": law.chatter_loop_gain}


def _smallest_inertia_along(nominal_url, trajectory, duration):
    dynamics = ManipulatorDynamics(load_plant(nominal_url))
    return min(np.linalg.eigvalsh(dynamics.mass_matrix(
        np.asarray(trajectory.eval(t)[0], float)))[0]
        for t in np.linspace(0.0, duration, 201))


def _install(variant, inertia=None, h=1e-3, k_a=0.0):
    """Sets the library's functions for ``variant``; returns the value of
    sampling_remedy to build the controller with."""
    sampled_robust_term.chatter_dead_zone = ORIGINAL["chatter_dead_zone"]
    sample_inertia.SampleInertia.smallest = ORIGINAL["smallest"]
    law.chatter_loop_gain = ORIGINAL["chatter_loop_gain"]
    if variant == "paper":
        return False
    if variant == "boundary_layer":
        return "boundary_layer"
    if variant == "dead_zone_no_net":  # λ_min = ∞: the net never acts
        sample_inertia.SampleInertia.smallest = property(
            lambda self: np.inf)
    elif variant == "dead_zone_full":
        law.chatter_loop_gain = lambda delay=False: 0.0
    elif variant == "dead_zone_half":
        law.chatter_loop_gain = lambda delay=False: 0.0 if delay else 0.5
    elif variant == "dead_zone_model":
        def model(e_s, previous, phi_r, phi_u, R, omega, delay=False):
            g = (1.0 if delay else 2.0) * inertia
            return 2.0 * h * (phi_r + phi_u) / max(g - h * k_a, 0.5 * g)
        sampled_robust_term.chatter_dead_zone = model
    return True


def _row(variant, case, log, settle, h=1e-3):
    end = float(log.t[-1])
    settle = min(settle, 0.5 * end)
    gains = log.diagnostics["adaptive_state"].max(axis=1)
    first = gains[log.t <= end / 3.0].max()
    last = gains[log.t >= 2.0 * end / 3.0].max()
    if log.diverged:
        bounded = f"left the cap at {end:.1f} s"
    elif last > 1e3 or max_error(log.t, log.e, settle) > 1.0:
        bounded = "runs away (inside the cap)"
    else:
        bounded = "bounded"
    print(f"| {case} | {variant} | {bounded} | "
          f"{rms_error(log.t, log.e, settle):.3g} | "
          f"{max_error(log.t, log.e, settle):.3g} | "
          f"{torque_total_variation(log.tau):.4g} | {first:.3g} → "
          f"{last:.3g} |", flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", action="append", choices=VARIANTS)
    parser.add_argument("--case", action="append", choices=CASES)
    parser.add_argument("--scenario-duration", type=float, default=None,
                        help="run the scenario cases this long (s) instead "
                        "of their own duration")
    args = parser.parse_args(argv)
    variants = args.variant or VARIANTS
    cases = args.case or CASES
    print("| case | variant | run | RMS ‖e‖ (rad) | max ‖e‖ (rad) | torque "
          "total variation (N m) | largest bound, first → last third |")
    print("|---|---|---|---|---|---|---|")
    folder = tempfile.mkdtemp()
    light = write_light_arm(Path(folder) / "arm3")
    four = write_four_link_arm(Path(folder) / "arm4")
    for case in cases:
        for variant in variants:
            if case.startswith(("light", "four_link")):
                urls, trajectory, n = ((light, LIGHT_ARM_TRAJECTORY, 3)
                                       if case.startswith("light")
                                       else (four, FOUR_LINK_TRAJECTORY, 4))
                h, duration = {"light_1ms": (1e-3, 60.0),
                               "light_2ms": (2e-3, 20.0),
                               "light_4ms": (4e-3, 10.0),
                               "four_link_1ms": (1e-3, 30.0)}[case]
                remedy = _install(variant, _smallest_inertia_along(
                    urls[0], trajectory, duration), h, 30.0)
                controller = RobustAdaptiveController(
                    load_plant(urls[0]), STUDY_PARAMS, sample_period=h,
                    sampling_remedy=remedy)
                log = simulate_closed_loop(
                    urls[1], controller, trajectory, duration=duration,
                    uncertainty=study_uncertainty(n),
                    initial_error=study_initial_error(n),
                    log_period=4e-3, error_cap=3.0)
                _row(variant, case, log, 5.0)
            elif case in SCENARIOS:
                scenario = load_scenario(scenarios_path()
                                         / f"{SCENARIOS[case]}.yaml")
                configs = [c for c in scenario.controllers
                           if c.kind == "rdac" and c.sample_period > 0.0]
                inertia = _smallest_inertia_along(
                    scenario.robot.nominal_model,
                    _trajectory_of(scenario), scenario.duration)
                k_a = float(np.max(scenario.gains.to_params().k_a))
                remedy = _install(variant, inertia, 1e-3, k_a)
                scenario = dataclasses.replace(scenario, controllers=[
                    dataclasses.replace(c, sampling_remedy=remedy)
                    for c in configs])
                if args.scenario_duration:
                    scenario = dataclasses.replace(
                        scenario, duration=args.scenario_duration)
                logs = run_scenario(scenario, warn=lambda message: None)
                for label, log in logs.items():
                    _row(variant, f"{case}/{label}", log,
                         scenario.settle_time)
            else:
                setup, params = ((two_link_setup(), RdacParams())
                                 if case == "demo_two_link"
                                 else (iiwa_setup(), iiwa_params()))
                inertia = _smallest_inertia_along(
                    setup.robot.nominal_url, setup.trajectory, 4.0)
                remedy = _install(variant, inertia, 1e-3,
                                  float(np.max(params.k_a)))
                controller = RobustAdaptiveController(
                    load_plant(setup.robot.nominal_url), params,
                    sample_period=1e-3, sampling_remedy=remedy)
                log = simulate_closed_loop(
                    setup.robot.true_url, controller, setup.trajectory,
                    duration=4.0, uncertainty=setup.make_uncertainty(),
                    initial_error=setup.initial_error, log_period=1e-2)
                _row(variant, case, log, 2.0)
    _install("dead_zone")
    return 0


def _trajectory_of(scenario):
    from rsdac_drake.study.scenarios import make_trajectory
    n = load_plant(scenario.robot.nominal_model).num_velocities()
    return make_trajectory(scenario, n)


if __name__ == "__main__":
    sys.exit(main())
