"""Soak the sampled RDAC controller: an hour (by default) at 1 kHz.

    python scripts/sampled_soak.py [--duration S] [--period H]
                                   [--remedy NAME | --paper-law]
                                   [--robot NAME ...]

Robots: ``two_link`` (the demo set-up), ``iiwa14`` (the iiwa14_payload
scenario's arm, trajectory and uncertainty) and ``light_arm`` (the unseen
three-link arm with a light last link of tests/light_arm.py, with the
light-arm gains of docs/sampled.md) and ``four_link`` (the four-link arm of the same file,
the same gains; its PD part alone overshoots at 1 kHz, so the default
remedy's safety net acts). For each it prints, per window of ``--window`` seconds,
the largest ‖e‖ and the largest adaptive bound, and at the end the largest
‖e‖ over the first and the last ``--window`` and the largest bound over the
first and the last third, and whether the bounds settled (the largest over
the last third within 10 % of the largest over the first third; exit
status 1 if not). ``--remedy`` picks the sampled law's remedy (default
``true``, the default remedy; ``dead_zone``, ``boundary_layer``);
``--paper-law`` runs ``sampling_remedy=False``. Not part of the test
suite: an hour at 1 kHz is 10 to 20 minutes of CPU per robot.
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from rsdac_drake import (RdacParams, RobustAdaptiveController,
                         check_sampling, load_plant, simulate_closed_loop)
from rsdac_drake.study.demo import two_link_setup
from rsdac_drake.study.scenarios import (load_scenario, make_trajectory,
                                   make_uncertainty, scenarios_path)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from light_arm import (  # noqa: E402
    FOUR_LINK_TRAJECTORY, LIGHT_ARM_TRAJECTORY, STUDY_PARAMS,
    study_initial_error, study_uncertainty, write_four_link_arm,
    write_light_arm)


def _set_ups(folder):
    setup = two_link_setup()
    yield ("two_link", setup.robot.nominal_url, setup.robot.true_url,
           RdacParams(), setup.trajectory, setup.make_uncertainty,
           setup.initial_error)
    scenario = load_scenario(scenarios_path() / "iiwa14_payload.yaml")
    nominal = load_plant(scenario.robot.nominal_model)
    n = nominal.num_velocities()
    initial = np.broadcast_to(scenario.initial_error or [0.0], (n,))
    yield ("iiwa14", scenario.robot.nominal_model, scenario.robot.true_model,
           scenario.gains.to_params(), make_trajectory(scenario, n),
           lambda: make_uncertainty(scenario, n), initial.copy())
    for name, write, trajectory in (
            ("light_arm", write_light_arm, LIGHT_ARM_TRAJECTORY),
            ("four_link", write_four_link_arm, FOUR_LINK_TRAJECTORY)):
        nominal_url, true_url = write(Path(folder) / name)
        n = trajectory.num_joints
        yield (name, nominal_url, true_url, STUDY_PARAMS, trajectory,
               lambda n=n: study_uncertainty(n), study_initial_error(n))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3600.0)
    parser.add_argument("--period", type=float, default=1e-3)
    parser.add_argument("--window", type=float, default=300.0)
    parser.add_argument("--paper-law", action="store_true")
    parser.add_argument("--remedy", default="true",
                        choices=("true", "dead_zone", "boundary_layer"))
    parser.add_argument("--robot", action="append",
                        choices=("two_link", "iiwa14", "light_arm",
                                 "four_link"))
    args = parser.parse_args(argv)
    remedy = (False if args.paper_law else
              True if args.remedy == "true" else args.remedy)
    settled_all = True
    with tempfile.TemporaryDirectory() as folder:
        for (name, nominal_url, true_url, params, trajectory,
             make_unc, initial_error) in _set_ups(folder):
            if args.robot and name not in args.robot:
                continue
            nominal = load_plant(nominal_url)
            check = check_sampling(
                nominal, params, args.period, trajectory,
                sampling_remedy=remedy, duration=60.0,
                true_plant=load_plant(true_url), uncertainty=make_unc())
            print(f"{name}: {check.summary()}", flush=True)
            controller = RobustAdaptiveController(
                nominal, params, sample_period=args.period,
                sampling_remedy=remedy)
            print(f"  sampling_remedy = {controller.sampling_remedy_mode}",
                  flush=True)
            start = time.process_time()
            log = simulate_closed_loop(
                true_url, controller, trajectory, duration=args.duration,
                uncertainty=make_unc(), initial_error=initial_error,
                log_period=0.01, error_cap=3.0)
            cpu = time.process_time() - start
            e = np.linalg.norm(log.e, axis=1)
            gains = log.diagnostics["adaptive_state"].max(axis=1)
            for k in range(int(np.ceil(log.t[-1] / args.window))):
                window = ((log.t >= k * args.window)
                          & (log.t < (k + 1) * args.window))
                if window.any():
                    print(f"  [{k * args.window:7.0f}, "
                          f"{(k + 1) * args.window:7.0f}) s  max ‖e‖ "
                          f"{e[window].max():.4f} rad  max bound "
                          f"{gains[window].max():.2f}", flush=True)
            third = log.t[-1] / 3.0
            first = gains[log.t <= third].max()
            last = gains[log.t >= 2.0 * third].max()
            early = e[log.t < args.window].max()
            late = e[log.t >= log.t[-1] - args.window].max()
            print(f"  max ‖e‖ first {args.window:g} s {early:.4f} rad, "
                  f"last {args.window:g} s {late:.4f} rad", flush=True)
            settled = not log.diverged and last <= 1.1 * first
            settled_all &= settled
            print(f"  {name}: {'settled' if settled else 'NOT settled'} "
                  f"(diverged: {log.diverged}; bounds {first:.2f} then "
                  f"{last:.2f}); {cpu:.0f} s of CPU for {log.t[-1]:.0f} s",
                  flush=True)
    return 0 if settled_all else 1


if __name__ == "__main__":
    sys.exit(main())
