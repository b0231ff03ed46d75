"""Anti-windup of the adaptation laws (7), (8) at the torque limits
(conditional integration, docs/theory.md), on an unseen one-joint pendulum.

The pendulum (a 1 kg point mass at 0.5 m on a massless rod, axis y,
gravity -z, q = 0 hanging down) is asked to hold q_d = π/2 (horizontal),
which needs m g l = 4.903 N m, with a 2 N m drive: the trajectory is
unreachable. It falls and swings about sin q = 2 / 4.903 (q ≈ 0.42 rad),
e ≈ −1.15 rad, and with μ = 10 the swing's speed (√(g/l) × 1 rad ≈
4.4 rad/s) never makes e_s = ė + μ e positive: T = G₀(q_d) − k_a e_s + T^r
> G₀(q_d) = 4.903 N m > 2 N m at every instant. With anti-windup the drive
of (7), (8) is then 0 throughout, so ĝ(t) = ĝ(0) e^{−λ ω t} exactly (the
number the test checks); without, ĝ winds up.
"""

import json
import math

import numpy as np
import pytest

from rsdac_drake import RdacParams
from rsdac_drake.sim.closed_loop import simulate_closed_loop
from rsdac_drake.control.controller import RobustAdaptiveController
from rsdac_drake.control.law import exceeds_limits
from rsdac_drake.study.post_run import windup_warning
from rsdac_drake.sim.robots import load_plant
from rsdac_drake.sim.trajectories import SinusoidalTrajectory

MASS, LENGTH, G = 1.0, 0.5, 9.81
LIMIT = 2.0


def pendulum_urdf(effort: float) -> str:
    return f"""<?xml version="1.0"?>
<robot name="unseen_pendulum">
  <link name="base"/>
  <link name="rod">
    <inertial>
      <origin xyz="0 0 -{LENGTH}"/>
      <mass value="{MASS}"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>
  <joint name="base_weld" type="fixed">
    <parent link="world"/><child link="base"/>
  </joint>
  <joint name="swing" type="revolute">
    <parent link="base"/><child link="rod"/>
    <axis xyz="0 1 0"/>
    <limit effort="{effort}" lower="-10" upper="10" velocity="50"/>
  </joint>
  <transmission name="swing_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="swing"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="swing_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
"""


@pytest.fixture
def pendulum(tmp_path):
    path = tmp_path / "pendulum.urdf"
    path.write_text(pendulum_urdf(LIMIT), encoding="utf-8")
    return str(path)


PARAMS = dict(a_hat0=(1.0, 0.0, 0.0), b_hat0=(0.5, 0.0, 0.0))


def _run(url, anti_windup, duration=1.0, limits=(LIMIT,), q_d=math.pi / 2,
         amplitude=0.0, sample_period=None):
    nominal = load_plant(url)
    params = RdacParams(anti_windup=anti_windup, **PARAMS)
    controller = RobustAdaptiveController(
        nominal, params, effort_limits=limits, sample_period=sample_period)
    trajectory = SinusoidalTrajectory([q_d], [amplitude], [0.5])
    log = simulate_closed_loop(url, controller, trajectory,
                               duration=duration,
                               torque_limits=np.array(limits),
                               log_period=2e-3)
    return controller, log


def test_held_gravity_torque_exceeds_the_limit():
    # The premise, by hand: G(π/2) = m g l.
    assert MASS * G * LENGTH == pytest.approx(4.905, abs=1e-3)
    assert MASS * G * LENGTH > LIMIT
    assert exceeds_limits([2.5], [2.0]) and exceeds_limits([-2.5], [2.0])
    assert not exceeds_limits([2.0], [2.0])
    assert not exceeds_limits([1e9], [np.inf])


def test_bounds_only_leak_with_anti_windup_and_wind_up_without(pendulum):
    params = RdacParams(**PARAMS)
    rate = np.concatenate([params.gamma_r() * params.omega_r,
                           params.gamma_u() * params.omega_u])
    g0 = np.concatenate([params.a_hat_initial, params.b_hat_initial])

    controller, log = _run(pendulum, anti_windup=True)
    assert controller.anti_windup
    saturated = log.diagnostics["saturated"][:, 0] > 0.5
    assert saturated.all()          # the premise: saturated at every sample
    assert np.all(np.abs(log.tau[:, 0]) > LIMIT)
    g = log.diagnostics["adaptive_state"]
    expected = g0[None, :] * np.exp(-rate[None, :] * log.t[:, None])
    np.testing.assert_allclose(g, expected, rtol=1e-6, atol=1e-12)
    assert np.all(g <= g0 + 1e-12)  # bounded by ĝ(0)
    assert windup_warning(log) is None

    controller, wound = _run(pendulum, anti_windup=False)
    assert not controller.anti_windup
    g_off = wound.diagnostics["adaptive_state"]
    # Without: (7) integrates ‖e_s‖ ≥ 5 (|e| ≳ 0.5 rad after 0.3 s) at
    # λ_r = 100: â₀ gains far more than its 1 at the start.
    assert g_off[-1, 0] > 100.0 * g0[0]
    phi_off = wound.diagnostics["bound_estimates"].sum(axis=1)
    assert phi_off[-1] > 100.0 * phi_off[0]
    warning = windup_warning(wound)
    assert warning is not None and "anti_windup" in warning


