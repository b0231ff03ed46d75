"""Metrics that say what a run did: the limit in force after a derating,
the sample that crossed the error cap, "n/a" after settling for a run that
ended before it, per-event returns late in a window, and a sampled
controller's torque, logged once per hold, exactly."""

import types

import numpy as np
import pytest
from pydrake.systems.framework import BasicVector, LeafSystem

from rsdac_drake.study import cli
from rsdac_drake.sim.closed_loop import (ClosedLoopLog, hold_period_of,
                                     simulate_closed_loop)
from rsdac_drake.sim.events import (Derate, Impact, derate_factors,
                                event_metrics, limits_in_force)
from rsdac_drake.analysis.metrics import (TorqueSamples, all_metrics,
                                 peak_torque_ratio, saturation_fraction,
                                 torque_energy, torque_total_variation)
from rsdac_drake.study.results import markdown_table
from rsdac_drake.control.sampling import sample_and_hold
from rsdac_drake.sim.trajectories import SinusoidalTrajectory

# A rotor about a vertical axis (no gravity torque, no damping): one joint,
# I = 0.01 kg m², an effort limit of 1 N m.
INERTIA = 0.01
ROTOR_URDF = f"""<?xml version="1.0"?>
<robot name="rotor">
  <link name="world"/>
  <link name="base"/>
  <joint name="weld" type="fixed">
    <parent link="world"/>
    <child link="base"/>
  </joint>
  <link name="disk">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0"
               izz="{INERTIA}"/>
    </inertial>
  </link>
  <joint name="spin" type="revolute">
    <parent link="base"/>
    <child link="disk"/>
    <axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="1.0" velocity="1000"/>
  </joint>
  <transmission name="t_spin">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="spin">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="m_spin"><mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
</robot>
"""


def _log(t, e, tau, events=(), **kw):
    n = e.shape[1]
    zeros = np.zeros_like(e)
    return ClosedLoopLog(name="x", t=t, q=e, v=zeros, q_d=zeros, v_d=zeros,
                         a_d=zeros, tau=tau, tau_u=np.zeros((t.size, n)),
                         diagnostics={}, wall_time=0.0, num_steps=0,
                         events=list(events), **kw)


# ---- the limit in force ---------------------------------------------------
def test_saturation_counts_against_the_derated_limit():
    # Rated 200 N m on both joints; joint 1 derated to 0.6 (120 N m) at 0.5 s;
    # joint 1 commands a constant 150 N m, joint 2 50 N m.
    t = np.linspace(0.0, 1.0, 1001)
    tau = np.column_stack([np.full(t.size, 150.0), np.full(t.size, 50.0)])
    events = [Derate(at=0.5, factor=0.6, joints=[1])]
    limits = limits_in_force(events, t, [200.0, 200.0])
    assert limits.shape == (t.size, 2)
    assert np.all(limits[t < 0.5] == [200.0, 200.0])
    assert np.all(limits[t >= 0.5] == [120.0, 200.0])
    # At or above 120 N m over [0.5, 1]: half the run (trapezoidal weights,
    # the sample at 0.5 counts in full: 500.5 of 1000 intervals).
    assert saturation_fraction(t, tau, limits) == pytest.approx(0.5005)
    assert peak_torque_ratio(tau, limits) == pytest.approx(150.0 / 120.0)
    # Against the rated limit it would read 0 and 0.75.
    assert saturation_fraction(t, tau, [200.0, 200.0]) == 0.0
    # metrics.json (the command line) uses the limit in force.
    log = _log(t, np.zeros((t.size, 2)), tau, events)
    scenario = types.SimpleNamespace(settle_time=0.2, ball_radius=0.01,
                                     error_cap=3.0, description="",
                                     duration=1.0, seed=0)
    entry = cli.collect_metrics("s", scenario, {"x": log}, {},
                                np.array([200.0, 200.0]))["controllers"]["x"]
    assert entry["metrics"]["saturation_fraction"] == pytest.approx(0.5005)
    assert entry["metrics"]["peak_torque_ratio"] == pytest.approx(1.25)


def test_derate_factors_are_what_the_run_applies():
    events = [Derate(at=0.2, factor=0.5), Derate(at=0.4, factor=0.25,
                                                 joints=[2])]
    assert list(derate_factors(events, 0.1, 2)) == [1.0, 1.0]
    assert list(derate_factors(events, 0.2, 2)) == [0.5, 0.5]
    assert list(derate_factors(events, 0.5, 2)) == [0.5, 0.25]


