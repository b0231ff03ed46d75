"""Table 7, the sampled controller on the 1 kHz discrete plant (iiwa
14): online and with the table, the remedy on and off, against the IDC
loop, the callback floor (C++ inverse dynamics held by one trivial Python
update per sample) and the loop with the Coulomb block's constant state
kept; then the default remedy's ratios to its targets (to the paper's
sampled law per sample, online and with the table; the table loop to the
IDC loop), from the same runs; then the pieces of one sample timed
alone."""

from __future__ import annotations

import gc
import statistics

import numpy as np
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import (BasicVector, DiagramBuilder,
                                       DiscreteStateIndex, LeafSystem)
from pydrake.systems.primitives import MatrixGain, Multiplexer

from rsdac_drake import (NominalFeedforwardTable, RobustAdaptiveController,
                         UnstructuredUncertainty, load_plant, make_idc,
                         simulate_closed_loop)
from rsdac_drake.baselines.classical import matched_idc_gains
from rsdac_drake.control.dynamics import ManipulatorDynamics
from rsdac_drake.control.law import chatter_dead_zone, sampled_robust_torque
from rsdac_drake.control.robust_term import symmetric_eigen

from .runner import (LOG_PERIOD, Result, Table, best_per_call,
                     demo_cases, rms_second_half)


class _Hold(LeafSystem):
    """One periodic Python update that copies its input into a discrete
    state, exported by a C++ state output port: the least a sampled Python
    controller costs."""

    def __init__(self, n, period):
        super().__init__()
        self._u = self.DeclareVectorInputPort("u", BasicVector(n))
        self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("y", DiscreteStateIndex(0))

    def _update(self, context, discrete_state):
        discrete_state.get_mutable_vector(0).SetFromVector(
            self._u.Eval(context))


def _callback_floor(nominal, params, q_ref, period=1e-3):
    """The callback floor: Drake's (stateless) C++ InverseDynamics with
    IDC's gains, a_ref = q̈_d - k_p e - k_d ė, held by one trivial Python
    update per sample. It tracks like IDC (so the plant costs the same) and
    has no continuous state (so the simulator integrates nothing), like the
    sampled RDAC."""
    n = nominal.num_velocities()
    kp, kd = matched_idc_gains(nominal, params, q_ref)
    builder = DiagramBuilder()
    inputs = builder.AddSystem(Multiplexer([2 * n, 2 * n, n]))
    I = np.eye(n)
    gain = builder.AddSystem(MatrixGain(np.hstack(
        [-np.diag(kp), -np.diag(kd), np.diag(kp), np.diag(kd), I])))
    inverse = builder.AddSystem(InverseDynamics(nominal))
    hold = builder.AddSystem(_Hold(n, period))
    for i, name in enumerate(("estimated_state", "desired_state",
                              "desired_acceleration")):
        builder.ExportInput(inputs.get_input_port(i), name)
    builder.Connect(inputs.get_output_port(), gain.get_input_port())
    builder.ConnectInput("estimated_state",
                         inverse.get_input_port_estimated_state())
    builder.Connect(gain.get_output_port(),
                    inverse.get_input_port_desired_acceleration())
    builder.Connect(inverse.get_output_port_generalized_force(),
                    hold.get_input_port())
    builder.ExportOutput(hold.get_output_port(), "generalized_force")
    return builder.Build()


class _CoulombStateKept(UnstructuredUncertainty):
    """The demo's T_u keeping the Coulomb block's constant state even where
    simulate_closed_loop would drop it (the loop as it was before)."""

    def without_coulomb_state(self):
        return self


