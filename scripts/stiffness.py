#!/usr/bin/env python3
"""Is the continuous RDAC loop's step count its stiffness?

Simulates the iiwa demo loop (4 s, RK3 at accuracy 1e-4, no logs, the same
diagram as ``simulate_closed_loop``: true plant, controller, trajectory
source, T_u) for the floor's controller (Drake's IDC) and RDAC, records
every step the integrator takes, and at instants along the run linearizes
the whole closed loop (central differences of the diagram's time
derivatives in every continuous state) to get the eigenvalues λ of its
Jacobian. For each instant it prints

- h_stab: the largest step for which RK3 is stable on every eigenvalue,
  |R(h λ)| ≤ 1 with R(z) = 1 + z + z²/2 + z³/6 (every explicit 3-stage
  third-order Runge-Kutta method, Drake's RK3 among them), searched along
  each eigenvalue's ray;
- the steps the integrator actually took around that instant (median).

Then the step count a stability-limited integrator needs, ∫ dt /
min(h_stab, h_max) with h_max the simulator's 10 ms maximum step, against
the steps taken, which state component owns RK3's error estimate (the
step is redone from its start state with the step size taken), and the same loop at looser accuracies (an
accuracy-limited loop takes fewer steps when the accuracy is loosened; a
stability-limited one does not).

    python scripts/stiffness.py [--duration 4] [--samples 40]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from rsdac_drake import load_plant
from rsdac_drake.sim.closed_loop import default_simulator_config
from rsdac_drake.sim.integrator_choice import EXPLICIT, with_scheme
from rsdac_drake.study.demo import iiwa_params, iiwa_setup

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchmarks.runner import loop_diagram, make  # noqa: E402


def rk3_stability_radius(lam: complex) -> float:
    """The largest h ≥ 0 with |R(h λ)| ≤ 1 for all steps up to h along the
    ray of λ (inf for λ = 0, for Re λ > 0 and for a ray that stays in the
    region)."""
    lam = complex(lam)
    if abs(lam) < 1e-12 or lam.real > 0.0:
        # No limit, or a growing mode (|R(h λ)| > 1 for every small h):
        # its growth is the physics, not the step's stability limit.
        return float("inf")

    def stable(h):
        z = h * lam
        return abs(1 + z + z * z / 2 + z ** 3 / 6) <= 1.0 + 1e-12

    lo, hi = 0.0, 1.0 / abs(lam)
    while stable(hi):
        hi *= 2.0
        if hi * abs(lam) > 10.0:
            return float("inf")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def build(kind, setup, params, nominal, duration):
    """The loop of ``simulate_closed_loop`` without its logger, with the
    benchmark's controller of ``kind`` (idc, rdac, rdac_table)."""
    controller = make(kind, nominal, params, setup, duration)
    diagram, plant = loop_diagram(setup, controller)
    return diagram, plant, controller


def run(kind, setup, params, nominal, duration, accuracy=1e-4,
        record=None):
    """Steps (t after each step) and, if ``record`` is a list of times,
    (t, continuous state) at the first step end past each of them."""
    diagram, plant, controller = build(kind, setup, params, nominal,
                                       duration)
    simulator = Simulator(diagram)
    # RK3's stability is what this script studies.
    config = with_scheme(default_simulator_config(), EXPLICIT)
    config.accuracy = accuracy
    ApplySimulatorConfig(config, simulator)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q_d0, v_d0, _ = setup.trajectory.eval(0.0)
    plant.SetPositions(plant_context, q_d0 + setup.initial_error)
    plant.SetVelocities(plant_context, v_d0)
    times, states = [], []
    pending = list(record or [])
    every = []

    def monitor(root):
        t = root.get_time()
        times.append(t)
        every.append(root.get_continuous_state_vector().CopyToVector())
        if pending and t >= pending[0]:
            pending.pop(0)
            states.append((t, root.get_continuous_state_vector()
                           .CopyToVector()))
        return EventStatus.Succeeded()
    simulator.set_monitor(monitor)
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    run.every = every
    return (diagram, plant, controller), context, np.array(times), states


def error_owners(diagram, plant, context, times, every, stride=3):
    """Which state component has the largest RK3 error estimate, step by
    step (every ``stride``-th step): Drake's RK3 step (Kutta's third-order
    method, error against the explicit midpoint) redone from the step's
    start state with the step size taken. Returns {label: share}."""
    c = context.Clone()

    def f(t, x):
        c.SetTime(t)
        c.SetContinuousState(x)
        return diagram.EvalTimeDerivatives(c).CopyToVector()
    nq = plant.num_positions()
    owners = {}
    starts = [0.0] + list(times)
    for k in range(1, len(every), stride):
        t0, x0, h = starts[k], every[k - 1], starts[k + 1] - starts[k]
        k0 = f(t0, x0)
        ka = f(t0 + h / 2, x0 + h / 2 * k0)
        kb = f(t0 + h, x0 - h * k0 + 2 * h * ka)
        error = np.abs(h * ka - h / 6 * (k0 + 4 * ka + kb))
        i = int(np.argmax(error))
        label = (f"q{i + 1}" if i < nq else f"q̇{i - nq + 1}" if i < 2 * nq
                 else "controller state")
        owners[label] = owners.get(label, 0) + 1
    total = sum(owners.values())
    return {label: count / total for label, count in
            sorted(owners.items(), key=lambda item: -item[1])}


