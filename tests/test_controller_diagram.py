"""RobustAdaptiveController as a Diagram of C++ blocks around one Python
RobustTerm leaf, pinned to the reference: the pure-Python
LeafSystem it replaced (tests/rdac_reference.py, ManipulatorDynamics and
the rsdac_drake.control.law functions), and checked against models independent of
both (tests/test_controller.py: the closed-form two-link arm, autodiff of
Drake's mass matrix for the iiwa).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces, RevoluteSpring
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import TrajectoryAffineSystem

from rdac_reference import ReferenceRdac
from rsdac_drake import (NominalFeedforwardTable, RdacParams,
                         RobustAdaptiveController, SinusoidalTrajectory,
                         simulate_closed_loop)
from rsdac_drake.control.controller import undamped_context
from rsdac_drake.study.demo import two_link_setup
from rsdac_drake.control.robust_term import RobustTerm
from test_controller import DrakeIndependentModel, TwoLinkClosedForm

PIN = 1e-9
OUTPUTS = ("generalized_force", "actuation", "sliding_variable",
           "nominal_torque", "robust_torque", "bound_estimates",
           "adaptive_state")
INPUTS = ("estimated_state", "desired_state", "desired_acceleration")
MODES = {"boundary_layer": (0.7, 0.0), "continuous": (0.9, 0.6),
         "discontinuous": (0.0, 0.0)}


# ---------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------
def _params(n, mode, p=2, **changes):
    alpha, beta = MODES[mode]
    values = dict(mu=list(np.linspace(3.0, 9.0, n)),
                  k_a=list(np.linspace(12.0, 30.0, n)),
                  lambda_r=[1.0, 2.5, 4.0], lambda_u=3.0, omega_r=0.07,
                  omega_u=0.3, p=p, xi_alpha=alpha, xi_beta=beta)
    values.update(changes)
    return RdacParams(**values)


def _sinusoid(n):
    return SinusoidalTrajectory(
        q0=np.linspace(-0.5, 0.5, n), amplitude=np.linspace(0.2, 0.6, n),
        frequency=np.linspace(0.3, 0.9, n), phase=np.linspace(0.0, 1.0, n))


def _fix(system, context, t, x, x_d, a_d, a_hat=None, b_hat=None):
    context.SetTime(t)
    for name, value in zip(INPUTS, (x, x_d, a_d)):
        system.GetInputPort(name).FixValue(context, np.asarray(value, float))
    if a_hat is not None:
        system.set_adaptive_state(context, a_hat, b_hat)


def _outputs(system, context, derivatives=True):
    out = {name: np.array(system.GetOutputPort(name).Eval(context))
           for name in OUTPUTS}
    if derivatives:
        out["derivatives"] = np.array(
            system.EvalTimeDerivatives(context).CopyToVector())
    return out


def _assert_pinned(actual, expected, what=""):
    for name, value in expected.items():
        scale = max(1.0, float(np.max(np.abs(value))))
        np.testing.assert_allclose(actual[name], value, rtol=PIN,
                                   atol=PIN * scale, err_msg=f"{name} {what}")


def _random_case(rng, n, p, traj=None, t=None, scale=0.3):
    if traj is None:
        q_d = rng.uniform(-1.5, 1.5, n)
        v_d = rng.uniform(-2.0, 2.0, n)
        a_d = rng.uniform(-5.0, 5.0, n)
        t = rng.uniform(0.1, 3.0)
    else:
        q_d, v_d, a_d = traj.eval(t)
    x_d = np.concatenate([q_d, v_d])
    x = x_d + scale * rng.uniform(-1.0, 1.0, 2 * n)
    return (t, x, x_d, a_d, rng.uniform(0.0, 2.0, 3),
            rng.uniform(0.0, 2.0, p + 1))


def _pair(plant, params, **kwargs):
    """The Diagram and the reference, with one context each."""
    new = RobustAdaptiveController(plant, params, **kwargs)
    old = ReferenceRdac(plant, params, **kwargs)
    return new, new.CreateDefaultContext(), old, old.CreateDefaultContext()


def _python_leaves(diagram):
    return [s for s in diagram.GetSystems() if isinstance(s, LeafSystem)
            and type(s).__module__.startswith("rsdac_drake")]


# ---------------------------------------------------------------------------
# The polarization identity, against models independent of Drake's ID
# ---------------------------------------------------------------------------
def _inverse_dynamics(plant, context):
    system = InverseDynamics(plant, plant_context=context)
    system_context = system.CreateDefaultContext()

    def ID(q, w, a):
        system.get_input_port_estimated_state().FixValue(
            system_context, np.concatenate([q, w]))
        system.get_input_port_desired_acceleration().FixValue(
            system_context, a)
        return np.array(
            system.get_output_port_generalized_force().Eval(system_context))
    return ID


@pytest.mark.parametrize("robot", ["two_link", "iiwa"])
def test_polarization_identity(robot, two_link, iiwa, g):
    """M a + C(q, v) y + G = 4/3 ID(q, v + 3y/16, a) - 1/3 ID(q, 2v - 3y/8,
    a), where ID(q, w, a) = M a + C(q, w) w + G (docs/theory.md derives the
    weights); M, C, G here come from the closed form or from autodiff."""
    plant = {"two_link": two_link, "iiwa": iiwa}[robot]
    model = (TwoLinkClosedForm(g) if robot == "two_link"
             else DrakeIndependentModel(plant))
    n = plant.num_velocities()
    ID = _inverse_dynamics(plant, undamped_context(plant))
    rng = np.random.default_rng(3)
    for _ in range(4):
        q, v, y, a = (rng.uniform(-2.0, 2.0, n) for _ in range(4))
        expected = model.M(q) @ a + model.C(q, v) @ y + model.G(q)
        actual = (4.0 / 3.0 * ID(q, v + 3.0 * y / 16.0, a)
                  - 1.0 / 3.0 * ID(q, 2.0 * v - 3.0 * y / 8.0, a))
        np.testing.assert_allclose(actual, expected, rtol=1e-10,
                                   atol=1e-10 * np.abs(expected).max())
        # ID itself is only the quadratic form: C(q, w) w, not C(q, v) y.
        assert not np.allclose(ID(q, v, a), expected, rtol=1e-3)


def test_undamped_context_removes_the_damping_inverse_dynamics_adds(iiwa):
    damping = np.concatenate([iiwa.get_joint(j).default_damping_vector()
                              for j in iiwa.GetJointIndices()])
    assert np.all(damping > 0.0)
    rng = np.random.default_rng(4)
    q, w, a = (rng.uniform(-1.0, 1.0, 7) for _ in range(3))
    damped = _inverse_dynamics(iiwa, iiwa.CreateDefaultContext())(q, w, a)
    undamped = _inverse_dynamics(iiwa, undamped_context(iiwa))(q, w, a)
    np.testing.assert_allclose(damped - undamped, damping * w, rtol=1e-9,
                               atol=1e-12)


# ---------------------------------------------------------------------------
# The Diagram pinned to the reference
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("mode", list(MODES))
@pytest.mark.parametrize("robot", ["two_link", "iiwa"])
def test_online_pinned_to_reference(robot, mode, two_link, iiwa):
    plant = {"two_link": two_link, "iiwa": iiwa}[robot]
    n = plant.num_velocities()
    rng = np.random.default_rng(10 + n)
    for p, robust in ((2, True), (0, True), (3, False)):
        params = _params(n, mode, p)
        new, c_new, old, c_old = _pair(plant, params,
                                       use_robust_term=robust)
        for scale in (0.5, 0.05):
            case = _random_case(rng, n, p, scale=scale)
            _fix(new, c_new, *case)
            _fix(old, c_old, *case)
            _assert_pinned(_outputs(new, c_new), _outputs(old, c_old),
                           f"{robot} {mode} p={p} robust={robust}")


@pytest.mark.parametrize("mode", list(MODES))
@pytest.mark.parametrize("robot", ["two_link", "iiwa"])
def test_table_pinned_to_reference(robot, mode, two_link, iiwa):
    """At knots and between them (the table interpolates linearly in t)."""
    plant = {"two_link": two_link, "iiwa": iiwa}[robot]
    n = plant.num_velocities()
    traj = _sinusoid(n)
    knots = np.linspace(0.0, 2.0, 21)
    table = NominalFeedforwardTable.from_trajectory(plant, traj, knots)
    params = _params(n, mode)
    new, c_new, old, c_old = _pair(plant, params, feedforward=table)
    rng = np.random.default_rng(20 + n)
    for t in (0.0, 0.3, 0.55, 1.234, 2.0):
        case = _random_case(rng, n, 2, traj, t)
        _fix(new, c_new, *case)
        _fix(old, c_old, *case)
        _assert_pinned(_outputs(new, c_new), _outputs(old, c_old),
                       f"{robot} {mode} t={t}")


@pytest.mark.parametrize("remedy", [True, "boundary_layer", False],
                         ids=["dead_zone", "boundary_layer", "paper"])
@pytest.mark.parametrize("delay", [False, True])
@pytest.mark.parametrize("robot", ["two_link", "iiwa"])
def test_sampled_pinned_to_reference(robot, delay, remedy, two_link, iiwa):
    """The initialization event's held values and three periodic updates
    (exact discrete [â, b̂], the held sample, the delayed torque), online
    and with the table, with each remedy of the sampled law (the dead zone
    is the default) and without one (the paper's law sampled as is). The
    inputs change between samples, so that e_s jumps and the dead zone
    acts."""
    plant = {"two_link": two_link, "iiwa": iiwa}[robot]
    n = plant.num_velocities()
    traj = _sinusoid(n)
    table = NominalFeedforwardTable.from_trajectory(
        plant, traj, np.linspace(0.0, 1.0, 11))
    rng = np.random.default_rng(30 + n + int(delay))
    acted = 0
    # A k_a with which the PD part alone overshoots (h k_a > ρ λ_min(M₀)):
    # the dead zone's safety net, the boundary layer, acts there.
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, traj.eval(0.25)[0])
    k_a_net = 1.5 * np.linalg.eigvalsh(plant.CalcMassMatrix(context))[0] / (
        2e-3 * (0.5 if delay else 1.0))
    for feedforward, mode, k_a in (
            (None, "boundary_layer", None), (table, "continuous", None),
            (None, "discontinuous", None), (None, "boundary_layer", k_a_net)):
        params = _params(n, mode) if k_a is None else _params(n, mode,
                                                              k_a=k_a)
        new, c_new, old, c_old = _pair(
            plant, params, feedforward=feedforward, sample_period=2e-3,
            computation_delay=delay, sampling_remedy=remedy)
        assert new.sampling_remedy == (remedy is not False)
        paper = RobustAdaptiveController(
            plant, params, feedforward=feedforward, sample_period=2e-3,
            computation_delay=delay, sampling_remedy=False)
        c_paper = paper.CreateDefaultContext()
        case = _random_case(rng, n, 2, traj, 0.25)
        # Large bounds, so that the boundary layer raises ξ along light
        # directions; small ones, so that the dead zone's allowance
        # L* Φ̂ / S is below the jumps of e_s.
        scale = 0.1 if remedy is True and k_a is None else 30.0
        case = case[:4] + (scale * case[4], scale * case[5])
        for system, context in ((new, c_new), (old, c_old),
                                (paper, c_paper)):
            _fix(system, context, *case)
            system.ExecuteInitializationEvents(context)
        if remedy == "boundary_layer" or (remedy is True
                                          and k_a is not None):
            # The boundary layer (or the safety net) acts: T^r differs.
            assert not np.allclose(
                paper.GetOutputPort("robust_torque").Eval(c_paper),
                new.GetOutputPort("robust_torque").Eval(c_new), rtol=1e-3)
        for step in range(3):
            _assert_pinned(_outputs(new, c_new, derivatives=False),
                           _outputs(old, c_old, derivatives=False),
                           f"{robot} sample {step}")
            updates = [system.EvalUniquePeriodicDiscreteUpdate(context)
                       for system, context in ((new, c_new), (old, c_old),
                                               (paper, c_paper))]
            assert c_new.num_discrete_state_groups() == (3 if delay else 2)
            for group in range(c_new.num_discrete_state_groups()):
                expected = updates[1].get_vector(group).CopyToVector()
                np.testing.assert_allclose(
                    updates[0].get_vector(group).CopyToVector(), expected,
                    rtol=PIN, atol=PIN * max(1.0, np.abs(expected).max()))
            gains = [u.get_vector(0).CopyToVector() for u in updates]
            if remedy is True and step > 0:  # the dead zone acts: [â, b̂]
                assert np.all(gains[0] <= gains[2]), (gains[0], gains[2])
                acted += bool(np.any(gains[0] < gains[2]))
            elif remedy is not True:  # the paper's adaptation
                np.testing.assert_allclose(gains[0], gains[2], rtol=PIN)
            for update, context in zip(updates, (c_new, c_old, c_paper)):
                context.SetDiscreteState(update)
            # New inputs for the next sample, the same in all three (e_s
            # jumps, so the dead zone acts).
            case = _random_case(rng, n, 2, traj, 0.25 + 2e-3 * (step + 1))
            for system, context in ((new, c_new), (old, c_old),
                                    (paper, c_paper)):
                _fix(system, context, *case[:4])
    assert acted >= (4 if remedy is True else 0), acted


def test_damped_and_sprung_nominal_plants(tmp_path):
    """An unseen three-link arm with joint damping (InverseDynamics adds
    D w: the controller removes it) and then with a joint spring as well
    (a force element the paper's model does not have: the controller falls
    back to ManipulatorDynamics); both pinned to the reference, which never
    includes either."""
    urdf = tmp_path / "three_link.urdf"
    links, joints = [], []
    for i, (mass, length) in enumerate(((2.0, 0.5), (1.2, 0.4),
                                        (0.3, 0.3))):
        links.append(f"""
  <link name="l{i}">
    <inertial><origin xyz="0 0 {-length / 2}"/><mass value="{mass}"/>
      <inertia ixx="{mass * length ** 2 / 12}" iyy="{mass * length ** 2 / 12}"
               izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>""")
        parent = "world" if i == 0 else f"l{i - 1}"
        offset = 0.0 if i == 0 else -(0.5, 0.4, 0.3)[i - 1]
        joints.append(f"""
  <joint name="j{i}" type="revolute">
    <parent link="{parent}"/><child link="l{i}"/>
    <origin xyz="0 0 {offset}"/><axis xyz="{1 if i != 1 else 0} {0 if i != 1 else 1} 0"/>
    <dynamics damping="{0.7 + i}"/>
  </joint>
  <transmission type="SimpleTransmission" name="t{i}">
    <actuator name="a{i}"/><joint name="j{i}"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>""")
    urdf.write_text('<?xml version="1.0"?>\n<robot name="three_link">'
                    + "".join(links) + "".join(joints) + "\n</robot>\n")

    def load(spring):
        plant = MultibodyPlant(0.0)
        Parser(plant).AddModels(str(urdf))
        if spring:
            plant.AddForceElement(RevoluteSpring(
                plant.GetJointByName("j1"), 0.2, 15.0))
        plant.Finalize()
        return plant

    rng = np.random.default_rng(40)
    for spring in (False, True):
        plant = load(spring)
        damping = np.concatenate([plant.get_joint(j).default_damping_vector()
                                  for j in plant.GetJointIndices()])
        assert np.all(damping > 0.5)
        params = _params(3, "boundary_layer")
        new, c_new, old, c_old = _pair(plant, params)
        kinds = {type(s).__name__ for s in new.GetSystems()}
        assert ("InverseDynamics" in kinds) == (not spring)
        for _ in range(3):
            case = _random_case(rng, 3, 2)
            _fix(new, c_new, *case)
            _fix(old, c_old, *case)
            _assert_pinned(_outputs(new, c_new), _outputs(old, c_old),
                           f"spring={spring}")
        # The damping and the spring were there to be left out: Drake's
        # inverse dynamics with the plant's force elements differ.
        t, x, x_d, a_d = case[:4]
        context = plant.CreateDefaultContext()
        plant.SetPositionsAndVelocities(context, x_d)
        forces = MultibodyForces(plant)
        plant.CalcForceElementsContribution(context, forces)
        with_elements = plant.CalcInverseDynamics(context, a_d, forces)
        on_trajectory = new.CreateDefaultContext()
        _fix(new, on_trajectory, t, x_d, x_d, a_d)
        T_n = np.array(new.GetOutputPort("nominal_torque").Eval(
            on_trajectory))
        assert np.max(np.abs(with_elements - T_n)) > 0.1


# ---------------------------------------------------------------------------
# Structure: C++ blocks around one lean Python leaf
# ---------------------------------------------------------------------------
def test_one_python_system_the_rest_cpp(two_link, iiwa):
    traj = _sinusoid(7)
    table = NominalFeedforwardTable.from_trajectory(
        iiwa, traj, np.linspace(0.0, 1.0, 11))
    for kwargs, model in (({}, "InverseDynamics"),
                          ({"feedforward": table}, "TrajectoryAffineSystem"),
                          ({"sample_period": 1e-3}, "InverseDynamics")):
        ctrl = RobustAdaptiveController(iiwa, RdacParams(), **kwargs)
        leaves = _python_leaves(ctrl)
        assert [type(s) for s in leaves] == [RobustTerm]
        kinds = [type(s).__name__ for s in ctrl.GetSystems()]
        assert kinds.count(model) == (1 if "feedforward" in kwargs else 2)
        assert ctrl.HasAnyDirectFeedthrough() == ("sample_period"
                                                  not in kwargs)
    table_system = table.affine_system()
    assert isinstance(table_system, TrajectoryAffineSystem)
    assert table_system.CreateDefaultContext().num_total_states() == 0


def test_sampled_evaluates_the_law_at_samples_only(monkeypatch):
    """Sampled: T^n and T^r are computed once per sample (plus the
    initialization event), however many steps the integrator takes."""
    setup = two_link_setup()
    from rsdac_drake.sim.robots import load_plant
    nominal = load_plant(setup.robot.nominal_url)
    calls = []
    law = RobustTerm._law

    def counting(self, context, *args, **kwargs):
        calls.append(context.get_time())
        return law(self, context, *args, **kwargs)
    monkeypatch.setattr(RobustTerm, "_law", counting)
    h = 2e-3
    log = simulate_closed_loop(
        setup.robot.true_url,
        RobustAdaptiveController(nominal, RdacParams(), sample_period=h),
        setup.trajectory, duration=0.1, uncertainty=setup.make_uncertainty(),
        initial_error=setup.initial_error, log_period=1e-3)
    assert log.num_steps > 0.1 / h
    # The initialization event at t = 0, then the samples t_k = k h up to
    # the last one before the end of the run.
    assert calls[0] == 0.0 and len(calls) - 1 == round(0.1 / h)
    np.testing.assert_allclose(np.array(calls[1:]) / h,
                               np.arange(len(calls) - 1), atol=1e-9)


# ---------------------------------------------------------------------------
# Closed loop: the same trajectories as the reference
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs", [{}, {"feedforward": "table"},
                                    {"sample_period": 1e-3}],
                         ids=["online", "table", "sampled"])
def test_closed_loop_equals_reference(kwargs):
    setup = two_link_setup()
    from rsdac_drake.sim.robots import load_plant
    nominal = load_plant(setup.robot.nominal_url)
    duration = 0.6
    if kwargs.get("feedforward") == "table":
        kwargs = {"feedforward": NominalFeedforwardTable.from_trajectory(
            nominal, setup.trajectory, np.linspace(0.0, duration, 601))}
    logs = [simulate_closed_loop(
        setup.robot.true_url, cls(nominal, RdacParams(), **kwargs),
        setup.trajectory, duration=duration,
        uncertainty=setup.make_uncertainty(),
        initial_error=setup.initial_error, log_period=5e-3)
        for cls in (RobustAdaptiveController, ReferenceRdac)]
    new, old = logs
    # Same law to rounding, same integrator: the same steps and the same
    # trajectory far inside the integration accuracy (1e-4).
    assert abs(new.num_steps - old.num_steps) <= 2
    assert np.max(np.abs(new.q - old.q)) < 1e-8
    assert np.max(np.abs(new.tau - old.tau)) < 1e-6
    for name in ("adaptive_state", "bound_estimates", "sliding_variable"):
        np.testing.assert_allclose(new.diagnostics[name],
                                   old.diagnostics[name], rtol=1e-6,
                                   atol=1e-8, err_msg=name)
    late = new.t >= 0.3
    assert np.max(np.linalg.norm(new.e[late], axis=1)) < 0.1


# ---------------------------------------------------------------------------
# Errors that must happen before any torque leaves the Diagram
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs", [{}, {"feedforward": "table"},
                                    {"sample_period": 1e-3}],
                         ids=["online", "table", "sampled"])
@pytest.mark.parametrize("port", INPUTS)
def test_non_finite_input_named_in_every_mode(two_link, port, kwargs):
    if kwargs.get("feedforward") == "table":
        kwargs = {"feedforward": NominalFeedforwardTable.from_trajectory(
            two_link, _sinusoid(2), np.linspace(0.0, 1.0, 11))}
    ctrl = RobustAdaptiveController(two_link, RdacParams(), **kwargs)
    values = {"estimated_state": np.array([0.1, 0.2, 0.3, 0.4]),
              "desired_state": np.zeros(4),
              "desired_acceleration": np.zeros(2)}
    values[port][1] = np.nan
    ctx = ctrl.CreateDefaultContext()
    _fix(ctrl, ctx, 0.5, *values.values())
    if "sample_period" in kwargs:
        with pytest.raises(RuntimeError, match=port):
            ctrl.ExecuteInitializationEvents(ctx)
        with pytest.raises(RuntimeError, match=port):
            ctrl.EvalUniquePeriodicDiscreteUpdate(ctx)
        return
    for name in ("generalized_force", "actuation", "nominal_torque",
                 "robust_torque", "sliding_variable", "bound_estimates"):
        with pytest.raises(RuntimeError, match=port):
            ctrl.GetOutputPort(name).Eval(ctx)
    with pytest.raises(RuntimeError, match=port):
        ctrl.EvalTimeDerivatives(ctx)


def test_sampled_table_outside_its_span_raises(two_link):
    table = NominalFeedforwardTable.from_trajectory(
        two_link, _sinusoid(2), np.linspace(0.0, 1.0, 11))
    ctrl = RobustAdaptiveController(two_link, RdacParams(),
                                    feedforward=table, sample_period=1e-3)
    ctx = ctrl.CreateDefaultContext()
    q_d, v_d, a_d = _sinusoid(2).eval(1.0)
    _fix(ctrl, ctx, 1.5, np.r_[q_d, v_d], np.r_[q_d, v_d], a_d)
    with pytest.raises(RuntimeError, match="span"):
        ctrl.EvalUniquePeriodicDiscreteUpdate(ctx)


def test_adaptive_state_in_a_larger_diagram(two_link):
    """get/set_adaptive_state take the controller's own context, here a
    subcontext of a closed loop's root context."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource
    builder = DiagramBuilder()
    ctrl = builder.AddSystem(RobustAdaptiveController(
        two_link, RdacParams(a_hat0=[0.5, 0.25, 0.125])))
    for name, size in zip(INPUTS, (4, 4, 2)):
        source = builder.AddSystem(ConstantVectorSource(np.zeros(size)))
        builder.Connect(source.get_output_port(), ctrl.GetInputPort(name))
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    sub = ctrl.GetMyMutableContextFromRoot(root)
    a_hat, b_hat = ctrl.get_adaptive_state(sub)
    np.testing.assert_array_equal(a_hat, [0.5, 0.25, 0.125])
    ctrl.set_adaptive_state(sub, [1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    np.testing.assert_array_equal(
        root.get_continuous_state_vector().CopyToVector(),
        [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    np.testing.assert_array_equal(
        ctrl.GetOutputPort("adaptive_state").Eval(sub),
        [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    assert math.isclose(
        ctrl.GetOutputPort("bound_estimates").Eval(sub)[0], 1.0)