def test_sampled_bounds_only_leak_with_anti_windup(pendulum):
    params = RdacParams(**PARAMS)
    h = 1e-3
    controller, log = _run(pendulum, anti_windup=True, duration=0.5,
                           sample_period=h)
    g = log.diagnostics["adaptive_state"]
    decay = np.exp(-np.concatenate([params.gamma_r() * params.omega_r,
                                    params.gamma_u() * params.omega_u]) * h)
    g0 = np.concatenate([params.a_hat_initial, params.b_hat_initial])
    # ĝ_k = e^{−λωh k} ĝ_0 at every sample (the log holds ĝ between).
    k = np.floor(log.t / h + 1e-9)
    np.testing.assert_allclose(g, g0 * decay[None, :] ** k[:, None],
                               rtol=1e-9, atol=1e-12)
    _, wound = _run(pendulum, anti_windup=False, duration=0.5,
                    sample_period=h)
    assert wound.diagnostics["adaptive_state"][-1, 0] > 50.0 * g0[0]


@pytest.mark.parametrize("sample_period", [None, 2e-3])
def test_an_unsaturated_run_is_bit_identical_with_anti_windup_on_or_off(
        pendulum, sample_period):
    # A reachable trajectory under a high limit: no sample exceeds it, and
    # the logs agree to the bit.
    runs = [_run(pendulum, anti_windup=flag, duration=0.4, limits=(1e3,),
                 q_d=0.2, amplitude=0.3, sample_period=sample_period)[1]
            for flag in (True, False)]
    assert np.max(np.abs(runs[0].tau)) < 1e3
    assert np.max(np.abs(runs[0].tau)) > 0.5   # it does work
    for name in ("t", "q", "v", "tau"):
        assert np.array_equal(getattr(runs[0], name), getattr(runs[1], name))
    for name in ("adaptive_state", "bound_estimates"):
        assert np.array_equal(runs[0].diagnostics[name],
                              runs[1].diagnostics[name])


def test_anti_windup_is_on_by_default_only_with_limits(pendulum):
    nominal = load_plant(pendulum)
    assert RobustAdaptiveController(nominal, RdacParams(),
                                    effort_limits=[LIMIT]).anti_windup
    assert not RobustAdaptiveController(nominal, RdacParams()).anti_windup
    assert not RobustAdaptiveController(
        nominal, RdacParams(anti_windup=False),
        effort_limits=[LIMIT]).anti_windup
    with pytest.raises(ValueError, match="anti_windup"):
        RdacParams(anti_windup="yes")
    with pytest.raises(ValueError, match="effort_limits"):
        RobustAdaptiveController(nominal, RdacParams(),
                                 effort_limits=[LIMIT, LIMIT])


SCENARIO = """\
description: "an unreachable pose at a 2 N m limit"
robot:
  nominal_model: pendulum.urdf
  true_model: pendulum.urdf
trajectory: !Sinusoids
  q0: [1.5707963267948966]
  amplitude: [0.0]
  frequency: [0.5]
uncertainty:
  torque_limits: true
gains:
  a_hat0: [1.0, 0.0, 0.0]
  b_hat0: [0.5, 0.0, 0.0]
  anti_windup: {flag}
controllers:
  - {{kind: rdac}}
duration: 0.5
settle_time: 0.2
"""


