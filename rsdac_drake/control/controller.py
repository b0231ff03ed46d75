"""The robust decentralized adaptive controller (RDAC) as a Drake Diagram.

Like Drake's own ``InverseDynamicsController``, the controller is a Diagram
of C++ blocks (the error signals, the nominal torque T^n) around one lean
Python system, :class:`~rsdac_drake.control.robust_term.RobustTerm`, for the robust
adaptive term T^r and its adaptive state. docs/theory.md ("Where the law is
evaluated") draws the diagram.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (ForceElementIndex,
                                    UniformGravityFieldElement)
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import (BasicVector, Diagram, DiagramBuilder,
                                       LeafSystem)
from pydrake.systems.primitives import (Demultiplexer, LinearSystem,
                                        MatrixGain, Multiplexer)

from .dynamics import declare_dynamics_scratch
from .feedforward import NominalFeedforwardTable
from .law import sampling_remedy_mode
from .params import RdacParams
from .model_checks import check_model
from .plant_facts import inertia_floor_of
from .robust_term import (APPLIED_TORQUE, CHECKED, CHECKED_INPUTS,
                          DIAGNOSTICS, GUARD, HELD_SAMPLE, SIGNALS,
                          TORQUE_AND_DRIVE, RobustTerm, inertia_on_grid,
                          reads_sample_inertia, table_inertia_floor)


def check_nominal_plant(plant, who: str) -> None:
    """Raises ValueError unless ``plant`` is a finalized, fully actuated float
    MultibodyPlant with nq == nv, saying why ``who`` needs that (the model's
    own rules: :func:`~rsdac_drake.sim.robots.check_model`, a ModelError)."""
    if not isinstance(plant, MultibodyPlant):
        raise ValueError(
            f"{who}: nominal_plant must be a MultibodyPlant (float); got "
            f"{type(plant).__name__}")
    if not plant.is_finalized():
        raise ValueError(
            f"{who}: nominal_plant is not finalized; call "
            "nominal_plant.Finalize() before building the controller (its "
            "M₀, C₀, G₀ need the finished model)")
    check_model(plant, f"{who}: nominal_plant")
    nv = plant.num_velocities()
    B = np.asarray(plant.MakeActuationMatrix(), dtype=float)
    if B.shape != (nv, nv) or np.linalg.matrix_rank(B) != nv:
        raise ValueError(
            f"{who}: nominal_plant's actuation matrix (shape {B.shape}) is "
            "not square and invertible; the controller needs one actuator "
            "per joint to map generalized forces to actuation")


def eval_finite_inputs(who: str, context, ports) -> list:
    """The values of ``ports`` in ``context``; RuntimeError names the first
    port with a NaN or inf (one cheap test on the hot path, the slow one
    only to name the culprit)."""
    values = [port.Eval(context) for port in ports]
    if not math.isfinite(sum(value.sum() for value in values)):
        for port, value in zip(ports, values):
            if not np.all(np.isfinite(value)):
                raise RuntimeError(
                    f"{who}: input port '{port.get_name()}' has a non-finite "
                    f"value {value}; check the system that drives it (no "
                    "torque is computed from NaN or inf)")
    return values


def actuation_inverse(plant: MultibodyPlant):
    """B⁻¹, which maps a generalized force to actuation; None when B = I
    (the usual case: then actuation is the generalized force itself)."""
    n = plant.num_velocities()
    B = np.asarray(plant.MakeActuationMatrix(), dtype=float)
    return None if np.array_equal(B, np.eye(n)) else np.linalg.inv(B)


class ControllerPorts:
    """Drake-style accessors of the ports a controller shares with Drake's
    InverseDynamicsController (set ``_estimated_state``, ``_desired_state``,
    ``_desired_acceleration``, ``_generalized_force``, ``_actuation``)."""

    def get_input_port_estimated_state(self):
        return self._estimated_state

    def get_input_port_desired_state(self):
        return self._desired_state

    def get_input_port_desired_acceleration(self):
        return self._desired_acceleration

    def get_output_port_generalized_force(self):
        return self._generalized_force

    def get_output_port_actuation(self):
        return self._actuation


def undamped_context(plant: MultibodyPlant):
    """A default context of ``plant`` with every joint's damping set to 0.

    Drake's ``InverseDynamics`` adds the plant's force elements, joint
    damping included (+D v); the paper's T^n has no damping term, so the
    controller's inverse dynamics run in this context."""
    context = plant.CreateDefaultContext()
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities() > 0:
            joint.SetDampingVector(context, np.zeros(joint.num_velocities()))
    return context