def sampled_discrete_table(reps, duration, measured):
    """The sampled RDAC (1 kHz) on the iiwa's 1 kHz discrete plant, logs
    every 10 ms: per sample against the project's IDC loop and the
    callback floor."""
    setup, params = demo_cases()["iiwa14"]
    nominal = load_plant(setup.robot.nominal_url)
    n = nominal.num_velocities()
    table = NominalFeedforwardTable.from_trajectory(
        nominal, setup.trajectory, np.linspace(0.0, duration,
                                               int(duration * 1000) + 1))

    def rdac(**kwargs):
        return lambda: RobustAdaptiveController(nominal, params,
                                                sample_period=1e-3, **kwargs)

    def kept():
        return _CoulombStateKept(
            n, viscous=setup.viscous, coulomb=setup.coulomb,
            disturbance=setup.make_uncertainty().disturbance)
    variants = {
        "IDC loop (Drake's IDC, continuous PID state)": (
            lambda: make_idc(nominal, params, setup.trajectory.eval(0.0)[0]),
            None),
        "callback floor (C++ inverse dynamics held by a trivial Python "
        "update)": (lambda: _callback_floor(
            nominal, params, setup.trajectory.eval(0.0)[0]), None),
        "RDAC sampled, online, remedy (default)": (rdac(), None),
        "RDAC sampled, online, paper's law": (
            rdac(sampling_remedy=False), None),
        "RDAC sampled, table, remedy": (rdac(feedforward=table), None),
        "RDAC sampled, table, paper's law": (
            rdac(feedforward=table, sampling_remedy=False), None),
        "RDAC sampled, online, remedy, Coulomb state kept": (rdac(), kept),
    }
    results = {name: [] for name in variants}
    for _ in range(reps):
        for name, (make, uncertainty) in variants.items():  # interleaved
            gc.collect()
            log = simulate_closed_loop(
                setup.robot.true_url, make(), setup.trajectory,
                duration=duration, time_step=1e-3,
                uncertainty=(uncertainty or setup.make_uncertainty)(),
                initial_error=setup.initial_error, log_period=LOG_PERIOD)
            results[name].append(Result(
                log.cpu_time, log.num_steps, log.num_derivative_evaluations,
                rms_second_half(log, duration)))
    table_ = Table("Sampled controller on the 1 kHz discrete plant (iiwa "
                    "14, logs every 10 ms)",
                    ["loop", "CPU (s, median)", "ratio to IDC loop",
                     "µs per sample", "derivative evals",
                     "RMS ‖e‖, 2nd half (rad)"])
    idc = statistics.median(
        r.cpu for r in results["IDC loop (Drake's IDC, continuous PID "
                               "state)"])
    for name, runs in results.items():
        cpu = statistics.median(r.cpu for r in runs)
        first = runs[0]
        table_.row(name, f"{cpu:.3f}", f"{cpu / idc:.2f}",
                   f"{1e6 * cpu / first.steps:.0f}",
                   first.derivative_evaluations, f"{first.rms:.2e}")
        measured[f"sampled discrete: {name}"] = cpu / idc
    default_ratios_table(results, measured)
    sample_pieces_table(setup, params, nominal)
    return table_


DEFAULT_RATIOS = {
    # key in ``measured``: (loop, reference loop, target)
    "sampled default / paper's law, online": (
        "RDAC sampled, online, remedy (default)",
        "RDAC sampled, online, paper's law", 1.15),
    "sampled default / paper's law, table": (
        "RDAC sampled, table, remedy", "RDAC sampled, table, paper's law",
        1.15),
    "sampled default, table / IDC loop": (
        "RDAC sampled, table, remedy",
        "IDC loop (Drake's IDC, continuous PID state)", 1.0),
}
"""The default remedy's targets: its cost per sample against the paper's
sampled law (online and with the table), and its 1 kHz loop with the
table against the IDC loop; every loop runs the same 1 kHz samples, so a
ratio of CPU times is a ratio per sample."""


def default_ratios_table(results, measured):
    """The ratios of :data:`DEFAULT_RATIOS`, medians of the runs of
    :func:`sampled_discrete_table` (interleaved, so under the same
    load)."""
    table = Table("The sampled default against its targets (same runs)",
                  ["ratio", "measured", "target", "met"])
    for key, (loop, reference, target) in DEFAULT_RATIOS.items():
        ratio = (statistics.median(r.cpu for r in results[loop])
                 / statistics.median(r.cpu for r in results[reference]))
        measured[key] = ratio
        table.row(key, f"{ratio:.2f}", f"≤ {target:g}",
                  "yes" if ratio <= target else "no")
    return table