@pytest.mark.parametrize("flag", ["false", "null"])
def test_the_command_line_warns_of_windup_only_without_anti_windup(
        tmp_path, capsys, flag):
    from rsdac_drake.study import cli
    (tmp_path / "pendulum.urdf").write_text(pendulum_urdf(LIMIT),
                                            encoding="utf-8")
    path = tmp_path / "pose.yaml"
    path.write_text(SCENARIO.format(flag=flag), encoding="utf-8")
    out = tmp_path / "out"
    code = cli.main(["run", str(path), "--out", str(out)])
    captured = capsys.readouterr()
    err = captured.err
    metrics = json.loads((out / "metrics.json").read_text())
    rdac = metrics["controllers"]["rdac"]
    summary = (out / "summary.md").read_text()
    cert = rdac["certificate"]
    if flag == "false":
        assert "rsdac-drake: warning: rdac: the adaptive bounds rose" in err
        assert "integrator windup" in rdac["warnings"][0]
        assert "- rdac: warning: the adaptive bounds rose" in summary
    else:  # on by default with torque_limits: the bounds only leak
        assert "windup" not in err and "warnings" not in rdac
        assert "warning" not in summary
    assert code in (0, 1) and (code == 1) == bool(rdac.get("not_available"))
    # Saturated at every sample: the verdict says what its bound means.
    assert cert["saturated"] is True
    assert ("saturated run: checked with T − sat(T)" in captured.out
            or "Theorem 1 not applicable" in captured.out)


DERATED = """\
description: "a drive derated below what the pose needs"
robot:
  nominal_model: pendulum.urdf
  true_model: pendulum.urdf
trajectory: !Sinusoids
  q0: [1.5707963267948966]
  amplitude: [0.0]
  frequency: [0.5]
gains:
  a_hat0: [1.0, 0.0, 0.0]
  b_hat0: [0.5, 0.0, 0.0]
  anti_windup: {flag}
events:
  - !Derate {{at: 0.2, factor: 0.2, joints: [1]}}
controllers:
  - {{kind: rdac}}
  - {{kind: rdac, name: rdac_sampled, sample_period: 0.001}}
duration: 0.6
settle_time: 0.1
"""


@pytest.mark.parametrize("flag", ["null", "false"])
def test_a_derated_drive_puts_its_limit_in_force(tmp_path, flag):
    # 10 N m rated, 2 N m from t = 0.2 s on: below G(π/2) = 4.9 N m, so
    # saturated from the derate on. With anti-windup (on by default with a
    # Derate) ĝ only leaks from then: ĝ(t) = ĝ(t₀) e^{−λω (t − t₀)}.
    from rsdac_drake.study.scenarios import load_scenario, run_scenario
    (tmp_path / "pendulum.urdf").write_text(pendulum_urdf(10.0),
                                            encoding="utf-8")
    path = tmp_path / "derated.yaml"
    path.write_text(DERATED.format(flag=flag), encoding="utf-8")
    logs = run_scenario(load_scenario(str(path)))
    params = RdacParams(**PARAMS)
    rate = np.concatenate([params.gamma_r() * params.omega_r,
                           params.gamma_u() * params.omega_u])
    for label, log in logs.items():
        applied = log.diagnostics["applied_torque"][:, 0]
        after = log.t >= 0.2 + 1e-9
        assert np.all(np.abs(applied[after]) <= 2.0 + 1e-12)
        assert np.all(np.abs(log.tau[after, 0]) > 2.0)  # saturated
        g = log.diagnostics["adaptive_state"][after]
        t = log.t[after]
        if flag == "null":
            # The first sample after the derate, then pure leakage (the
            # sampled law: to its period's rounding of the start).
            expected = g[0] * np.exp(-rate * (t - t[0])[:, None])
            np.testing.assert_allclose(g, expected, rtol=2e-3, atol=1e-12)
            assert windup_warning(log) is None
        else:
            assert g[-1, 0] > 50.0 * g[0, 0]
            assert windup_warning(log) is not None


def test_the_events_table_says_a_saturated_segment_is_not_informative(
        tmp_path, capsys):
    from rsdac_drake.study import cli
    (tmp_path / "pendulum.urdf").write_text(pendulum_urdf(10.0),
                                            encoding="utf-8")
    path = tmp_path / "derated.yaml"
    path.write_text(DERATED.format(flag="null"), encoding="utf-8")
    out = tmp_path / "out"
    cli.main(["run", str(path), "--out", str(out), "--controller", "rdac"])
    capsys.readouterr()
    metrics = json.loads((out / "metrics.json").read_text())
    rdac = metrics["controllers"]["rdac"]
    segments = {s["t0"]: s for s in rdac["segment_certificates"]}
    assert segments[0.2]["saturated"] is True
    assert segments[0.0]["saturated"] is False   # 4.9 N m of 10: not yet
    row = next(r for r in rdac["events"] if r["at"] == 0.2)
    assert segments[0.2]["certificate"] is not None
    assert "saturated: with T − sat(T) in T_u" in row["certificate"]
    assert "saturated: with T − sat(T)" in (out / "summary.md").read_text()