def only_gravity_force_elements(plant: MultibodyPlant) -> bool:
    """True if the plant's only force element is its uniform gravity field,
    so that ``InverseDynamics`` in :func:`undamped_context` computes exactly
    M(q) a + C(q, v) v + G(q)."""
    return plant.num_force_elements() == 1 and isinstance(
        plant.get_force_element(ForceElementIndex(0)),
        UniformGravityFieldElement)


class _ModelTorque(LeafSystem):
    """M₀(q_d) ë_r + C₀(q_d, q̇_d) ė_r + G₀(q_d) from ManipulatorDynamics
    (Python), for a nominal plant with force elements other than gravity
    (springs, bushings, ...), which Drake's ``InverseDynamics`` would add
    and the paper's model does not have. Input [q_d, q̇_d, ë_r, ė_r]."""

    def __init__(self, plant: MultibodyPlant):
        super().__init__()
        self.set_name("nominal_model_torque")
        n = plant.num_velocities()
        self._n = n
        self._input = self.DeclareVectorInputPort("u", BasicVector(4 * n))
        # One plant context per controller context (deep-copied on Clone).
        self._dynamics = declare_dynamics_scratch(
            self, plant, "the nominal plant's context")
        self.DeclareVectorOutputPort("y", BasicVector(n), self._calc)

    def _calc(self, context, output):
        n = self._n
        u = self._input.Eval(context)
        dynamics = self._dynamics.Eval(context)
        output.SetFromVector(dynamics.manipulator_torque(
            u[:n], u[n:2 * n], u[3 * n:], u[2 * n:3 * n]))


# The polarization identity of docs/theory.md: with ID(q, w, a) = M(q) a +
# C(q, w) w + G(q), M a + C(q, v) y + G = c₁ ID(q, v + s y, a) + c₂ ID(q,
# r v + u y, a) for r = 2: c₁ = 4/3, c₂ = -1/3, s = 3/16, u = -3/8.
_C1, _C2, _S, _U = 4.0 / 3.0, -1.0 / 3.0, 3.0 / 16.0, -3.0 / 8.0
_R = 2.0

OUTPUTS = ("generalized_force", "actuation") + DIAGNOSTICS + (
    "adaptive_state",)


def _checked_arguments(who, nominal_plant, params, feedforward,
                       sample_period, computation_delay, effort_limits):
    """The controller's arguments checked (ValueError says which and why):
    n, the sample period as a float (or None) and the effort limits as an
    array (or None)."""
    if not isinstance(params, RdacParams):
        raise ValueError(f"{who}: params must be an RdacParams; got "
                         f"{type(params).__name__}")
    params.validate()
    check_nominal_plant(nominal_plant, who)
    n = nominal_plant.num_velocities()
    if feedforward is not None:
        if not isinstance(feedforward, NominalFeedforwardTable):
            raise ValueError(
                f"{who}: feedforward must be a NominalFeedforwardTable; "
                f"got {type(feedforward).__name__}")
        if feedforward.num_joints != n:
            raise ValueError(
                f"{who}: the feedforward table has "
                f"{feedforward.num_joints} joints, the plant {n}")
    if sample_period is not None:
        h = sample_period
        if (isinstance(h, bool) or not isinstance(h, (int, float))
                or not np.isfinite(h) or h <= 0.0):
            raise ValueError(
                f"{who}: sample_period must be a finite number > 0 "
                f"(seconds) or None for the continuous law; got {h!r}")
        sample_period = float(h)
    elif computation_delay:
        raise ValueError(
            f"{who}: computation_delay=True needs a sample_period (a "
            "one-sample delay is defined for the sampled controller)")
    if effort_limits is not None:
        limits = np.asarray(effort_limits, dtype=float).reshape(-1)
        if limits.shape != (n,) or not np.all(limits > 0.0):
            raise ValueError(
                f"{who}: effort_limits must be {n} values > 0 (N m or "
                f"N; inf where a joint has none); got {effort_limits!r}")
        effort_limits = limits
    return n, sample_period, effort_limits


class _ErrorSignals:
    """The linear signals as rows over the blocks of the differences
    d = [e, ė, q_d, q̇_d, q̈_d] (n × 5n each): e, ė, e_s = ė + μ e, q_d,
    q̇_d (``v_d``), ė_r = q̇_d - μ e, ë_r = q̈_d - μ ė."""

    def __init__(self, n: int, mu):
        I, Z, Mu = np.eye(n), np.zeros((n, n)), np.diag(mu)
        self.n = n
        self.e = np.hstack([I, Z, Z, Z, Z])
        self.e_dot = np.hstack([Z, I, Z, Z, Z])
        self.e_s = self.e_dot + Mu @ self.e
        self.q_d = np.hstack([Z, Z, I, Z, Z])
        self.v_d = np.hstack([Z, Z, Z, I, Z])
        a_d = np.hstack([Z, Z, Z, Z, I])
        self.e_r_dot = self.v_d - Mu @ self.e
        self.e_r_ddot = a_d - Mu @ self.e_dot


