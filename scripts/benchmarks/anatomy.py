"""Table 6, the anatomy of one continuous-law evaluation (iiwa 14): the
controller against its parts, Drake's InverseDynamics alone and twice, a
trivial Python leaf (the callback floor), the C++ part alone, and one
derivative evaluation of the IDC loop with and without a Python leaf."""

from __future__ import annotations

import gc
import statistics
import time

import numpy as np
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer, MatrixGain, Multiplexer

from rsdac_drake import (NominalFeedforwardTable, RobustAdaptiveController,
                         load_plant, make_idc)
from rsdac_drake.control.controller import undamped_context

from .runner import Table, demo_cases, loop_diagram


class _CallbackFloor(LeafSystem):
    """A trivial Python leaf: reads one input port, sets a constant output
    (what any Python system costs per evaluation, whatever it computes)."""

    def __init__(self, size, n):
        super().__init__()
        port = self.DeclareVectorInputPort("u", BasicVector(size))
        zero = np.zeros(n)

        def calc(context, output):
            port.Eval(context)
            output.SetFromVector(zero)
        self.DeclareVectorOutputPort("generalized_force", BasicVector(n),
                                     calc)


def _two_inverse_dynamics(nominal):
    """MatrixGain → Demux → 2 × InverseDynamics → Mux → MatrixGain: the
    online controller's nominal part without the rest."""
    n = nominal.num_velocities()
    builder = DiagramBuilder()
    rows = builder.AddSystem(MatrixGain(np.eye(5 * n)))
    builder.ExportInput(rows.get_input_port(), "u")
    split = builder.AddSystem(Demultiplexer([2 * n, 2 * n, n]))
    builder.Connect(rows.get_output_port(), split.get_input_port())
    stack = builder.AddSystem(Multiplexer([n, n]))
    for i in range(2):
        system = builder.AddSystem(InverseDynamics(
            nominal, plant_context=undamped_context(nominal)))
        builder.Connect(split.get_output_port(i),
                        system.get_input_port_estimated_state())
        builder.Connect(split.get_output_port(2),
                        system.get_input_port_desired_acceleration())
        builder.Connect(system.get_output_port(), stack.get_input_port(i))
    total = builder.AddSystem(MatrixGain(np.hstack([4.0 / 3.0 * np.eye(n),
                                                    -1.0 / 3.0 * np.eye(n)])))
    builder.Connect(stack.get_output_port(), total.get_input_port())
    builder.ExportOutput(total.get_output_port(), "generalized_force")
    return builder.Build()


def _idc_loop_derivatives(setup, params, nominal, python_leaf):
    """A function timing one derivative evaluation of the iiwa's IDC loop
    (true plant, Drake's IDC, the project's C++ trajectory source and T_u,
    no logger), with or without a trivial Python leaf reading the plant's
    state and adding zero to the torque: what one Python callback costs
    inside a closed loop, not alone."""
    n = nominal.num_velocities()
    diagram, plant = loop_diagram(
        setup, make_idc(nominal, params, setup.trajectory.eval(0.0)[0]),
        _CallbackFloor(2 * n, n) if python_leaf else None)
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q_d, v_d, _ = setup.trajectory.eval(0.5)
    plant.SetPositions(plant_context, q_d + 0.01)
    plant.SetVelocities(plant_context, v_d)
    x = context.get_continuous_state_vector().CopyToVector()

    def set_inputs(k):
        context.SetTimeAndContinuousState(0.5 + 1e-6 * k,
                                          x * (1.0 + 1e-9 * k))
    return set_inputs, lambda: diagram.EvalTimeDerivatives(context)


