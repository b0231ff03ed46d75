"""The continuous law's hot path: what RobustTerm reads per
evaluation, and the guard that keeps non-finite values away from Drake's
inverse dynamics (which abort the process on a non-finite state)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from rsdac_drake import (NominalFeedforwardTable, RdacParams,
                         RobustAdaptiveController, SinusoidalTrajectory)
from rsdac_drake.control.robust_term import CHECKED, GUARD, SIGNALS

INPUTS = ("estimated_state", "desired_state", "desired_acceleration")


def _fix(ctrl, context, x, x_d, a_d, t=0.3):
    context.SetTime(t)
    for name, value in zip(INPUTS, (x, x_d, a_d)):
        ctrl.GetInputPort(name).FixValue(context, np.asarray(value, float))


def _trajectory(n):
    return SinusoidalTrajectory(q0=np.linspace(-0.4, 0.4, n),
                                amplitude=np.full(n, 0.3),
                                frequency=np.linspace(0.2, 0.5, n))


class _CountingPort:
    """Wraps an InputPort and counts its evaluations."""

    def __init__(self, port):
        self._port = port
        self.count = 0

    def Eval(self, context):
        self.count += 1
        return self._port.Eval(context)


@pytest.mark.parametrize("robot", ["two_link", "iiwa"])
def test_guard_is_exactly_the_inverse_dynamics_inputs(robot, two_link, iiwa):
    plant = {"two_link": two_link, "iiwa": iiwa}[robot]
    n = plant.num_velocities()
    ctrl = RobustAdaptiveController(plant, RdacParams())
    context = ctrl.CreateDefaultContext()
    rng = np.random.default_rng(5)
    q_d, v_d, a_d = (rng.uniform(-1.0, 1.0, n) for _ in range(3))
    x_d = np.concatenate([q_d, v_d])
    _fix(ctrl, context, x_d + rng.uniform(-0.2, 0.2, 2 * n), x_d, a_d)
    leaf = ctrl.robust_term
    guard = leaf.GetInputPort(GUARD).Eval(
        ctrl.GetSubsystemContext(leaf, context))
    handed = []
    for name in ("inverse_dynamics_1", "inverse_dynamics_2"):
        system = ctrl.GetSubsystemByName(name)
        sub = ctrl.GetSubsystemContext(system, context)
        handed.append(system.get_input_port_estimated_state().Eval(sub))
        acceleration = system.get_input_port_desired_acceleration().Eval(sub)
    # Every value the inverse dynamics get is in the guard, bit for bit.
    np.testing.assert_array_equal(
        guard, np.concatenate(handed + [acceleration]))


def test_overflowing_error_signals_raise_instead_of_aborting():
    """Finite inputs whose difference overflows (e = q - q_d = inf): a
    check of the inputs' sum passes them, and Drake's inverse dynamics
    then abort the process. The guard raises a RuntimeError. Run in a
    child process, so that a regression aborts the child, not the
    suite."""
    script = textwrap.dedent("""
        import numpy as np
        from rsdac_drake import RdacParams, RobustAdaptiveController
        from rsdac_drake.sim.robots import get_robot, load_plant
        plant = load_plant(get_robot("two_link").nominal_url)
        ctrl = RobustAdaptiveController(plant, RdacParams())
        context = ctrl.CreateDefaultContext()
        ctrl.GetInputPort("estimated_state").FixValue(
            context, np.array([1e308, 0.0, 0.0, 0.0]))
        ctrl.GetInputPort("desired_state").FixValue(
            context, np.array([-1e308, 0.0, 0.0, 0.0]))
        ctrl.GetInputPort("desired_acceleration").FixValue(
            context, np.zeros(2))
        for name in ("generalized_force", "robust_torque"):
            try:
                ctrl.GetOutputPort(name).Eval(context)
            except RuntimeError as error:
                print("RAISED", error)
    """)
    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = os.pathsep.join(
        [root] + [p for p in [env.get("PYTHONPATH")] if p])
    result = subprocess.run([sys.executable, "-c", script], env=env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    raised = [line for line in result.stdout.splitlines()
              if line.startswith("RAISED")]
    assert len(raised) == 2 and all("overflowed" in r for r in raised)


@pytest.mark.parametrize("table", [False, True], ids=["online", "table"])
def test_hot_path_reads(two_link, table):
    """One port read per evaluation with the table, two online (guard,
    then signals); ``checked`` only to name a culprit, never on the hot
    path; one law evaluation serves the torque and the derivatives."""
    kwargs = {}
    if table:
        kwargs["feedforward"] = NominalFeedforwardTable.from_trajectory(
            two_link, _trajectory(2), np.linspace(0.0, 1.0, 11))
    ctrl = RobustAdaptiveController(two_link, RdacParams(), **kwargs)
    leaf = ctrl.robust_term
    ports = {}
    for attribute, name in (("_checked", CHECKED), ("_signals", SIGNALS),
                            ("_guard", GUARD)):
        if getattr(leaf, attribute) is not None:
            ports[name] = _CountingPort(getattr(leaf, attribute))
            setattr(leaf, attribute, ports[name])
    assert (GUARD in ports) == (not table)
    context = ctrl.CreateDefaultContext()
    rng = np.random.default_rng(6)
    evaluations = 5
    for k in range(evaluations):
        q_d, v_d, a_d = _trajectory(2).eval(0.1 * k)
        x_d = np.concatenate([q_d, v_d])
        _fix(ctrl, context, x_d + rng.uniform(-0.1, 0.1, 4), x_d, a_d,
             t=0.1 * k)
        ctrl.GetOutputPort("generalized_force").Eval(context)
        ctrl.EvalTimeDerivatives(context)
    assert ports[CHECKED].count == 0
    assert ports[SIGNALS].count == evaluations
    if not table:
        assert ports[GUARD].count == evaluations
    # A NaN is still named by its port, through the slow path.
    _fix(ctrl, context, [0.1, np.nan, 0.0, 0.0], np.zeros(4), np.zeros(2))
    with pytest.raises(RuntimeError, match="estimated_state"):
        ctrl.GetOutputPort("generalized_force").Eval(context)
    assert ports[CHECKED].count == 1