# ---- stopped runs -----------------------------------------------------------
def test_after_settling_metrics_are_none_for_a_run_that_ended_before():
    t = np.linspace(0.0, 0.5, 251)
    e = np.column_stack([0.1 * np.exp(-5.0 * t)])
    m = all_metrics(t, e, np.ones((t.size, 1)), settle_time=1.0,
                    ball_radius=0.05)
    assert m["rms_error"] is None and m["max_error"] is None
    assert m["max_error_whole_run"] == pytest.approx(0.1)
    table = markdown_table({"controllers": {"x": {
        "metrics": m, "diverged": False, "wall_time": 0.1,
        "status": "diverged", "stopped_at": 0.5}}})
    row = table.splitlines()[2]
    assert row.startswith("| x | diverged at t = 0.5 s | n/a | n/a |")


# ---- per-event return into the ball ----------------------------------------
def test_event_time_to_ball_counts_a_return_late_in_the_window():
    # An impact at 0.2 s: ‖e‖ is 0.5 until 0.93 s, then 0.001 to the end (1 s):
    # back in the ball 0.73 s after the event, within the window's last fifth.
    t = np.round(np.arange(0.0, 1.0 + 1e-9, 0.01), 10)
    e = np.where(t < 0.93, 0.5, 0.001).reshape(-1, 1)
    e[t < 0.2] = 0.001
    log = _log(t, e, np.zeros_like(e), [Impact(at=0.2, torque=[1.0])])
    row, = event_metrics(log, ball_radius=0.01)
    assert row["time_to_ball"] == pytest.approx(0.73)
    # "never" exactly when the window's last sample is outside.
    e[-1] = 0.5
    row, = event_metrics(_log(t, e, np.zeros_like(e),
                              [Impact(at=0.2, torque=[1.0])]), 0.01)
    assert row["time_to_ball"] == "never"


# ---- a sampled controller's torque -------------------------------------------
class FlipController(LeafSystem):
    """T(t) = A (-1)^k with k = round(t / h), whatever the state: sampled
    every h, each hold is the opposite of the last."""

    def __init__(self, amplitude: float, period: float):
        super().__init__()
        self._a, self._h = amplitude, period
        self.DeclareVectorInputPort("estimated_state", BasicVector(2))
        self.DeclareVectorInputPort("desired_state", BasicVector(2))
        self.DeclareVectorInputPort("desired_acceleration", BasicVector(1))
        self.DeclareVectorOutputPort("generalized_force", BasicVector(1),
                                     self._calc)

    def _calc(self, context, output):
        k = int(np.floor(context.get_time() / self._h + 0.5))
        output.SetFromVector([self._a * (-1.0) ** k])


H, A, DURATION = 1e-3, 2.0, 0.05


@pytest.fixture(scope="module")
def flip_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("rotor") / "rotor.urdf"
    path.write_text(ROTOR_URDF, encoding="utf-8")
    controller = sample_and_hold(FlipController(A, H), H)
    assert hold_period_of(controller) == H
    trajectory = SinusoidalTrajectory(q0=[0.0], amplitude=[0.0],
                                      frequency=[1.0])
    return simulate_closed_loop(str(path), controller, trajectory,
                                duration=DURATION, log_period=2 * H)


def test_sampled_torque_is_logged_once_per_hold(flip_log):
    log = flip_log
    holds = 50  # [0, h), [h, 2h), ..., [49h, 50h)
    np.testing.assert_allclose(log.t_holds, np.arange(holds) * H, atol=1e-12)
    expected = A * (-1.0) ** np.arange(holds)
    np.testing.assert_array_equal(log.tau_holds[:, 0], expected)
    assert log.hold_end == pytest.approx(DURATION)
    # The 2 ms log sees one hold in two: the same sign at every sample
    # after the first (the hold before each publish is an odd one).
    assert np.all(log.tau[1:, 0] == -A)
    # By hand: 49 sign changes of 2A each; ∫T² dt = A² · 0.05 s; saturated
    # (|T| = 2 ≥ 1 N m) all the time; peak 2, peak ratio 2.
    torque = log.torque_samples()
    m = all_metrics(log.t, log.e, log.tau, 0.01, 0.01, [1.0],
                    torque=torque)
    assert m["torque_total_variation"] == pytest.approx(49 * 2 * A)
    assert m["torque_total_variation_rate"] == pytest.approx(
        49 * 2 * A / DURATION)
    assert m["torque_energy"] == pytest.approx(A ** 2 * DURATION)
    assert m["saturation_fraction"] == pytest.approx(1.0)
    assert m["peak_torque"] == A and m["peak_torque_ratio"] == A
    # The decimated log would say almost nothing moved.
    assert torque_total_variation(log.tau) == pytest.approx(A)
    assert torque_energy(*torque) == pytest.approx(A ** 2 * DURATION)
    entry = cli.torque_metrics_source(log)
    assert entry == {"from": "holds", "period": H}


