"""The checks before a run for every controller kind
(rsdac_drake.analysis.prerun_checks, scenarios.design_checks, campaign
.campaign_warnings), on an unseen four-joint arm with a light wrist
(tests/light_wrist_arm.py).

The linearized loop is checked against the finite-difference Jacobian of
the whole Drake closed loop, the sampled map against the exact zero-order
hold and a one-joint closed form, the sampled verdict against simulations,
the trajectory checks against closed-form crossings and Drake's gravity."""

import warnings

import numpy as np
import pytest
import scipy.linalg
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from light_wrist_arm import (TOOL_MASS, WRIST_INERTIA, scenario_text,
                             write_light_wrist_arm)
from rsdac_drake.study import campaign as cp
from rsdac_drake.study import cli
from rsdac_drake.baselines.classical import (PdGravityController, SlidingModeController,
                                   make_idc, matched_idc_gains,
                                   matched_pd_gains)
from rsdac_drake.sim.closed_loop import make_controller
from rsdac_drake.control.dynamics import ManipulatorDynamics
from rsdac_drake.control.params import RdacParams
from rsdac_drake.analysis.prerun_checks import (LimitViolation, LoopCheck,
                                       TorqueDemand, check_loop,
                                       check_torque_demand,
                                       check_trajectory_limits,
                                       feedback_gains, loop_matrix,
                                       sampled_loop_matrix)
from rsdac_drake.sim.robots import Mismatch, add_plant, load_plant, load_true_plant
from rsdac_drake.analysis.sampling_check import SamplingCheck
from rsdac_drake.study.scenarios import (ScenarioError, design_checks,
                                   design_warnings, load_scenario,
                                   run_scenario)
from rsdac_drake.baselines.slotine_li import SlotineLiGains
from rsdac_drake.sim.trajectories import SinusoidalTrajectory

POSE = np.array([0.0, 0.5, -0.8, 0.3])
TOOL = dict(payload_mass=TOOL_MASS, payload_link="wrist_link",
            payload_offset=[0.2, 0.0, 0.0])
MISMATCH_YAML = ("  mismatch: {payload_mass: 1.0, payload_link: wrist_link, "
                 "payload_offset: [0.2, 0, 0]}\n")


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    folder = tmp_path_factory.mktemp("light_wrist")
    nominal, true = write_light_wrist_arm(folder)
    return folder, nominal, true


def _trajectory():
    return SinusoidalTrajectory(q0=POSE, amplitude=[0.3, 0.2, 0.3, 0.4],
                                frequency=[0.2, 0.25, 0.3, 0.4])


