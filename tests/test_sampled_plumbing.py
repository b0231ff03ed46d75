"""How values reach a sample of the sampled RDAC, and leave it (also on
the 1 kHz discrete plant): M₀'s eigen-decomposition tabulated on the sample
grid with a feedforward table, the held values read through C++ state
output ports, and a discrete loop with no continuous state left to
integrate. Each is checked against an independent computation (the table's
own ``eval``, numpy's ``eigh``, the reference controller, the same loop with
the Coulomb block's state kept)."""

from __future__ import annotations

import numpy as np
import pytest

from light_arm import (GEAR_RATIO, LIGHT_ARM_TRAJECTORY, ROTOR_INERTIA,
                       STUDY_PARAMS, write_light_arm)
from rdac_reference import ReferenceRdac
from rsdac_drake import (NominalFeedforwardTable, RdacParams,
                         RobustAdaptiveController, SinusoidalTrajectory,
                         UnstructuredUncertainty, load_plant, make_idc,
                         simulate_closed_loop)
import rsdac_drake.control.sample_inertia as sample_inertia
from rsdac_drake.study.demo import two_link_setup
from rsdac_drake.control.dynamics import ManipulatorDynamics
from rsdac_drake.control.plant_facts import inertia_floor_of
from rsdac_drake.control.robust_term import (RobustTerm, inertia_on_grid,
                                             reads_sample_inertia,
                                             symmetric_eigen,
                                             table_inertia_floor)

INPUTS = ("estimated_state", "desired_state", "desired_acceleration")
OUTPUTS = ("generalized_force", "actuation", "sliding_variable",
           "nominal_torque", "robust_torque", "bound_estimates",
           "adaptive_state")


def _sinusoid(n):
    return SinusoidalTrajectory(
        q0=np.linspace(-0.5, 0.5, n), amplitude=np.linspace(0.2, 0.6, n),
        frequency=np.linspace(0.3, 0.9, n), phase=np.linspace(0.0, 1.0, n))


def _fix(system, context, t, x, x_d, a_d):
    context.SetTime(t)
    for name, value in zip(INPUTS, (x, x_d, a_d)):
        system.GetInputPort(name).FixValue(context, np.asarray(value, float))