def test_logged_velocity_is_the_instant_value_of_the_ripple(flip_log):
    # Hold k (+A for even k) changes v by ±A h / I: v is 0 at every even
    # multiple of h (the 2 ms log's samples) and A h / I in between, so the
    # logged v reads 0 while the log's finite difference of q reads the
    # mean A h / (2 I): both exact, the difference is the ripple.
    log = flip_log
    np.testing.assert_allclose(log.v[:, 0], 0.0, atol=1e-9)
    dq = np.diff(log.q[:, 0]) / np.diff(log.t)
    np.testing.assert_allclose(dq, A * H / (2 * INERTIA), rtol=1e-6)


# ---- what "the same run before the event" means -------------------------------
def test_before_an_event_the_run_is_the_periodic_run_bit_for_bit():
    from rsdac_drake.sim.closed_loop import make_controller
    from rsdac_drake.sim.events import Payload
    from rsdac_drake.control.params import RdacParams
    from rsdac_drake.sim.robots import get_robot, load_plant
    from rsdac_drake.sim.uncertainty import UnstructuredUncertainty
    robot = get_robot("two_link")
    nominal = load_plant(robot.nominal_url)
    trajectory = SinusoidalTrajectory(q0=[0.3, 0.5], amplitude=[0.6, 0.8],
                                      frequency=[0.25, 0.35])

    def run(events, log_mode):
        controller = make_controller("idc", nominal, RdacParams(),
                                     q_ref=trajectory.eval(0.0)[0])
        return simulate_closed_loop(
            robot.true_url, controller, trajectory, duration=0.5,
            uncertainty=UnstructuredUncertainty(2, viscous=0.5, coulomb=1.0),
            initial_error=[0.05, -0.05], events=events, log_mode=log_mode)

    at = 0.4
    with_event = run([Payload(at=at, mass=2.0)], "auto")
    assert with_event.log_mode == "periodic"  # a run with events always is
    periodic, dense = run(None, "periodic"), run(None, "auto")
    assert dense.log_mode == "dense"
    k = int(np.searchsorted(periodic.t, at))
    for key in ("t", "q", "v", "tau"):
        np.testing.assert_array_equal(getattr(with_event, key)[:k],
                                      getattr(periodic, key)[:k])
    # The default mode's run without the event takes other integrator
    # steps: the same within the integrator's accuracy (1e-4), not bit for
    # bit.
    np.testing.assert_array_equal(dense.t[:k], periodic.t[:k])
    dq = np.abs(dense.q[:k] - with_event.q[:k]).max()
    assert 0.0 < dq < 1e-4
    assert np.abs(dense.v[:k] - with_event.v[:k]).max() < 1e-3
    assert np.abs(dense.tau[:k] - with_event.tau[:k]).max() < 0.05


def test_torques_png_draws_the_limit_in_force_and_the_holds(
        flip_log, tmp_path, monkeypatch):
    from rsdac_drake.study import plots
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig))
    t = np.linspace(0.0, 1.0, 101)
    tau = np.column_stack([np.full(t.size, 150.0)])
    derated = _log(t, np.zeros((t.size, 1)), tau,
                   [Derate(at=0.5, factor=0.6)])
    plots.plot_torques([derated], tmp_path / "t.png", np.array([200.0]))
    ax = figures[-1].axes[0]
    limit = [line for line in ax.get_lines()
             if line.get_label() == "effort limit in force"]
    assert len(limit) == 2
    upper = max(limit, key=lambda line: line.get_ydata().max())
    y = np.asarray(upper.get_ydata())
    assert np.all(y[t < 0.5] == 200.0) and np.all(y[t >= 0.5] == 120.0)
    # A sampled run: its holds as steps, every hold's sign.
    plots.plot_torques([flip_log], tmp_path / "f.png", None)
    line, = [line for line in figures[-1].axes[0].get_lines()
             if line.get_drawstyle() == "steps-post"]
    np.testing.assert_array_equal(line.get_ydata()[:-1],
                                  flip_log.tau_holds[:, 0])


def test_event_window_torque_of_a_sampled_run_is_taken_from_its_holds(
        flip_log):
    import copy
    log = copy.copy(flip_log)
    log.events = [Impact(at=0.0205, torque=[0.0]), Impact(at=0.04,
                                                          torque=[0.0])]
    first, second = event_metrics(log, ball_radius=1.0)
    # [0.0205, 0.04): half of hold 20, holds 21..39 whole: 19.5 h of A².
    assert first["torque_energy"] == pytest.approx(A ** 2 * 19.5 * H)
    assert first["peak_torque"] == A
    # [0.04, 0.05]: holds 40..49.
    assert second["torque_energy"] == pytest.approx(A ** 2 * 10 * H)
