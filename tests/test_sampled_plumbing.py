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

from rdac_reference import ReferenceRdac
from rsdac_drake import (NominalFeedforwardTable, RdacParams,
                         RobustAdaptiveController, SinusoidalTrajectory,
                         UnstructuredUncertainty, load_plant, make_idc,
                         simulate_closed_loop)
import rsdac_drake.control.robust_term as robust_term
from rsdac_drake.study.demo import two_link_setup
from rsdac_drake.control.robust_term import (RobustTerm, inertia_on_grid,
                                     symmetric_eigen)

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


@pytest.mark.parametrize("remedy", ["boundary_layer", True],
                         ids=["boundary_layer", "default"])
def test_table_remedy_reads_the_grid_and_matches_the_reference(
        iiwa, monkeypatch, remedy):
    """At the sample instants t = k h the sampled controller with a table
    decomposes no matrix (the grid has it), and its update equals the
    reference's, which decomposes M₀(t_k) itself, to 1e-9; between
    samples it falls back to decomposing the table's M₀(t). The boundary
    layer needs the decomposition; the default remedy (the dead zone) its
    λ_min, for its safety net."""
    n, h = 7, 1e-3
    traj = _sinusoid(n)
    table = NominalFeedforwardTable.from_trajectory(
        iiwa, traj, np.linspace(0.0, 0.5, 51))
    params = RdacParams(k_a=50.0)
    new = RobustAdaptiveController(iiwa, params, feedforward=table,
                                   sample_period=h, sampling_remedy=remedy)
    old = ReferenceRdac(iiwa, params, feedforward=table, sample_period=h,
                        sampling_remedy=remedy)
    calls = []
    eigen = robust_term.symmetric_eigen

    def counting(*args, **kwargs):
        calls.append(1)
        return eigen(*args, **kwargs)
    monkeypatch.setattr(robust_term, "symmetric_eigen", counting)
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
        assert (len(calls) == 0) == on_grid, t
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
    if remedy == "boundary_layer":
        assert raised >= 3  # it acted, so M₀'s eigenvectors mattered
    else:  # the safety net does not act on the iiwa (h k_a / λ_min ≈ 0.04)
        assert raised == 0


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