def test_symmetric_eigen_against_numpy():
    rng = np.random.default_rng(3)
    for n in (2, 3, 7):
        A = rng.normal(size=(n, n))
        M = A @ A.T + 0.1 * np.eye(n)
        m, V = symmetric_eigen(M)
        expected = np.linalg.eigvalsh(M)
        np.testing.assert_allclose(m, expected, rtol=1e-12, atol=1e-13)
        assert np.all(np.diff(m) >= 0.0)
        np.testing.assert_allclose(V @ np.diag(m) @ V.T, M, atol=1e-12)
        np.testing.assert_allclose(V.T @ V, np.eye(n), atol=1e-12)
        values, none = symmetric_eigen(M, vectors=False)
        assert none is None
        np.testing.assert_allclose(values, expected, rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("span", [(0.0, 0.5), (0.0123, 0.4567)])
def test_inertia_on_grid_is_the_table_at_every_sample(iiwa, span):
    """The tabulated decomposition is M₀ of the table's own eval at each
    t_k = k h inside the span (knots every 7 ms, so most samples are
    interpolated), and the grid covers exactly the samples inside."""
    h = 2e-3
    table = NominalFeedforwardTable.from_trajectory(
        iiwa, _sinusoid(7), np.arange(span[0], span[1] + 1e-9, 7e-3))
    first, last = table.time_span
    k_first, m, V = inertia_on_grid(table, h)
    K = m.shape[0]
    assert m.shape == (K, 7) and V.shape == (K, 7, 7) and K > 100
    assert k_first * h >= first and (k_first - 1) * h < first
    assert (k_first + K - 1) * h <= last and (k_first + K) * h > last
    for i in range(K):
        M0 = table.eval((k_first + i) * h)[0]
        np.testing.assert_allclose(m[i], np.linalg.eigvalsh(M0),
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(V[i] @ np.diag(m[i]) @ V[i].T, M0,
                                   atol=1e-11)


@pytest.mark.parametrize("remedy, net", [("boundary_layer", False),
                                         (True, False), (True, True)],
                         ids=["boundary_layer", "default", "default_net"])
def test_table_remedy_reads_the_grid_and_matches_the_reference(
        iiwa, monkeypatch, remedy, net):
    """At the sample instants t = k h the sampled controller with a table
    decomposes no matrix (the grid has it), and its update equals the
    reference's, which decomposes M₀(t_k) itself, to 1e-9; between
    samples it falls back to decomposing the table's M₀(t). The boundary
    layer needs the decomposition; the default remedy (the dead zone) its
    λ_min, for its safety net, only where the table's inertia floor does
    not rule the net out: with k_a = 50 the iiwa's lightest knot (λ_min
    above 1 kg m²) is far above h k_a = 0.05, and no sample decomposes
    anything; with h k_a at 1.5 times the floor (``net``), the samples
    off the grid do."""
    n, h = 7, 1e-3
    traj = _sinusoid(n)
    table = NominalFeedforwardTable.from_trajectory(
        iiwa, traj, np.linspace(0.0, 0.5, 51))
    floor = min(np.linalg.eigvalsh(M)[0] for M in table.M0)
    assert floor > 1.0
    params = RdacParams(k_a=1.5 * floor / h if net else 50.0)
    new = RobustAdaptiveController(iiwa, params, feedforward=table,
                                   sample_period=h, sampling_remedy=remedy)
    old = ReferenceRdac(iiwa, params, feedforward=table, sample_period=h,
                        sampling_remedy=remedy)
    reads = remedy == "boundary_layer" or net
    calls = []
    eigen = sample_inertia.symmetric_eigen

    def counting(*args, **kwargs):
        calls.append(1)
        return eigen(*args, **kwargs)
    monkeypatch.setattr(sample_inertia, "symmetric_eigen", counting)
    rng = np.random.default_rng(12)
    raised = 0
    for t in [k * h for k in (0, 1, 17, 250, 499, 500)] + [0.2504]:
        q_d, v_d, a_d = traj.eval(t)
        x_d = np.concatenate([q_d, v_d])
        x = x_d + 0.05 * rng.uniform(-1.0, 1.0, 2 * n)
        updates = []
        for system in (new, old):
            context = system.CreateDefaultContext()
            _fix(system, context, t, x, x_d, a_d)
            # Bounds large enough to raise ξ along light directions.
            system.set_adaptive_state(context, [40.0, 20.0, 5.0],
                                      [30.0, 10.0, 2.0])
            updates.append(system.EvalUniquePeriodicDiscreteUpdate(context))
        on_grid = t != 0.2504
        assert (len(calls) == 0) == (on_grid or not reads), t
        calls.clear()
        for group in range(2):
            expected = updates[1].get_vector(group).CopyToVector()
            np.testing.assert_allclose(
                updates[0].get_vector(group).CopyToVector(), expected,
                rtol=1e-9, atol=1e-9 * max(1.0, np.abs(expected).max()))
        T_r = updates[0].get_vector(1).CopyToVector()[2 * n:3 * n]
        e_s = updates[0].get_vector(1).CopyToVector()[3 * n:4 * n]
        phi = updates[0].get_vector(1).CopyToVector()[4 * n:]
        paper = -sum(p * p / (np.linalg.norm(e_s) * p + params.xi_alpha)
                     for p in phi) * e_s
        raised += not np.allclose(T_r, paper, rtol=1e-6)
    if reads:
        assert raised >= 3  # it acted, so M₀'s eigenvectors mattered
    else:  # the safety net cannot act on the iiwa (h k_a / λ_min ≤ 0.05)
        assert raised == 0


@pytest.fixture(scope="module")
def light_arms(tmp_path_factory):
    """The unseen three-link arm of tests/light_arm.py, nominal plants with
    its reflected rotor inertia and without: {True: plant, False: plant}."""
    folder = tmp_path_factory.mktemp("light_arms")
    return {rotor: load_plant(write_light_arm(
        folder / str(rotor), rotor_inertia=ROTOR_INERTIA if rotor else 0.0)[0])
        for rotor in (True, False)}


def test_inertia_floors_bound_every_lambda_min(light_arms):
    """The floors the sampled law's safety net is ruled out with: online,
    the smallest reflected rotor inertia (gear ratio² × rotor inertia, as
    the URDF has it; 0 without); with a table, the smallest λ_min over its
    knots. Both are below λ_min(M₀) at random configurations and at
    random times between the knots."""
    rng = np.random.default_rng(5)
    assert inertia_floor_of(light_arms[False]) == 0.0
    plant = light_arms[True]
    floor = inertia_floor_of(plant)
    assert floor == pytest.approx(GEAR_RATIO ** 2 * ROTOR_INERTIA,
                                  rel=1e-12)
    dynamics = ManipulatorDynamics(plant)
    smallest = [np.linalg.eigvalsh(dynamics.mass_matrix(q))[0]
                for q in rng.uniform(-np.pi, np.pi, (200, 3))]
    assert min(smallest) >= floor
    assert min(smallest) < 2.0 * floor  # a bound, and not a loose one
    for arm in light_arms.values():
        table = NominalFeedforwardTable.from_trajectory(
            arm, LIGHT_ARM_TRAJECTORY, np.linspace(0.0, 2.0, 21))
        knots = [np.linalg.eigvalsh(M)[0] for M in table.M0]
        table_floor = table_inertia_floor(table)
        assert table_floor == pytest.approx(min(knots), rel=1e-12)
        for t in rng.uniform(0.0, 2.0, 200):
            assert np.linalg.eigvalsh(table.eval(t)[0])[0] >= table_floor


def test_reads_sample_inertia():
    """The boundary layer reads M₀ at every sample; the dead zone only
    where h k_a > ρ × the floor (ρ = 1, ½ with a delay), since its safety
    net acts along the directions with h k_a > ρ m_i; the paper's law and
    the continuous law never."""
    h = 1e-3
    assert reads_sample_inertia("boundary_layer", h, 30.0, 1e3)
    assert not reads_sample_inertia(None, h, 30.0, 0.0)
    assert not reads_sample_inertia("dead_zone", None, 30.0, 0.0)
    # h k_a = 0.03: ruled out by a floor of 0.036 without a delay, not
    # with one (ρ floor = 0.018), nor by no floor at all.
    assert not reads_sample_inertia("dead_zone", h, 30.0, 0.036)
    assert reads_sample_inertia("dead_zone", h, 30.0, 0.036, True)
    assert reads_sample_inertia("dead_zone", h, 30.0, 0.0)
    assert reads_sample_inertia("dead_zone", h, 30.0, 0.0299)
    # At the limit itself the floor is not trusted (a margin of 1e-9 for
    # the rounding of a computed λ_min); just above it, it is.
    assert reads_sample_inertia("dead_zone", h, 30.0, 0.03)
    assert not reads_sample_inertia("dead_zone", h, 30.0, 0.03 * (1 + 1e-6))


@pytest.mark.parametrize("rotor", [True, False],
                         ids=["rotor_inertia", "no_rotor_inertia"])
def test_default_remedy_reads_no_inertia_where_the_floor_rules_the_net_out(
        light_arms, monkeypatch, rotor):
    """Online, on the light arm with its reflected rotor inertia (floor
    0.036 kg m² > h k_a = 0.03 at 1 kHz), the default remedy's samples
    compute no M₀ and decompose nothing, and equal the reference's (which
    decomposes M₀ at every sample and finds the net idle); without rotor
    inertia (floor 0) every sample computes M₀ and its λ_min, as before
    (and decomposes M₀ where the net acts: the light wrist's direction)."""
    plant = light_arms[rotor]
    h = 1e-3
    new = RobustAdaptiveController(plant, STUDY_PARAMS, sample_period=h)
    old = ReferenceRdac(plant, STUDY_PARAMS, sample_period=h)
    counts = {"mass_matrix": 0, "symmetric_eigen": 0}
    mass_matrix = ManipulatorDynamics.mass_matrix
    eigen = sample_inertia.symmetric_eigen

    def counting_mass_matrix(self, q):
        counts["mass_matrix"] += 1
        return mass_matrix(self, q)

    def counting_eigen(*args, **kwargs):
        counts["symmetric_eigen"] += 1
        return eigen(*args, **kwargs)
    rng = np.random.default_rng(9)
    contexts = [system.CreateDefaultContext() for system in (new, old)]
    for k in range(5):
        t = k * h
        q_d, v_d, a_d = LIGHT_ARM_TRAJECTORY.eval(t)
        x_d = np.concatenate([q_d, v_d])
        x = x_d + 0.02 * rng.uniform(-1.0, 1.0, 6)
        updates = []
        for system, context in zip((new, old), contexts):
            _fix(system, context, t, x, x_d, a_d)
            if k == 0:
                system.set_adaptive_state(context, [2.0, 1.0, 0.5],
                                          [1.0, 0.5, 0.2])
            with monkeypatch.context() as patch:
                if system is new:
                    patch.setattr(ManipulatorDynamics, "mass_matrix",
                                  counting_mass_matrix)
                    patch.setattr(sample_inertia, "symmetric_eigen",
                                  counting_eigen)
                updates.append(
                    system.EvalUniquePeriodicDiscreteUpdate(context))
        for group in range(2):
            expected = updates[1].get_vector(group).CopyToVector()
            np.testing.assert_allclose(
                updates[0].get_vector(group).CopyToVector(), expected,
                rtol=1e-9, atol=1e-9 * max(1.0, np.abs(expected).max()))
        for update, context in zip(updates, contexts):
            context.SetDiscreteState(update)
    if rotor:
        assert counts == {"mass_matrix": 0, "symmetric_eigen": 0}
    else:  # λ_min at every sample, and the eigenvectors where the net acts
        assert counts["mass_matrix"] == 5
        assert counts["symmetric_eigen"] >= 5


def test_sampled_outputs_run_no_python(two_link, monkeypatch):
    """Every output of the sampled controller is a held group read by C++
    state output ports (and a Demultiplexer): evaluating them after the
    initialization event calls no method of the Python leaf."""
    for delay in (False, True):
        ctrl = RobustAdaptiveController(two_link, RdacParams(),
                                        sample_period=1e-3,
                                        computation_delay=delay)
        context = ctrl.CreateDefaultContext()
        q_d, v_d, a_d = _sinusoid(2).eval(0.3)
        x_d = np.concatenate([q_d, v_d])
        _fix(ctrl, context, 0.3, x_d + 0.1, x_d, a_d)
        ctrl.set_adaptive_state(context, [1.0, 0.5, 0.2], [0.3, 0.2, 0.1])
        ctrl.ExecuteInitializationEvents(context)
        held = context.get_discrete_state(1).value()
        for name in dir(RobustTerm):
            if name.startswith("_") and callable(getattr(RobustTerm, name)) \
                    and not name.startswith("__"):
                monkeypatch.setattr(RobustTerm, name, None)
        values = {name: ctrl.GetOutputPort(name).Eval(context).copy()
                  for name in OUTPUTS}
        monkeypatch.undo()
        n = 2
        np.testing.assert_array_equal(values["generalized_force"], held[:n])
        np.testing.assert_array_equal(values["actuation"], held[:n])
        np.testing.assert_array_equal(values["nominal_torque"],
                                      held[n:2 * n])
        np.testing.assert_array_equal(values["robust_torque"],
                                      held[2 * n:3 * n])
        np.testing.assert_array_equal(values["sliding_variable"],
                                      held[3 * n:4 * n])
        np.testing.assert_array_equal(values["bound_estimates"], held[4 * n:])
        np.testing.assert_array_equal(
            values["adaptive_state"], context.get_discrete_state(0).value())
        assert np.all(values["robust_torque"] != 0.0)


def test_coulomb_block_without_its_state(two_link):
    """T_u without the Coulomb block's constant state is the same torque,
    and the block then has no state at all."""
    kwargs = dict(viscous=[0.5, 0.3], coulomb=[1.0, 0.6],
                  coulomb_velocity=0.05)
    with_state = UnstructuredUncertainty(2, **kwargs)
    without = with_state.without_coulomb_state()
    assert with_state.coulomb_state and not without.coulomb_state
    assert without.without_coulomb_state() is without
    assert with_state.CreateDefaultContext().num_continuous_states() == 1
    assert without.CreateDefaultContext().num_total_states() == 0
    assert not UnstructuredUncertainty(2, viscous=0.5).coulomb_state
    for v in ([0.02, -0.3], [1.5, 0.0]):
        x = np.concatenate([[0.1, 0.2], v])
        values = []
        for block in (with_state, without):
            context = block.CreateDefaultContext()
            block.GetInputPort("state").FixValue(context, x)
            values.append(block.torque(context))
        np.testing.assert_array_equal(values[0], values[1])
        np.testing.assert_allclose(values[1], with_state.T_u(0.0, np.array(v)),
                                   rtol=1e-13, atol=1e-13)


def test_discrete_loop_integrates_nothing(monkeypatch):
    """A discrete plant under the sampled RDAC: simulate_closed_loop drops
    the Coulomb block's constant state, so the simulator integrates
    nothing (0 derivative evaluations), and the run is the run with the
    state kept, to the last bit. The IDC loop (Drake's PID has continuous
    state) keeps it, and runs."""
    setup = two_link_setup()
    nominal = load_plant(setup.robot.nominal_url)

    def run(controller):
        return simulate_closed_loop(
            setup.robot.true_url, controller, setup.trajectory,
            duration=0.3, time_step=1e-3, log_period=5e-3,
            uncertainty=UnstructuredUncertainty(2, viscous=0.5, coulomb=1.0),
            initial_error=setup.initial_error)

    def rdac():
        return RobustAdaptiveController(nominal, RdacParams(),
                                        sample_period=1e-3)
    lean = run(rdac())
    assert lean.num_derivative_evaluations == 0
    with monkeypatch.context() as patch:
        patch.setattr(UnstructuredUncertainty, "without_coulomb_state",
                      lambda self: self)
        kept = run(rdac())
    assert kept.num_derivative_evaluations > 0
    assert lean.num_steps == kept.num_steps
    np.testing.assert_array_equal(lean.t, kept.t)
    np.testing.assert_array_equal(lean.q, kept.q)
    np.testing.assert_array_equal(lean.tau, kept.tau)
    np.testing.assert_array_equal(lean.tau_u, kept.tau_u)
    assert np.any(lean.tau_u != 0.0)
    idc = run(make_idc(nominal, RdacParams(), setup.trajectory.eval(0.0)[0]))
    assert idc.num_derivative_evaluations > 0
    assert np.max(np.abs(lean.e[lean.t >= 0.2])) < 0.05


def test_finite_but_huge_inputs_raise_instead_of_aborting():
    """q = 1e308 and q_d = -1e308 are finite, but e = q - q_d is not: the
    inverse dynamics would get a non-finite state and abort the process (a
    DRAKE_DEMAND). The controller raises first, naming the cause. Run in a
    child process, so that an abort fails this test instead of killing the
    test run."""
    import subprocess
    import sys
    import textwrap
    code = textwrap.dedent("""
        import numpy as np
        from rsdac_drake import RdacParams, RobustAdaptiveController, load_plant
        from rsdac_drake.study.demo import two_link_setup
        plant = load_plant(two_link_setup().robot.nominal_url)
        for kwargs in ({"sample_period": 1e-3}, {}):
            ctrl = RobustAdaptiveController(plant, RdacParams(), **kwargs)
            ctx = ctrl.CreateDefaultContext()
            ctrl.GetInputPort("estimated_state").FixValue(
                ctx, np.array([1e308, 0.0, 0.0, 0.0]))
            ctrl.GetInputPort("desired_state").FixValue(
                ctx, np.array([-1e308, 0.0, 0.0, 0.0]))
            ctrl.GetInputPort("desired_acceleration").FixValue(ctx, np.zeros(2))
            try:
                if kwargs:
                    ctrl.ExecuteInitializationEvents(ctx)
                else:
                    ctrl.GetOutputPort("generalized_force").Eval(ctx)
            except RuntimeError as error:
                assert "too large" in str(error), error
                print("raised")
    """)
    result = subprocess.run([sys.executable, "-W", "ignore", "-c", code],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.split() == ["raised", "raised"]