def anatomy_table(count, measured):
    """Where one evaluation of the continuous-law controller goes (iiwa, 7
    joints), everything interleaved in one run; costs with the input
    updates subtracted, medians over blocks of ``count`` calls."""
    setup, params = demo_cases()["iiwa14"]
    nominal = load_plant(setup.robot.nominal_url)
    n = nominal.num_velocities()
    feedforward = NominalFeedforwardTable.from_trajectory(
        nominal, setup.trajectory, np.linspace(0.0, 1.0, 1001))
    rng = np.random.default_rng(0)
    samples = [setup.trajectory.eval((k % 1000) * 1e-3)
               for k in range(count)]
    noise = 0.05 * rng.normal(0.0, 0.3, (count, 2 * n))
    controller_inputs = [
        (np.concatenate(s[:2]) + noise[k], np.concatenate(s[:2]), s[2])
        for k, s in enumerate(samples)]
    plain = [(rng.uniform(-1.0, 1.0, 2 * n), rng.uniform(-1.0, 1.0, n))
             for _ in range(count)]
    stacked = [(np.concatenate(u),) for u in controller_inputs]

    def case(system, values, port=None, inputs=None):
        context = system.CreateDefaultContext()
        inputs = inputs or [system.get_input_port(i)
                            for i in range(system.num_input_ports())]
        out = port(system, context) if port else (
            lambda o=system.GetOutputPort("generalized_force"): o.Eval(
                context))

        def set_inputs(k):
            context.SetTime((k % 1000) * 1e-3)
            for p, v in zip(inputs, values[k]):
                p.FixValue(context, v)
        return set_inputs, out

    def leaf_signals(system, context):
        leaf = system.robust_term
        sub = system.GetSubsystemContext(leaf, context)
        port = leaf.GetInputPort("signals")
        return lambda: port.Eval(sub)

    def leaf_law(system, context):
        leaf = system.robust_term
        sub = system.GetSubsystemContext(leaf, context)
        # Inputs cached (evaluated once per input change, untimed: the
        # overhead pass below runs the same call).
        return lambda: leaf._continuous_law(sub)

    idc = make_idc(nominal, params, setup.trajectory.eval(0.0)[0])
    ID = InverseDynamics(nominal, plant_context=undamped_context(nominal))
    online = RobustAdaptiveController(nominal, params)
    table = RobustAdaptiveController(nominal, params, feedforward=feedforward)
    ctrl_inputs = lambda c: [c.GetInputPort(name) for name in (
        "estimated_state", "desired_state", "desired_acceleration")]
    cases = {
        "Drake's IDC": case(idc, controller_inputs, inputs=ctrl_inputs(idc)),
        "one InverseDynamics": case(ID, plain),
        "two InverseDynamics (gain, demux, mux, gain)": case(
            _two_inverse_dynamics(nominal), stacked),
        "a trivial Python leaf (callback floor)": case(
            _CallbackFloor(5 * n, n), stacked),
        "RDAC, table": case(table, controller_inputs,
                            inputs=ctrl_inputs(table)),
        "RDAC, table: the C++ part alone (leaf's input)": case(
            table, controller_inputs, leaf_signals, ctrl_inputs(table)),
        "RDAC, online": case(online, controller_inputs,
                             inputs=ctrl_inputs(online)),
        "RDAC, online: the C++ part alone (leaf's input)": case(
            online, controller_inputs, leaf_signals, ctrl_inputs(online)),
        "IDC loop, one derivative evaluation (state update subtracted)":
            _idc_loop_derivatives(setup, params, nominal, False),
        "the same + a trivial Python leaf": _idc_loop_derivatives(
            setup, params, nominal, True),
    }
    blocks = {name: [] for name in cases}
    for _ in range(9):
        for name, (set_inputs, out) in cases.items():  # interleaved
            gc.collect()
            start = time.process_time()
            for k in range(count):
                set_inputs(k)
            overhead = time.process_time() - start
            start = time.process_time()
            for k in range(count):
                set_inputs(k)
                out()
            blocks[name].append(1e6 * (time.process_time() - start
                                       - overhead) / count)
    # The leaf's law alone, its inputs already evaluated (a Python call,
    # without the callback's own cost).
    for system, name in ((table, "RDAC, table"), (online, "RDAC, online")):
        set_inputs, law = case(system, controller_inputs, leaf_law,
                               ctrl_inputs(system))
        values = []
        for _ in range(9):
            set_inputs(0)
            law()
            start = time.process_time()
            for _ in range(count):
                law()
            values.append(1e6 * (time.process_time() - start) / count)
        blocks[f"{name}: the leaf's law, inputs cached"] = values
    table_out = Table("Anatomy of one continuous-law evaluation (iiwa 14)",
                       ["what", "µs per evaluation", "ratio to IDC"])
    costs = {name: statistics.median(v) for name, v in blocks.items()}
    idc_cost = costs["Drake's IDC"]
    for name, cost in costs.items():
        table_out.row(name, f"{cost:.1f}", f"{cost / idc_cost:.2f}")
        measured[f"anatomy: {name}"] = cost / idc_cost
    print(f"\n({len(online.GetSystems())} subsystems online, "
          f"{len(table.GetSystems())} with the table; one Python callback "
          "per evaluation; the leaf reads 2 input ports online, 1 with the "
          "table)", flush=True)
    return table_out