def sample_pieces_table(setup, params, nominal):
    """The pieces of one sample of the sampled RDAC (iiwa 14, online,
    remedy on), each timed alone in this process: the best of 5 blocks of
    2000 calls, inputs changed before every call where a cache would
    otherwise answer (the cost of changing them subtracted). The update
    callback is the sum of the rest, plus the law's own Python (eq. 9's
    gain, φ̂, the drive and the checks) and the writes of the held values
    and of [â, b̂]."""
    n = nominal.num_velocities()
    controller = RobustAdaptiveController(nominal, params,
                                          sample_period=1e-3)
    context = controller.CreateDefaultContext()
    leaf = controller.robust_term
    leaf_context = leaf.GetMyContextFromRoot(context)
    ports = [controller.GetInputPort(name) for name in (
        "estimated_state", "desired_state", "desired_acceleration")]
    rng = np.random.default_rng(0)
    samples = []
    for k in range(100):
        q_d, v_d, a_d = setup.trajectory.eval(1e-3 * k)
        x_d = np.concatenate([q_d, v_d])
        samples.append((1e-3 * k, x_d + rng.normal(0.0, 0.01, 2 * n), x_d,
                        a_d))
    # Bounds as the demo's run has them (the remedy raises ξ).
    controller.set_adaptive_state(context, [8.0, 4.0, 1.0], [8.0, 4.0, 1.0])

    update = leaf.AllocateDiscreteVariables()

    def set_inputs(k):
        t, x, x_d, a_d = samples[k % 100]
        context.SetTime(t)
        for port, value in zip(ports, (x, x_d, a_d)):
            port.FixValue(context, value)
        # As the simulator does before an update handler: its output
        # starts as the current discrete state.
        update.SetFrom(leaf_context.get_discrete_state())
    checked, signals = (leaf.GetInputPort(name) for name in ("checked",
                                                             "signals"))
    dynamics = ManipulatorDynamics(nominal)
    M0 = dynamics.mass_matrix(samples[0][2][:n])
    eigen = np.linalg.eigh(M0)
    set_inputs(0)
    e_s = np.array(controller.GetOutputPort("sliding_variable").Eval(context))
    e_s = e_s + 0.01
    change = best_per_call(set_inputs)
    e_s_list, previous = e_s.tolist(), (e_s - 0.004).tolist()
    R = [1.0, 0.01, 1e-4, 1.0, 0.01, 1e-4, 1e-6][:leaf.num_adaptive_states]
    omega = [params.omega_r] * 3 + [params.omega_u] * (len(R) - 3)
    pieces = {
        # The leaf's own update callback, as the simulator calls it (the
        # System's EvalUniquePeriodicDiscreteUpdate from Python would add
        # the allocation and copy of a whole DiscreteValues, which the
        # simulator does not pay).
        "the update callback (RobustTerm._sample), inputs changed":
            lambda k: (set_inputs(k), leaf._sample(leaf_context, update)),
        "the inputs and the C++ blocks (checked, signals), inputs changed":
            lambda k: (set_inputs(k), checked.Eval(leaf_context),
                       signals.Eval(leaf_context)),
        "the dead zone (chatter_dead_zone, Python floats)":
            lambda k: chatter_dead_zone(e_s_list, previous, 12.0, 12.0, R,
                                        omega),
        "M₀(q_d) through ManipulatorDynamics (SetPositions, "
        "CalcMassMatrix)": lambda k: dynamics.mass_matrix(
            samples[k % 100][2][:n]),
        "np.linalg.eigh(M₀)": lambda k: np.linalg.eigh(M0),
        "symmetric_eigen(M₀) (LAPACK dsyev)": lambda k: symmetric_eigen(M0),
        "np.linalg.eigvalsh(M₀)": lambda k: np.linalg.eigvalsh(M0),
        "symmetric_eigen(M₀, vectors=False)":
            lambda k: symmetric_eigen(M0, False),
        "sampled_robust_torque, decomposition given": lambda k:
            sampled_robust_torque(12.0, 12.0, e_s, float(np.linalg.norm(
                e_s)), params.xi_alpha, 1e-3, 50.0, None, 1.0, eigen=eigen),
    }
    table = Table("One sample's pieces (iiwa 14, online, remedy; best of "
                   "5 blocks)", ["piece", "µs per call"])
    for name, function in pieces.items():
        cost = best_per_call(function)
        if "inputs changed" in name:
            cost -= change
        table.row(name, f"{cost:.1f}")
    return table