def _add_nominal_model(builder, nominal_plant, feedforward,
                       s: _ErrorSignals):
    """Adds the systems of M₀ ë_r + C₀ ė_r + G₀: the feedforward table's
    affine system, the two inverse dynamics of the polarization identity,
    or ``_ModelTorque``. Returns (the systems, the input ports each row
    block feeds, the row blocks over d)."""
    if feedforward is not None:
        model = [builder.AddSystem(feedforward.affine_system())]
        model[0].set_name("nominal_feedforward_table")
        model_inputs = [[model[0].get_input_port()]]
        rows = [np.vstack([s.e_r_ddot, s.e_r_dot])]
    elif only_gravity_force_elements(nominal_plant):
        # T_model = c₁ ID(q_d, w₁, ë_r) + c₂ ID(q_d, w₂, ë_r).
        context = undamped_context(nominal_plant)
        model = [builder.AddSystem(InverseDynamics(
            nominal_plant, plant_context=context)) for _ in range(2)]
        for i, system in enumerate(model):
            system.set_name(f"inverse_dynamics_{i + 1}")
        rows = [np.vstack([s.q_d, s.v_d + _S * s.e_r_dot]),
                np.vstack([s.q_d, _R * s.v_d + _U * s.e_r_dot]),
                s.e_r_ddot]
        model_inputs = [[model[0].get_input_port_estimated_state()],
                        [model[1].get_input_port_estimated_state()],
                        [model[0].get_input_port_desired_acceleration(),
                         model[1].get_input_port_desired_acceleration()]]
    else:
        model = [builder.AddSystem(_ModelTorque(nominal_plant))]
        model_inputs = [[model[0].get_input_port()]]
        rows = [np.vstack([s.q_d, s.v_d, s.e_r_ddot, s.e_r_dot])]
    return model, model_inputs, rows


def _add_adaptation(builder, params: RdacParams, n: int, leaf):
    """The continuous law's ĝ = [â, b̂]: a C++ LinearSystem,
    dĝ/dt = -Γω ĝ + Γ (R ‖e_s‖) (eqs. 7, 8), driven by the leaf's
    [T, R ‖e_s‖] (the columns of T weighted 0)."""
    m = leaf.num_adaptive_states
    gamma = np.concatenate([params.gamma_r(), params.gamma_u()])
    omega = np.concatenate([np.full(3, float(params.omega_r)),
                            np.full(m - 3, float(params.omega_u))])
    adaptation = builder.AddSystem(LinearSystem(
        A=np.diag(-gamma * omega),
        B=np.hstack([np.zeros((m, n)), np.diag(gamma)]),
        C=np.eye(m), D=np.zeros((m, n + m))))
    adaptation.set_name("adaptation")
    adaptation.configure_default_state(leaf.initial_state)
    return adaptation