def jacobian(diagram, context, t, x):
    """∂ẋ/∂x of the closed loop at (t, x), central differences."""
    c = context.Clone()
    c.SetTime(t)
    J = np.zeros((x.size, x.size))
    for j in range(x.size):
        h = 1e-6 * max(1.0, abs(x[j]))
        columns = []
        for sign in (1.0, -1.0):
            y = x.copy()
            y[j] += sign * h
            c.SetContinuousState(y)
            columns.append(diagram.EvalTimeDerivatives(c).CopyToVector())
        J[:, j] = (columns[0] - columns[1]) / (2.0 * h)
    return J


def predicted_pole(diagram, plant, controller, context, t, x, params):
    """-(k_a + g) / m_min: the sliding variable's pole under the gain
    T = -(k_a + g) e_s near the surface (M ė_s ≈ -(k_a + g) e_s), with g
    = φ̂_r²/(‖e_s‖ φ̂_r + ξ) + φ̂_u²/(‖e_s‖ φ̂_u + ξ) the robust term's gain
    (0 for IDC, whose k_a plays the same role) and m_min the true plant's
    smallest inertia eigenvalue M(q)."""
    c = context.Clone()
    c.SetTime(t)
    c.SetContinuousState(x)
    M = plant.CalcMassMatrix(plant.GetMyContextFromRoot(c))
    m_min = float(np.linalg.eigvalsh(M)[0])
    k_a = float(np.max(params.per_joint("k_a", plant.num_velocities())))
    if not controller.HasOutputPort("bound_estimates"):
        return -k_a / m_min
    sub = controller.GetMyContextFromRoot(c)
    phi = controller.GetOutputPort("bound_estimates").Eval(sub)
    e_s = np.linalg.norm(controller.GetOutputPort("sliding_variable")
                         .Eval(sub))
    xi = float(params.xi_alpha) * np.exp(-float(params.xi_beta) * t)
    g = sum(f * f / (e_s * f + xi) for f in phi)
    return -(k_a + g) / m_min


def analyse(kind, setup, params, nominal, duration, samples):
    instants = list(np.linspace(0.05, duration - 0.05, samples))
    (diagram, plant, controller), context, times, states = run(
        kind, setup, params, nominal, duration, record=instants)
    steps = np.diff(np.concatenate([[0.0], times]))
    rows = []
    for t, x in states:
        eig = np.linalg.eigvals(jacobian(diagram, context, t, x))
        radii = [rk3_stability_radius(lam) for lam in eig]
        i = int(np.argmin(radii))
        near = (times > t - 0.05) & (times <= t + 0.05)
        rows.append((t, eig[i], radii[i], float(np.median(steps[near])),
                     predicted_pole(diagram, plant, controller, context, t,
                                    x, params)))
    # Steps a stability-limited integrator needs: ∫ dt / min(h_stab,
    # h_max), h_stab interpolated between the instants (held at the ends),
    # h_max the simulator's maximum step (10 ms).
    grid = np.linspace(0.0, duration, 4001)
    h_stab = np.minimum(
        np.interp(grid, [r[0] for r in rows], [r[2] for r in rows]),
        default_simulator_config().max_step_size)
    trapezoid = getattr(np, "trapezoid", None) or np.trapz
    needed = float(trapezoid(1.0 / h_stab, grid))
    owners = error_owners(diagram, plant, context, times, run.every)
    return rows, times.size, needed, owners


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--samples", type=int, default=40)
    parser.add_argument("--kinds", nargs="+", default=["idc", "rdac_table",
                                                       "rdac"])
    parser.add_argument("--verbose", action="store_true")
    args = parser.parse_args(argv)
    setup, params = iiwa_setup(), iiwa_params()
    nominal = load_plant(setup.robot.nominal_url)
    print("| loop | steps taken | steps RK3's stability needs (∫ dt / "
          "min(h_stab, h_max)) | taken / needed | median h taken / h_stab | stiffest λ "
          "(1/s, median) | -(k_a + g)/m_min over λ (median) | steps at "
          "accuracy 1e-3 | at 1e-2 | largest error estimate (share of "
          "steps) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for kind in args.kinds:
        rows, taken, needed, owners = analyse(kind, setup, params, nominal,
                                      args.duration, args.samples)
        ratio = statistics.median(r[3] / r[2] for r in rows)
        lam = statistics.median(abs(r[1]) for r in rows)
        predicted = statistics.median(r[4].real / r[1].real for r in rows)
        looser = [run(kind, setup, params, nominal, args.duration,
                      accuracy)[2].size for accuracy in (1e-3, 1e-2)]
        print(f"| {kind} | {taken} | {needed:.0f} | {taken / needed:.2f} | "
              f"{ratio:.2f} | {lam:.0f} | {predicted:.2f} | {looser[0]} | "
              f"{looser[1]} | " + ", ".join(
                  f"{label} {100 * share:.0f} %" for label, share in
                  owners.items()) + " |",
              flush=True)
        if args.verbose:
            for t, lam_i, h, h_taken, pole in rows:
                print(f"    t = {t:.2f}: stiffest λ = {lam_i:.1f}, "
                      f"h_stab = {1e3 * h:.2f} ms, h taken = "
                      f"{1e3 * h_taken:.2f} ms, -(k_a + g)/m_min = "
                      f"{pole:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
