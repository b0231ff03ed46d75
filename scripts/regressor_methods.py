#!/usr/bin/env python3
"""Two ways to get the regressor Y(q, v, a, b) from a MultibodyPlant, timed
(docs/comparison.md, Cost):

1. autodiff (what ``InertialParameterRegressor`` does): an AutoDiffXd plant
   whose context holds θ₀ seeded with the identity; three inverse-dynamics
   calls per evaluation;
2. symbolic: Drake's ``DecomposeLumpedParameters`` on the symbolic
   ¼[ID(q, v + b, 2a) − ID(q, v − b, −2a)] − τ_g(q), with the masses,
   centres of mass and unit inertias as symbolic parameters; then W(q, v, a,
   b) is evaluated numerically (``symbolic.Evaluate``) per evaluation.

    python scripts/regressor_methods.py [--timeout 300] [--evaluations 200]

The symbolic decomposition runs in a child process with a time limit (on
the iiwa it may not finish). Both methods are checked against the float
plant's M a + C(q, v) b + G at a random point. Times are wall-clock on a
shared machine: compare the two methods within one run.
"""

from __future__ import annotations

import argparse
import multiprocessing
import time

import numpy as np

from rsdac_drake.control.dynamics import ManipulatorDynamics
from rsdac_drake.baselines.regressor import InertialParameterRegressor
from rsdac_drake.sim.robots import get_robot, load_plant


def _point(n, seed=0):
    rng = np.random.default_rng(seed)
    return [rng.uniform(-1.0, 1.0, n) for _ in range(4)]


def autodiff_row(name, evaluations):
    plant = load_plant(get_robot(name).nominal_url)
    regressor = InertialParameterRegressor(plant)
    q, v, a, b = _point(plant.num_velocities())
    error = np.abs(regressor.model_torque(q, v, a, b, regressor.theta0)
                   - ManipulatorDynamics(plant).manipulator_torque(
                       q, v, b, a)).max()
    start = time.perf_counter()
    for _ in range(evaluations):
        regressor.calc(q, v, a, b)
    per = (time.perf_counter() - start) / evaluations
    start = time.perf_counter()
    dynamics = ManipulatorDynamics(plant)
    for _ in range(evaluations):
        dynamics.manipulator_torque(q, v, b, a)
    float_per = (time.perf_counter() - start) / evaluations
    return per, float_per, regressor.num_parameters, error


def _symbolic(name, evaluations, queue):
    from pydrake.multibody.tree import (MultibodyForces_,
                                        SpatialInertia_, UnitInertia_)
    from pydrake.symbolic import (DecomposeLumpedParameters, Evaluate,
                                  Expression, MakeVectorVariable, Variable)
    plant = load_plant(get_robot(name).nominal_url)
    n = plant.num_velocities()
    start = time.perf_counter()
    symbolic = plant.ToSymbolic()
    context = symbolic.CreateDefaultContext()
    q, v, a, b = (MakeVectorVariable(n, x) for x in "qvab")
    parameters, values = [], {}
    regressor = InertialParameterRegressor(plant)
    float_context = plant.CreateDefaultContext()
    for body_name in regressor.body_names:
        body = plant.GetBodyByName(body_name)
        M = body.CalcSpatialInertiaInBodyFrame(float_context)
        m = Variable(f"m_{body_name}")
        c = MakeVectorVariable(3, f"c_{body_name}")
        G = MakeVectorVariable(6, f"G_{body_name}")
        unit = M.get_unit_inertia()
        moments, products = unit.get_moments(), unit.get_products()
        for var, value in zip([m, *c, *G], [M.get_mass(), *M.get_com(),
                                            *moments, *products]):
            values[var] = value
        parameters += [m, *c, *G]
        symbolic.get_body(body.index()).SetSpatialInertiaInBodyFrame(
            context, SpatialInertia_[Expression](
                m, c, UnitInertia_[Expression](*G), True))
    forces = MultibodyForces_[Expression](symbolic)
    symbolic.SetPositions(context, q)
    symbolic.SetVelocities(context, v + b)
    plus = symbolic.CalcInverseDynamics(context, 2.0 * a, forces)
    symbolic.SetVelocities(context, v - b)
    minus = symbolic.CalcInverseDynamics(context, -2.0 * a, forces)
    tau = 0.25 * (plus - minus) - symbolic.CalcGravityGeneralizedForces(
        context)
    built = time.perf_counter() - start
    start = time.perf_counter()
    W, alpha, w0 = DecomposeLumpedParameters(tau, parameters)
    decomposed = time.perf_counter() - start
    point = _point(n)
    env = {var: value for vector, values_ in zip((q, v, a, b), point)
           for var, value in zip(vector, values_)}
    alpha0 = Evaluate(alpha, values).reshape(-1)
    start = time.perf_counter()
    for _ in range(evaluations):
        W_value = Evaluate(W, env)
    per = (time.perf_counter() - start) / evaluations
    torque = W_value @ alpha0 + Evaluate(w0, env).reshape(-1)
    qv, vv, av, bv = point
    error = np.abs(torque - ManipulatorDynamics(plant).manipulator_torque(
        qv, vv, bv, av)).max()
    queue.put((built, decomposed, per, len(alpha), error))


def symbolic_row(name, evaluations, timeout):
    queue = multiprocessing.Queue()
    child = multiprocessing.Process(target=_symbolic,
                                    args=(name, evaluations, queue))
    child.start()
    child.join(timeout)
    if child.is_alive():
        child.terminate()
        child.join()
        return None
    return queue.get() if not queue.empty() else None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timeout", type=float, default=300.0,
                        help="limit on the symbolic set-up (s)")
    parser.add_argument("--evaluations", type=int, default=200)
    args = parser.parse_args(argv)
    print("| robot | method | set-up (s) | parameters | ms per Y | "
          "per Y / float M a + C b + G | max error (N m) |")
    print("|---|---|---|---|---|---|---|")
    for name in ("two_link", "iiwa14"):
        per, float_per, p, error = autodiff_row(name, args.evaluations)
        print(f"| {name} | autodiff | – | {p} | {per * 1e3:.3f} | "
              f"{per / float_per:.1f} | {error:.1e} |", flush=True)
        result = symbolic_row(name, max(args.evaluations // 10, 5),
                              args.timeout)
        if result is None:
            print(f"| {name} | symbolic | > {args.timeout:g} (stopped) | – "
                  "| – | – | – |", flush=True)
        else:
            built, decomposed, sym_per, lumped, sym_error = result
            print(f"| {name} | symbolic | {built:.2f} + {decomposed:.2f} | "
                  f"{lumped} (base) | {sym_per * 1e3:.3f} | "
                  f"{sym_per / float_per:.1f} | {sym_error:.1e} |",
                  flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