def _connect_law_inputs(builder, leaf, s: _ErrorSignals, k_a, model,
                        model_inputs, rows, adaptation, *, guard: bool):
    """The C++ blocks from the controller's inputs to the leaf's: the
    stacked inputs (``checked``), the differences d, the model's inputs
    (and the leaf's ``guard`` when ``guard``), and [T^n, e_s, e, ė, (ĝ)]
    (``signals``; ĝ from ``adaptation`` for the continuous law)."""
    n = s.n
    # The inputs, stacked: u = [q, q̇, q_d, q̇_d, q̈_d] (5n), which the
    # leaf checks (or, online and continuous, reads to name a culprit).
    inputs = builder.AddSystem(Multiplexer([2 * n, 2 * n, n]))
    inputs.set_name("inputs")
    for i, name in enumerate(CHECKED_INPUTS):
        builder.ExportInput(inputs.get_input_port(i), name)
    builder.Connect(inputs.get_output_port(), leaf.GetInputPort(CHECKED))

    # The differences first, exactly (as a subtraction rounds them):
    # d = [e, ė, q_d, q̇_d, q̈_d]. So x = x_d gives e = ė = 0 and e_s
    # exactly 0, as the law's ξ = 0 case needs.
    D = np.eye(5 * n)
    D[:2 * n, 2 * n:4 * n] = -np.eye(2 * n)
    differences = builder.AddSystem(MatrixGain(D))
    differences.set_name("differences")
    builder.Connect(inputs.get_output_port(),
                    differences.get_input_port())

    # The model's inputs from d: one MatrixGain, split only when the
    # model has several input ports (the two inverse dynamics).
    model_signals = builder.AddSystem(MatrixGain(np.vstack(rows)))
    model_signals.set_name("model_inputs")
    builder.Connect(differences.get_output_port(),
                    model_signals.get_input_port())
    if guard:
        builder.Connect(model_signals.get_output_port(),
                        leaf.GetInputPort(GUARD))
    if len(rows) == 1:
        sources = [model_signals.get_output_port()]
    else:
        split = builder.AddSystem(Demultiplexer(
            [block.shape[0] for block in rows]))
        split.set_name("split")
        builder.Connect(model_signals.get_output_port(),
                        split.get_input_port())
        sources = [split.get_output_port(i) for i in range(len(rows))]
    for source, ports in zip(sources, model_inputs):
        for port in ports:
            builder.Connect(source, port)

    # [T^n, e_s, e, ė, (ĝ)] = gain · [model outputs..., d, (ĝ)].
    weights = [_C1, _C2] if len(model) == 2 else [1.0]
    k = len(model)
    g = 0 if adaptation is None else leaf.num_adaptive_states
    stack = builder.AddSystem(Multiplexer(
        [n] * k + [5 * n] + ([g] if g else [])))
    stack.set_name("stack")
    for i, system in enumerate(model):
        builder.Connect(system.get_output_port(0), stack.get_input_port(i))
    builder.Connect(differences.get_output_port(),
                    stack.get_input_port(k))
    if g:
        builder.Connect(adaptation.get_output_port(),
                        stack.get_input_port(k + 1))
    gain = np.zeros((4 * n + g, (k + 5) * n + g))
    for i, w in enumerate(weights):
        gain[:n, i * n:(i + 1) * n] = w * np.eye(n)
    gain[:n, k * n:(k + 5) * n] = -np.diag(k_a) @ s.e_s
    gain[n:4 * n, k * n:(k + 5) * n] = np.vstack([s.e_s, s.e, s.e_dot])
    gain[4 * n:, (k + 5) * n:] = np.eye(g)
    law_inputs = builder.AddSystem(MatrixGain(gain))
    law_inputs.set_name("nominal_torque_and_signals")
    builder.Connect(stack.get_output_port(), law_inputs.get_input_port())
    builder.Connect(law_inputs.get_output_port(),
                    leaf.GetInputPort(SIGNALS))


def _export_torque(builder, T, B_inv) -> None:
    """Exports T as ``generalized_force`` and B⁻¹ T as ``actuation`` (T
    itself when B = I)."""
    builder.ExportOutput(T, "generalized_force")
    if B_inv is None:
        builder.ExportOutput(T, "actuation")
        return
    actuation = builder.AddSystem(MatrixGain(B_inv))
    actuation.set_name("actuation")
    builder.Connect(T, actuation.get_input_port())
    builder.ExportOutput(actuation.get_output_port(), "actuation")


def _export_sampled_outputs(builder, leaf, n: int, B_inv,
                            computation_delay) -> None:
    """The sampled law's outputs: the held group [T, T^n, T^r, e_s, φ̂]
    split by a C++ Demultiplexer (reading an output runs no Python), T
    from the applied-torque state with ``computation_delay``."""
    held = builder.AddSystem(Demultiplexer([n, n, n, n, 2]))
    held.set_name("held_sample")
    builder.Connect(leaf.GetOutputPort(HELD_SAMPLE), held.get_input_port())
    T = (leaf.GetOutputPort(APPLIED_TORQUE) if computation_delay
         else held.get_output_port(0))
    _export_torque(builder, T, B_inv)
    held_rows = {"nominal_torque": 1, "robust_torque": 2,
                 "sliding_variable": 3, "bound_estimates": 4}
    for name in DIAGNOSTICS:
        builder.ExportOutput(held.get_output_port(held_rows[name]), name)
    builder.ExportOutput(leaf.GetOutputPort("adaptive_state"),
                         "adaptive_state")


def _export_continuous_outputs(builder, leaf, adaptation, n: int,
                               B_inv) -> None:
    """The continuous law's outputs: T from the leaf's [T, R ‖e_s‖] (which
    also drives ``adaptation``), the leaf's diagnostics, and [â, b̂] from
    ``adaptation``."""
    m = leaf.num_adaptive_states
    both = leaf.GetOutputPort(TORQUE_AND_DRIVE)
    builder.Connect(both, adaptation.get_input_port())
    torque = builder.AddSystem(Demultiplexer([n, m]))
    torque.set_name("torque_and_drive")
    builder.Connect(both, torque.get_input_port())
    _export_torque(builder, torque.get_output_port(0), B_inv)
    for name in DIAGNOSTICS:
        builder.ExportOutput(leaf.GetOutputPort(name), name)
    builder.ExportOutput(adaptation.get_output_port(), "adaptive_state")