def _jacobian(controller, url, q, mismatch=None):
    """∂(q̇, v̇)/∂(q, v) of the true plant in the closed loop with
    ``controller`` holding q_d = q, q̇_d = q̈_d = 0, by central differences
    of Drake's time derivatives at (q, 0)."""
    n = q.size
    builder = DiagramBuilder()
    plant, _ = add_plant(builder, url, mismatch=mismatch)
    c = builder.AddSystem(controller)
    builder.Connect(plant.get_state_output_port(),
                    c.GetInputPort("estimated_state"))
    builder.Connect(c.GetOutputPort("actuation"),
                    plant.get_actuation_input_port())
    desired = builder.AddSystem(ConstantVectorSource(
        np.concatenate([q, np.zeros(n)])))
    acceleration = builder.AddSystem(ConstantVectorSource(np.zeros(n)))
    builder.Connect(desired.get_output_port(),
                    c.GetInputPort("desired_state"))
    builder.Connect(acceleration.get_output_port(),
                    c.GetInputPort("desired_acceleration"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    if mismatch is not None:
        mismatch.apply(plant, plant_context,
                       plant.GetModelInstanceByName("arm4w_nominal"))
    x0 = np.concatenate([q, np.zeros(n)])
    J = np.zeros((2 * n, 2 * n))
    for j in range(2 * n):
        columns = []
        for sign in (1.0, -1.0):
            x = x0.copy()
            x[j] += sign * 1e-6
            plant.SetPositionsAndVelocities(plant_context, x)
            columns.append(plant.EvalTimeDerivatives(plant_context)
                           .CopyToVector())
        J[:, j] = (columns[0] - columns[1]) / 2e-6
    return J


@pytest.mark.parametrize("kind", ["idc", "pd_gravity", "sliding_mode",
                                  "slotine_li"])
def test_loop_matrix_is_the_closed_loop_jacobian(arm, kind):
    _, nominal_path, true_path = arm
    nominal = load_plant(nominal_path.as_uri())
    params = RdacParams()
    kp = kd = None
    layer = 0.0
    if kind == "idc":
        kp, kd = matched_idc_gains(nominal, params, POSE)
        controller = make_idc(nominal, params, POSE)
    elif kind == "pd_gravity":
        kp, kd = matched_pd_gains(nominal, params, POSE)
        controller = PdGravityController(nominal, kp, kd)
    elif kind == "sliding_mode":
        controller = SlidingModeController(nominal, params, [5.0],
                                           boundary_layer=0.5)
        layer = 5.0 / 0.5
    else:
        controller = make_controller("slotine_li", nominal, params,
                                     slotine_li=SlotineLiGains())
    J = _jacobian(controller, true_path.as_uri(), POSE)
    M0 = ManipulatorDynamics(nominal).mass_matrix(POSE)
    M = ManipulatorDynamics(load_plant(true_path.as_uri())).mass_matrix(POSE)
    A = loop_matrix(M, *feedback_gains(kind, M0, params, kp=kp, kd=kd,
                                       layer_gain=layer))
    eig_J, eig_A = np.linalg.eigvals(J), np.linalg.eigvals(A)
    # The fastest rate (stiffness) to 0.1 %, the slowest decay (stability)
    # to 1 1/s (gravity's stiffness, dropped in A, is that small).
    assert np.max(np.abs(eig_A)) == pytest.approx(np.max(np.abs(eig_J)),
                                                  rel=1e-3)
    assert np.max(eig_A.real) == pytest.approx(np.max(eig_J.real), abs=1.0)
    assert np.max(eig_J.real) < 0.0


def test_matched_idc_gains_unstable_on_the_true_arm_are_warned(arm):
    """The light wrist's matched-pole IDC gains (k_p 51,282 on the wrist,
    291 on the yaw) with a 1 kg tool on the true wrist: check_loop finds a
    growing mode, and so does the Jacobian of the Drake closed loop at the
    pose it names."""
    _, nominal_path, _ = arm
    nominal = load_plant(nominal_path.as_uri())
    params = RdacParams()
    kp, _ = matched_idc_gains(nominal, params, POSE)
    assert kp[3] == pytest.approx(10 * 20 / WRIST_INERTIA)
    mismatch = Mismatch(**TOOL)
    true, context = load_true_plant(nominal_path.as_uri(), mismatch)
    trajectory = _trajectory()
    check = check_loop("idc", nominal, params, trajectory, true_plant=true,
                       true_context=context, q_ref=POSE, duration=5.0)
    assert isinstance(check, LoopCheck)
    assert not check.stable_on_true and check.max_real > 10.0
    assert "unstable on the true robot" in check.warning
    assert "equal gains on every joint" in check.warning
    q = trajectory.eval(check.time)[0]
    J = _jacobian(make_idc(nominal, params, POSE), nominal_path.as_uri(), q,
                  mismatch)
    assert np.max(np.linalg.eigvals(J).real) == pytest.approx(
        check.max_real, rel=0.05)
    # PD + gravity and the T^n kinds have symmetric torque-level gains:
    # stable for any inertia error.
    for kind in ("pd_gravity", "sliding_mode", "slotine_li"):
        other = check_loop(kind, nominal, params, trajectory,
                           true_plant=true, true_context=context,
                           q_ref=POSE, duration=5.0)
        assert other.stable_on_true, kind


def test_sampled_map_is_the_exact_zero_order_hold():
    rng = np.random.default_rng(4)
    n, h = 3, 2e-3
    root = rng.normal(size=(n, n))
    M = root @ root.T + n * np.eye(n)
    K_P = np.diag(rng.uniform(50, 200, n))
    K_D = np.diag(rng.uniform(5, 20, n)) + 0.1 * M
    # Exact discretization of ẋ = [[0, I], [0, 0]] x + [0; M⁻¹] u.
    big = np.zeros((3 * n, 3 * n))
    big[:n, n:2 * n] = np.eye(n)
    big[n:2 * n, 2 * n:] = np.linalg.inv(M)
    E = scipy.linalg.expm(big * h)
    Phi, Gamma = E[:2 * n, :2 * n], E[:2 * n, 2 * n:]
    K = np.hstack([K_P, K_D])
    np.testing.assert_allclose(sampled_loop_matrix(M, K_P, K_D, h),
                               Phi - Gamma @ K, rtol=1e-12, atol=1e-12)
    # One joint, a velocity gain only: eigenvalues {1, 1 − g} (g = h k/m),
    # with a delay {1, roots of z² − z + g}: stable below g = 2, 1.
    m, k = 0.5, 400.0
    for g, delay in ((1.99, False), (2.01, False), (0.99, True),
                     (1.01, True)):
        F = sampled_loop_matrix(np.array([[m]]), np.array([[0.0]]),
                                np.array([[k]]), g * m / k, delay)
        eig = np.sort(np.abs(np.linalg.eigvals(F)))
        expected = ([abs(1 - g), 1.0] if not delay else
                    np.abs(np.roots([1, -1, g])).tolist() + [1.0])
        np.testing.assert_allclose(sorted(eig), sorted(expected),
                                   atol=1e-9)
        assert (max(eig) < 1.0 + 1e-12 and abs(1 - g) < 1) == (
            g < (1.0 if delay else 2.0))


def _sampled_smc(arm, h, duration=0.3):
    folder, nominal, true = arm
    path = folder / f"smc_{h}.yaml"
    path.write_text(scenario_text(
        nominal, true, f"  - {{kind: sliding_mode, sample_period: {h}}}",
        duration=duration))
    return load_scenario(path)


def test_sampled_sliding_mode_check_agrees_with_simulation(arm):
    """At 1 kHz the sliding-mode PD part on the light wrist is outside its
    sampled stable region (ρ(F) > 1), at 2 kHz inside: the runs agree
    (a wrist torque over 100 times its 30 N m limit, against a few times
    the sliding bound)."""
    results = {}
    for h in (1e-3, 5e-4):
        scenario = _sampled_smc(arm, h)
        (loop,) = [c.check for c in design_checks(scenario)
                   if isinstance(c.check, LoopCheck)]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            log = run_scenario(scenario)["sliding_mode"]
        results[h] = (loop, float(np.max(np.abs(log.tau[:, 3]))))
    unstable, peak_fast = results[1e-3]
    stable, peak_slow = results[5e-4]
    assert unstable.sampled_radius > 1.0 and not unstable.sampled_stable
    assert "sample faster" in unstable.warning
    assert 5e-4 < unstable.max_sample_period < 1e-3
    assert stable.sampled_stable and stable.warning is None
    assert peak_fast > 100 * 30.0
    # Inside the region the ±ρ₀ = 30 N m switching term chatters on top of
    # a bounded PD part: a few times ρ₀, not a runaway.
    assert peak_slow < 4 * 30.0


def test_trajectory_limits_name_joint_time_and_value(tmp_path):
    nominal_path, _ = write_light_wrist_arm(tmp_path, effort_scale=0.1)
    plant = load_plant(nominal_path.as_uri())
    # Wrist: 1.8 + 0.4 sin(π t) crosses its upper limit 2.0 at t = 1/6 s,
    # peaks at 2.2 at t = 0.5 s. Elbow: 0.3 sin(8π t) has q̇_d(0) = 2.4π
    # rad/s against 4. Shoulder held at 0 (horizontal): its feedforward
    # (gravity and the elbow's Coriolis torque, Drake's inverse dynamics)
    # is above 15 N m (effort_scale 0.1).
    trajectory = SinusoidalTrajectory(q0=[0.0, 0.0, 0.0, 1.8],
                                      amplitude=[0.0, 0.0, 0.3, 0.4],
                                      frequency=[0.0, 0.0, 4.0, 0.5])
    found = {(v.quantity, v.joint): v for v in check_trajectory_limits(
        trajectory, plant, plant, 1.0)}
    # (The elbow's 4 Hz motion also needs more than its 6 N m.)
    assert set(found) == {("position", "wrist"), ("velocity", "elbow"),
                          ("feedforward torque", "shoulder"),
                          ("feedforward torque", "elbow")}
    wrist = found["position", "wrist"]
    assert isinstance(wrist, LimitViolation)
    assert wrist.limit == 2.0
    assert wrist.time == pytest.approx(1 / 6, abs=1.1e-3)
    assert wrist.worst_value == pytest.approx(2.2, abs=1e-6)
    assert wrist.worst_time == pytest.approx(0.5, abs=1e-3)
    assert "'wrist'" in wrist.message and "t = 0.167" in wrist.message
    elbow = found["velocity", "elbow"]
    assert elbow.time == 0.0 and elbow.limit == 4.0
    assert abs(elbow.worst_value) == pytest.approx(2.4 * np.pi, rel=1e-6)
    context = plant.CreateDefaultContext()
    q, v, a = trajectory.eval(0.0)
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    torque = (plant.CalcInverseDynamics(context, a, MultibodyForces(plant))
              - plant.CalcGravityGeneralizedForces(context))[1]
    shoulder = found["feedforward torque", "shoulder"]
    assert shoulder.time == 0.0 and shoulder.limit == pytest.approx(
        np.sign(torque) * 15.0)
    assert shoulder.value == pytest.approx(torque, rel=1e-9)


def _limit_scenario(arm, extra="", controllers="  - {kind: idc}",
                    robot_extra="", duration=0.2):
    folder, nominal, true = arm
    text = scenario_text(nominal, nominal, controllers, duration=duration,
                         extra=extra)
    text = text.replace("q0: [0.0, 0.5, -0.8, 0.3]",
                        "q0: [0.0, 0.5, -0.8, 1.8]").replace(
        "frequency: [0.2, 0.25, 0.3, 0.4]", "frequency: [0.2, 0.25, 0.3, 0.5]")
    text = text.replace("robot:\n", "robot:\n" + robot_extra)
    path = folder / "limits.yaml"
    path.write_text(text)
    return path


def test_limit_violation_warns_for_every_controller_and_strict_errors(
        arm, tmp_path, capsys):
    path = _limit_scenario(arm)
    messages = design_warnings(load_scenario(path))
    assert any(m.startswith("trajectory: q_d of joint 'wrist' leaves its "
                            "position limit 2") for m in messages)
    strict = _limit_scenario(arm, extra="strict: true")
    scenario = load_scenario(strict)
    with pytest.raises(ScenarioError, match="'wrist'.*strict: true|strict: "
                       "true.*'wrist'"):
        run_scenario(scenario)
    assert cli.main(["run", str(strict), "--out",
                     str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "rsdac-drake: error:" in err and "'wrist'" in err
    assert str(strict) in err
    assert not (tmp_path / "out").exists()


def test_continuous_plant_ignores_joint_limits_discrete_plant_stops(arm):
    """What docs/warnings.md says: the continuous plant tracks q_d through
    the wrist's 2 rad limit; the discrete one stops at it."""
    peaks = {}
    for step in (0.0, 0.001):
        path = _limit_scenario(
            arm, controllers="  - {kind: pd_gravity, gains: {k_a: 1.0}}",
            robot_extra=f"  time_step: {step}\n", duration=0.8)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            log = run_scenario(load_scenario(path))["pd_gravity"]
        assert not log.diverged
        peaks[step] = float(np.max(log.q[:, 3]))
    assert peaks[0.0] > 2.1
    assert peaks[0.001] < 2.01


def test_continuous_law_on_a_discrete_plant_is_checked_at_its_step(arm):
    folder, nominal, true = arm
    path = folder / "discrete.yaml"
    path.write_text(scenario_text(
        nominal, true, "  - {kind: rdac}\n  - {kind: pd_gravity}",
        extra="").replace("robot:\n", "robot:\n  time_step: 0.001\n"))
    found = design_checks(load_scenario(path))
    (sampled,) = [c for c in found if isinstance(c.check, SamplingCheck)]
    assert sampled.label == "rdac"
    assert sampled.check.sample_period == 0.001
    assert sampled.check.sampling_remedy is None   # the paper's law as is
    assert "use 'sample_period: 0.001' for the sampled law" in (
        sampled.message.lower())
    (pd,) = [c for c in found if isinstance(c.check, LoopCheck)]
    # h k_d / m on the wrist: 1e-3 × 20 / 0.0039 ≈ 5 > 2.
    assert pd.check.sample_period == 0.001 and not pd.check.sampled_stable
    assert "discrete plant (time_step 0.001 s)" in pd.message


def test_torque_demand_counts_the_sliding_bound_and_the_initial_error(arm):
    _, nominal_path, true_path = arm
    nominal = load_plant(nominal_path.as_uri())
    true = load_plant(true_path.as_uri())
    params = RdacParams()
    trajectory = _trajectory()
    e0 = np.array([0.0, 0.0, 0.0, 0.02])
    demand = check_torque_demand("sliding_mode", nominal, params, trajectory,
                                 true_plant=true, initial_error=e0,
                                 sliding_bound=[30.0])
    assert isinstance(demand, TorqueDemand)
    q, v, a = trajectory.eval(0.0)
    plant_context = nominal.CreateDefaultContext()
    nominal.SetPositions(plant_context, q)
    nominal.SetVelocities(plant_context, v)
    feedforward = (nominal.CalcInverseDynamics(plant_context, a,
                                               MultibodyForces(nominal))
                   - nominal.CalcGravityGeneralizedForces(plant_context))
    # Wrist: |feedforward| + k_a μ e(0) + ρ0.
    assert demand.torque[3] == pytest.approx(
        abs(feedforward[3]) + 20 * 10 * 0.02 + 30.0, rel=1e-9)
    assert demand.joint == "wrist" and "30 N m" in demand.warning
    idc = check_torque_demand("idc", nominal, params, trajectory,
                              true_plant=true, initial_error=e0, q_ref=q)
    assert idc.warning is None


CAMPAIGN = """\
scenario: {scenario}
draws: 2
dimensions:
  - {{name: robot.mismatch.payload_mass, range: [0.0, 1.0]}}
"""


def test_campaign_checks_once_on_the_base_and_the_box_ends(arm):
    folder, nominal, _ = arm
    base = folder / "campaign_base.yaml"
    base.write_text(scenario_text(
        nominal, nominal,
        "  - {kind: idc}\n  - {kind: sliding_mode, sample_period: 0.001}",
        duration=5.0).replace(
        "robot:\n", "robot:\n  mismatch: {payload_mass: 0.0, payload_link: "
        "wrist_link, payload_offset: [0.2, 0, 0]}\n"))
    path = folder / "campaign.yaml"
    path.write_text(CAMPAIGN.format(scenario=base))
    campaign, scenario = cp.load_campaign(path)
    messages = cp.campaign_warnings(campaign, scenario)
    smc = [m for m in messages if "sliding_mode: the sliding_mode loop "
           "sampled" in m]
    assert len(smc) == 1 and not smc[0].startswith("at ")
    idc = [m for m in messages if "idc: the idc loop is unstable" in m]
    assert len(idc) == 1
    assert idc[0].startswith("at robot.mismatch.payload_mass = 1 ")
    # The base (no tool) is stable for IDC (only stiff, warned once).
    assert not any("unstable on the true" in c.message
                   for c in design_checks(scenario) if c.message)
    assert sum("idc: the continuous idc loop will be stiff" in m
               for m in messages) == 1


def test_run_campaign_warns_once_before_any_draw(arm, tmp_path):
    """run_campaign hands each message to ``warn`` once, before it submits
    the first draw (a client that refuses every task stops it there)."""
    folder, nominal, _ = arm
    base = folder / "campaign_smc.yaml"
    base.write_text(scenario_text(
        nominal, nominal, "  - {kind: sliding_mode, sample_period: 0.001}",
        duration=0.2))
    path = folder / "campaign_smc_c.yaml"
    path.write_text(CAMPAIGN.format(scenario=base).replace(
        "robot.mismatch.payload_mass, range: [0.0, 1.0]",
        "robot.mismatch.mass_scale, range: [0.9, 1.1]"))
    campaign, scenario = cp.load_campaign(path)

    class Refused(Exception):
        pass

    class Client:
        def submit(self, *args, **kwargs):
            raise Refused

    got = []
    with pytest.raises(Refused):
        cp.run_campaign(campaign, scenario, tmp_path / "out", client=Client(),
                        warn=got.append)
    assert got == cp.campaign_warnings(campaign, scenario)
    assert sum("sampled at h = 1 ms is unstable" in m for m in got) == 1


def test_torque_demand_remedy_knows_the_run_already_clips(arm):
    _, nominal_path, true_path = arm
    nominal = load_plant(nominal_path.as_uri())
    true = load_plant(true_path.as_uri())
    e0 = np.array([0.0, 0.0, 0.0, 0.02])
    args = ("sliding_mode", nominal, RdacParams(), _trajectory())
    kwargs = dict(true_plant=true, initial_error=e0, sliding_bound=[30.0])
    unclipped = check_torque_demand(*args, **kwargs)
    clipped = check_torque_demand(*args, **kwargs, torque_limits=True)
    np.testing.assert_array_equal(clipped.torque, unclipped.torque)
    assert "torque_limits: true to clip" in unclipped.warning
    # Already clipping: the remedy is not to turn it on again.
    assert "to clip" not in clipped.warning
    assert "starts saturated" in clipped.warning
    assert "a smaller initial_error or lower gains" in clipped.warning


def test_scenario_with_torque_limits_gets_the_clipping_remedy(arm):
    path = _limit_scenario(
        arm, controllers="  - {kind: sliding_mode, sliding_bound: [30.0]}",
        extra="initial_error: [0.0, 0.0, 0.0, 0.02]\n")
    text = path.read_text()
    assert "uncertainty:" not in text
    path.write_text(text + "uncertainty: {torque_limits: true}\n")
    messages = [m for m in design_warnings(load_scenario(path))
                if "the controller asks for" in m]
    assert len(messages) == 1 and "starts saturated" in messages[0]


def test_prismatic_joint_warnings_speak_in_newtons(tmp_path):
    from arm4 import write_arm4
    nominal_path, true_path = write_arm4(tmp_path, prismatic=True)
    nominal = load_plant(nominal_path.as_uri())
    true = load_plant(true_path.as_uri())
    # j3 slides 0.15 m about 0.1 m: past its 0.2 m upper limit.
    trajectory = SinusoidalTrajectory(q0=[0.0, 0.3, 0.1, -0.3],
                                      amplitude=[0.0, 0.0, 0.15, 0.0],
                                      frequency=[0.0, 0.0, 0.5, 0.0])
    found = {(v.quantity, v.joint): v for v in check_trajectory_limits(
        trajectory, true, nominal, 1.0)}
    slide = found["position", "j3"]
    assert slide.joint_type == "prismatic"
    assert f"{slide.limit:.4g} m at" in slide.message
    assert " rad" not in slide.message
    # A sliding bound of 300 (N m or N) reaches every joint: all are over
    # their effort limits (at most 60); the worst is named in its unit.
    demand = check_torque_demand(
        "sliding_mode", nominal, RdacParams(), trajectory, true_plant=true,
        initial_error=[0.0, 0.0, 0.05, 0.0], sliding_bound=[300.0])
    assert demand.joint is not None
    unit = "N" if demand.joint == "j3" else "N m"
    assert f" {unit} on joint '{demand.joint}'" in demand.warning


def test_continuous_discontinuous_sliding_mode_is_warned(arm):
    _, nominal_path, true_path = arm
    nominal = load_plant(nominal_path.as_uri())
    true = load_plant(true_path.as_uri())
    args = ("sliding_mode", nominal, RdacParams(), _trajectory())
    switching = check_loop(*args, true_plant=true, duration=1.0)
    assert "sliding_boundary_layer 0" in switching.warning
    assert "sample_period: 0.001" in switching.warning
    # Sampled, or with a boundary layer, it is not this warning.
    sampled = check_loop(*args, true_plant=true, duration=1.0,
                         sample_period=1e-3)
    layer = check_loop(*args, true_plant=true, duration=1.0,
                       boundary_layer=0.05)
    for check in (sampled, layer):
        assert check.warning is None or "switches" not in check.warning