class RobustAdaptiveController(ControllerPorts, Diagram):
    r"""Robust decentralized adaptive controller (RDAC), eqs. (2), (7)-(9).

    @system
    name: RobustAdaptiveController
    input_ports:
    - estimated_state       (q, q̇; 2n)
    - desired_state         (q_d, q̇_d; 2n)
    - desired_acceleration  (q̈_d; n)
    output_ports:
    - generalized_force     (T; n, generalized-velocity order)
    - actuation             (B⁻¹ T; n, actuator order)
    - sliding_variable      (e_s; n)
    - nominal_torque        (T^n; n)
    - robust_torque         (T^r; n)
    - bound_estimates       ([φ̂_r, φ̂_u]; 2)
    - adaptive_state        ([â, b̂]; 3 + p + 1)
    @endsystem

    With e = q - q_d, ė = q̇ - q̇_d, x_e = (e, ė),
    ė_r = q̇_d - μ e, ë_r = q̈_d - μ ė and e_s = ė + μ e, the torque is

        T   = T^n + T^r                                                  (2)
        T^n = M₀(q_d) ë_r + C₀(q_d, q̇_d) ė_r + G₀(q_d) - k_a e_s
        T^r = -φ̂_r² e_s / (‖e_s‖ φ̂_r + ξ) - φ̂_u² e_s / (‖e_s‖ φ̂_u + ξ)    (9)
        φ̂_r = R_r â,  φ̂_u = R_u b̂,
        R_r = [1, ‖x_e‖, ‖x_e‖²],  R_u = [1, ‖x_e‖, ..., ‖x_e‖^p],
        ξ(t) = α exp(-β t),

    and the continuous state [â, b̂] follows the σ-modified laws

        dâ/dt = Γ_r (R_rᵀ ‖e_s‖ - ω_r â)                                  (7)
        db̂/dt = Γ_u (R_uᵀ ‖e_s‖ - ω_u b̂)                                  (8)

    M₀, C₀, G₀ come from ``nominal_plant`` and are evaluated on the desired
    trajectory (q_d, q̇_d), never on the measured state. C₀ is the
    Christoffel-symbol Coriolis matrix (Property 2), so C₀(q_d, q̇_d) ė_r is
    unique. A robust term whose denominator is exactly 0 contributes 0.
    ``generalized_force`` has the meaning of the output of that name of
    Drake's InverseDynamicsController: connect it to the true plant's
    ``applied_generalized_force`` input, or connect ``actuation`` to its
    ``actuation`` input.

    Where it is evaluated (a Diagram, like Drake's
    InverseDynamicsController; docs/theory.md draws it):

    - the error signals e, ė, e_s, ė_r, ë_r: C++ ``Multiplexer`` →
      ``MatrixGain`` (the exact differences d = [e, ė, q_d, q̇_d, q̈_d]) →
      ``MatrixGain`` (the model's inputs, split by a ``Demultiplexer``
      for the two inverse dynamics), and after the model one
      ``MatrixGain`` forming [T^n, e_s, e, ė, ĝ] from [model outputs, d,
      ĝ];
    - T^n online: two C++ ``InverseDynamics`` systems on the nominal plant,
      by the polarization identity (ID(q, w, a) = M a + C(q, w) w + G)

          M₀ ë_r + C₀ ė_r + G₀ = 4/3 ID(q_d, q̇_d + 3 ė_r / 16, ë_r)
                               - 1/3 ID(q_d, 2 q̇_d - 3 ė_r / 8, ë_r),

      in a context of the nominal plant with its joint damping set to 0
      (``InverseDynamics`` would add D w). A nominal plant with other force
      elements than gravity (springs, bushings: ``InverseDynamics`` would
      add them too) gets this term from ``ManipulatorDynamics`` in a small
      Python system instead;
    - T^n with ``feedforward``: a C++ ``TrajectoryAffineSystem``
      (:meth:`NominalFeedforwardTable.affine_system`);
    - T^r, T = T^n + T^r and the drive R ‖e_s‖ of (7), (8): one Python
      LeafSystem, :class:`~rsdac_drake.control.robust_term.RobustTerm`, one
      callback per evaluation, which checks every value before a torque
      leaves the controller (online, the inverse dynamics' inputs before
      they are evaluated: Drake aborts on a non-finite state);
    - [â, b̂] of the continuous law: a C++ ``LinearSystem`` driven by
      RobustTerm's [T, R ‖e_s‖] (the sampled law keeps it in RobustTerm).

    Args:
        nominal_plant: a finalized, fully actuated float MultibodyPlant with
            nq == nv == number of actuators: the model the controller
            believes in (M₀, C₀, G₀). It is not owned; keep it alive. Its
            default parameters are used (the inverse-dynamics blocks copy a
            context of it when the controller is built).
        params: the design parameters (:class:`RdacParams`).
        feedforward: optional :class:`NominalFeedforwardTable` along the
            desired trajectory (paper feature ii). When given, M₀, C₀, G₀ are
            read from it at the context time instead of being computed
            online; a time outside its span raises RuntimeError.
        use_robust_term: if False, T^r ≡ 0 (the "nominal only" baseline);
            [â, b̂] still follow (7), (8) as a diagnostic.
        sample_period: None (default) for the continuous-time law above.
            On a discrete plant (``MultibodyPlant(time_step=h)``) the
            continuous law is in effect sampled at the plant's rate (the
            plant reads its input once per step) without the sampled law's
            remedy; use ``sample_period=h`` there (docs/sampled.md,
            "Discrete plants"), and check it with ``check_sampling``.
            A period h > 0 makes the controller sampled, as a robot's torque
            loop runs: at each t_k = k h it reads its inputs, computes T_k
            and holds it (zero-order hold) until t_{k+1}; [â, b̂] becomes
            discrete state, updated by the exact solution of (7), (8) over
            one period with the sample's R ‖e_s‖ held:
            ĝ_{k+1} = e^{-λωh} ĝ_k + (1 - e^{-λωh}) R_kᵀ ‖e_s,k‖ / ω.
            All outputs are then held sample values (no direct feedthrough),
            and T^n is evaluated at the samples only.
        computation_delay: with ``sample_period``, apply the torque computed
            at sample k only from sample k + 1 on (one-sample delay, as a
            real control loop has). ``generalized_force`` and ``actuation``
            are delayed; the diagnostic outputs show sample k's values.
        effort_limits: the actuators' effort limits (n values > 0, +inf
            where a joint has none; N m, N for a prismatic joint), or None.
            With ``params.anti_windup`` None (the default), given limits
            turn anti-windup on: conditional integration of (7), (8), a
            deviation from the paper (docs/theory.md): while some commanded
            |T_i| exceeds its limit in force, the drive R ‖e_s‖ of (7), (8)
            is 0 and ĝ only leaks, dĝ/dt = −Γ ω ĝ (sampled: ĝ_{k+1} =
            e^{−λωh} ĝ_k). Where no limit is reached the law is the
            paper's, to the bit. :meth:`apply_effort_limits` puts an
            event's (lower) limits in force mid-run.
        sampling_remedy: with ``sample_period``, the remedy of the sampled
            law, a deviation from the paper made for sampling
            (docs/sampled.md). True (the default) or ``"dead_zone"``: the
            paper's torque (eq. 9), and eqs. (7), (8) driven by
            R max(0, ‖e_s,k‖ − δ_k) instead of R ‖e_s,k‖, where
            δ_k = max(0, κ ‖e_s,k − e_s,k−1‖ − L* (φ̂_r + φ̂_u) / S_k),
            S_k = Σ_j R_j²/ω_j, κ = ½ and L* = ¼ (κ = 1, L* = 0 with
            ``computation_delay``): the chattering the sampling causes
            (measured sample to sample) can raise the bounds only with a
            loop gain ≤ L* < 1, so they cannot run away on it; along the
            inertia directions where the PD part alone overshoots
            (h k_a > ρ m_i, m_i the eigenvalues of M₀(q_d,k), ρ = 1, ½ with
            a delay) the boundary layer below is its safety net.
            ``"boundary_layer"``: ξ raised along each eigen-direction of
            M₀(q_d,k) = V diag(m_i) Vᵀ to
            ξ_i = max(ξ(t_k), h (φ̂_r² + φ̂_u²) / max(ρ m_i − h k_a,
            ρ m_i/2)) (k_a its largest value),
            T^r = −V diag(g_i) Vᵀ e_s, g_i = Σ φ̂² / (‖e_s‖ φ̂ + ξ_i): the
            loop's discrete gain stays ≤ ρ and it does not chatter. Both
            are O(h) and vanish as h → 0. False: the paper's law sampled
            as is. Ignored by the continuous law. M₀(q_d,k) comes from the
            table, or from ``ManipulatorDynamics`` (Python) at the samples.
            Any other value raises ValueError.

    State: continuous [â (3), b̂ (p + 1)] by default, in the
    ``adaptation`` LinearSystem. Sampled (all in the RobustTerm): discrete
    group 0 = [â, b̂]; group 1 = the held sample
    [T, T^n, T^r, e_s, φ̂_r, φ̂_u] (4n + 2); with ``computation_delay``,
    group 2 = the applied torque (n). An initialization event fills the
    held values with the sample at the initial state (and, with a delay,
    the applied torque too).

    Raises:
        ValueError: bad ``params`` or an unsuitable ``nominal_plant`` (the
            message says which rule and why).
        RuntimeError (during simulation): a non-finite value on an input port
            or in the adaptive state (the message names it). A NaN never
            becomes a torque.
    """

    def __init__(self, nominal_plant: MultibodyPlant, params: RdacParams, *,
                 feedforward: NominalFeedforwardTable | None = None,
                 use_robust_term: bool = True,
                 sample_period: float | None = None,
                 computation_delay: bool = False,
                 sampling_remedy: bool | str = True,
                 effort_limits=None):
        Diagram.__init__(self)
        who = "RobustAdaptiveController"
        n, sample_period, effort_limits = _checked_arguments(
            who, nominal_plant, params, feedforward, sample_period,
            computation_delay, effort_limits)
        self._effort_limits = effort_limits
        self._anti_windup = params.anti_windup_on(effort_limits is not None)
        mu = params.per_joint("mu", n)
        k_a = params.per_joint("k_a", n)
        self._sample_period = sample_period
        # The sampled law's remedy (docs/sampled.md): sampled only.
        mode = sampling_remedy_mode(sampling_remedy, who)
        self._sampling_remedy_mode = (mode if sample_period is not None
                                      else None)
        self._sampling_remedy = self._sampling_remedy_mode is not None
        self._plant = nominal_plant
        self._params = params
        self._table = feedforward
        self._n = n
        self._p = int(params.p)

        builder = DiagramBuilder()
        sampled = sample_period is not None
        B_inv = actuation_inverse(nominal_plant)
        m = 3 + self._p + 1
        signals = _ErrorSignals(n, mu)
        model, model_inputs, rows = _add_nominal_model(
            builder, nominal_plant, feedforward, signals)
        model_rows = np.vstack(rows)

        # Online, the model's inputs include the nominal plant's state,
        # where a non-finite value aborts the process (inverse dynamics,
        # ManipulatorDynamics): the continuous law's leaf checks exactly
        # those values first (its ``guard`` input); the sampled law checks
        # the controller's inputs first.
        online = feedforward is None
        # A lower bound of λ_min(M₀) at every sample: the reflected rotor
        # inertia online, the table's knots with a table. Where it rules
        # the dead zone's safety net out, no sample reads M₀.
        inertia_floor = 0.0
        if self._sampling_remedy:
            inertia_floor = (inertia_floor_of(nominal_plant) if online
                             else table_inertia_floor(feedforward))
        reads_inertia = reads_sample_inertia(
            self._sampling_remedy_mode, sample_period, float(np.max(k_a)),
            inertia_floor, computation_delay)
        leaf = builder.AddSystem(RobustTerm(
            n, params, use_robust_term=use_robust_term,
            sample_period=sample_period, computation_delay=computation_delay,
            B_inv=B_inv,
            time_span=None if feedforward is None else feedforward.time_span,
            check_inputs_first=online and sampled,
            guard_size=model_rows.shape[0] if online and not sampled else 0,
            sampling_remedy=self._sampling_remedy_mode,
            k_a_max=float(np.max(k_a)), nominal_plant=nominal_plant,
            inertia_table=(None if feedforward is None
                           else (lambda t: feedforward.eval(t)[0])),
            # The table's q_d is known now: M₀'s eigen-decomposition at
            # every sample instant, once, instead of one per sample.
            inertia_grid=(inertia_on_grid(feedforward, sample_period)
                          if feedforward is not None and reads_inertia
                          else None),
            inertia_floor=inertia_floor,
            effort_limits=effort_limits, anti_windup=self._anti_windup))
        self._leaf = leaf
        assert leaf.num_adaptive_states == m

        self._adaptation = (None if sampled
                            else _add_adaptation(builder, params, n, leaf))
        _connect_law_inputs(builder, leaf, signals, k_a, model, model_inputs,
                            rows, self._adaptation,
                            guard=online and not sampled)
        if sampled:
            _export_sampled_outputs(builder, leaf, n, B_inv,
                                    computation_delay)
        else:
            _export_continuous_outputs(builder, leaf, self._adaptation, n,
                                       B_inv)
        builder.BuildInto(self)

        self._estimated_state = self.GetInputPort("estimated_state")
        self._desired_state = self.GetInputPort("desired_state")
        self._desired_acceleration = self.GetInputPort(
            "desired_acceleration")
        self._generalized_force = self.GetOutputPort("generalized_force")
        self._actuation = self.GetOutputPort("actuation")

    # ---- accessors ----------------------------------------------------------
    @property
    def params(self) -> RdacParams:
        return self._params

    @property
    def num_joints(self) -> int:
        return self._n

    @property
    def nominal_plant(self) -> MultibodyPlant:
        """The nominal model the law computes with."""
        return self._plant

    @property
    def use_robust_term(self) -> bool:
        """False for the "nominal only" baseline (T^r ≡ 0)."""
        return self._leaf._use_robust_term

    @property
    def sample_period(self) -> float | None:
        """The sampling period h, or None for the continuous law."""
        return self._sample_period

    @property
    def sampling_remedy(self) -> bool:
        """True if the sampled law runs a remedy (docs/sampled.md); always
        False for the continuous law."""
        return self._sampling_remedy

    @property
    def sampling_remedy_mode(self) -> str | None:
        """The sampled law's remedy, a name of
        :data:`rsdac_drake.control.law.SAMPLING_REMEDIES`, or None (the paper's law,
        and the continuous law)."""
        return self._sampling_remedy_mode

    @property
    def anti_windup(self) -> bool:
        """True if the adaptation stops while the torque exceeds a limit
        (conditional integration, docs/theory.md)."""
        return self._anti_windup

    @property
    def effort_limits(self):
        """The effort limits given at construction (n values, or None)."""
        return self._effort_limits

    def apply_effort_limits(self, context, limits) -> None:
        """Puts ``limits`` (n values, +inf: none), e.g. a derated drive's,
        in force in ``context`` (this controller's context) on top of the
        controller's own: anti-windup then uses the smaller of the two per
        joint. No-op without anti-windup."""
        if not self._anti_windup:
            return
        limits = np.asarray(limits, dtype=float).reshape(-1)
        own = (np.full(self._n, np.inf) if self._effort_limits is None
               else self._effort_limits)
        leaf = self.GetMutableSubsystemContext(self._leaf, context)
        self._leaf.set_effort_limits(leaf, np.minimum(own, limits))

    def effort_limits_in_force(self, context) -> np.ndarray:
        """The limits anti-windup uses in ``context`` (+inf: none)."""
        if not self._anti_windup:
            return np.full(self._n, np.inf)
        return self._leaf.effort_limits(
            self.GetSubsystemContext(self._leaf, context))

    @property
    def robust_term(self) -> RobustTerm:
        """The Python system inside (T^r, T and the checks)."""
        return self._leaf

    def _adaptive_state_system(self):
        # Continuous law: the C++ integrator; sampled: the leaf's group 0.
        return self._adaptation or self._leaf

    def get_adaptive_state(self, context):
        """(â, b̂) in ``context`` (this controller's context)."""
        system = self._adaptive_state_system()
        sub = self.GetSubsystemContext(system, context)
        if self._sample_period is None:
            x = sub.get_continuous_state_vector().CopyToVector()
        else:
            x = sub.get_discrete_state(0).CopyToVector()
        return x[:3].copy(), x[3:].copy()

    def set_adaptive_state(self, context, a_hat, b_hat) -> None:
        """Sets (â, b̂) in ``context`` (this controller's context), after
        checking sizes and values (a wrong-size state would abort the
        process inside Drake)."""
        a_hat = np.asarray(a_hat, dtype=float).reshape(-1)
        b_hat = np.asarray(b_hat, dtype=float).reshape(-1)
        if a_hat.size != 3 or b_hat.size != self._p + 1:
            raise ValueError(
                f"RobustAdaptiveController.set_adaptive_state: â needs 3 "
                f"values and b̂ needs p + 1 = {self._p + 1}; got "
                f"{a_hat.size} and {b_hat.size}")
        x = np.concatenate([a_hat, b_hat])
        if not np.all(np.isfinite(x)) or np.any(x < 0.0):
            raise ValueError(
                "RobustAdaptiveController.set_adaptive_state: â and b̂ must "
                f"be finite and >= 0; got â = {a_hat}, b̂ = {b_hat}")
        system = self._adaptive_state_system()
        sub = self.GetMutableSubsystemContext(system, context)
        if self._sample_period is None:
            sub.get_mutable_continuous_state_vector().SetFromVector(x)
        else:
            sub.get_mutable_discrete_state(0).SetFromVector(x)
