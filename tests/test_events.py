"""Events mid-run (rsdac_drake.sim.events): each changes what it should, at the
right time and only then; recovery after a payload pick-up against closed
forms; NaN dropouts end as faults; bad events are named; a 60 s soak."""

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.controllers import InverseDynamicsController

from rsdac_drake.study import cli
from rsdac_drake.sim.closed_loop import make_controller, simulate_closed_loop
from rsdac_drake.control.dynamics import ManipulatorDynamics
from rsdac_drake.sim.events import (Derate, EventError, Impact, Payload, Restart,
                                SensorDropout, event_metrics,
                                reset_controller, validate_events)
from rsdac_drake.control.params import RdacParams
from rsdac_drake.sim.robots import (Mismatch, get_robot, load_plant,
                                load_true_plant)
from rsdac_drake.baselines.classical import matched_idc_gains
from rsdac_drake.study.scenarios import (ScenarioError, load_scenario,
                                   run_scenario)
from rsdac_drake.sim.trajectories import SinusoidalTrajectory
from rsdac_drake.sim.uncertainty import UnstructuredUncertainty, effort_limits_of

ROBOT = get_robot("two_link")
TRAJECTORY = SinusoidalTrajectory(q0=[0.3, 0.5], amplitude=[0.6, 0.8],
                                  frequency=[0.25, 0.35])
PARAMS = RdacParams()
DURATION = 0.8


@pytest.fixture(scope="module")
def nominal():
    return load_plant(ROBOT.nominal_url)


def _run(nominal, events, kind="rdac", sample_period=None, **kw):
    controller = make_controller(kind, nominal, PARAMS,
                                 q_ref=TRAJECTORY.eval(0.0)[0],
                                 sample_period=sample_period)
    # A run with events always logs periodically; the references without
    # events must too, to be bit for bit the same up to an event.
    return simulate_closed_loop(
        ROBOT.true_url, controller, TRAJECTORY, duration=DURATION,
        uncertainty=UnstructuredUncertainty(2, viscous=0.5, coulomb=1.0),
        initial_error=[0.05, -0.05], error_cap=3.0, events=events,
        name=kind, **{"log_mode": "periodic", **kw})


@pytest.fixture(scope="module")
def reference(nominal):
    """The same run without events (no event machinery at all)."""
    return _run(nominal, None)


def _assert_same_until(log, reference, at):
    k = int(np.searchsorted(reference.t, at))  # samples with t < at
    assert k > 10
    np.testing.assert_array_equal(log.t[:k], reference.t[:k])
    for key in ("q", "v", "tau", "tau_u"):
        np.testing.assert_array_equal(getattr(log, key)[:k],
                                      getattr(reference, key)[:k])
    for key in ("adaptive_state", "sliding_variable"):
        np.testing.assert_array_equal(log.diagnostics[key][:k],
                                      reference.diagnostics[key][:k])
    # ... and the event did change the run afterwards.
    after = log.t > at + 0.05
    assert np.max(np.abs(log.q[after] - reference.q[after])) > 1e-6
    return k


AT = 0.4          # on the log grid
AT_OFF = 0.4013   # between log samples


@pytest.mark.parametrize("at", [AT, AT_OFF])
def test_payload_changes_the_run_only_from_at(nominal, reference, at):
    log = _run(nominal, [Payload(at=at, mass=2.0)])
    _assert_same_until(log, reference, at)
    # The heavier arm lags: the error grows after the pick-up.
    window = (log.t > at) & (log.t < at + 0.3)
    assert (np.linalg.norm(log.e[window], axis=1).max()
            > 2 * np.linalg.norm(reference.e[window], axis=1).max())


@pytest.mark.parametrize("mode", ["hold", "zero"])
def test_sensor_dropout_holds_the_controllers_input(nominal, reference,
                                                    mode):
    # Zeros are violent (q = 0 is far from q_d): the stiff continuous loop
    # would crawl, so that mode runs the 1 kHz controller, logged every
    # 1 ms: the e_s logged at t_k is the sample computed at t_k - 1 ms (a
    # publish at t precedes the discrete update at t).
    sampled = mode == "zero"
    d = 0.01 if sampled else 0.05
    kw = dict(sample_period=1e-3, log_period=1e-3) if sampled else {}
    if sampled:
        reference = _run(nominal, None, **kw)
    log = _run(nominal, [SensorDropout(at=AT, duration=d, joints=[1],
                                       mode=mode)], **kw)
    k = _assert_same_until(log, reference, AT)
    mu = PARAMS.mu
    lag = 1 if sampled else 0
    e_s = log.diagnostics["sliding_variable"][lag:]
    t, q, v = log.t[:len(log.t) - lag], log.q, log.v
    q_d, v_d = log.q_d[:len(t)], log.v_d[:len(t)]
    e, e_dot = log.e[:len(t)], log.e_dot[:len(t)]
    held = (t >= AT) & (t < AT + d - 1e-9)
    assert np.count_nonzero(held) >= 9
    # Joint 1 sees the value held at `at` (or zeros); joint 2 the truth.
    q_h, v_h = (0.0, 0.0) if sampled else (q[k, 0], v[k, 0])
    np.testing.assert_allclose(
        e_s[held, 0], (v_h - v_d[held, 0]) + mu * (q_h - q_d[held, 0]),
        rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(e_s[held, 1], e_dot[held, 1]
                               + mu * e[held, 1], rtol=1e-9, atol=1e-12)
    later = t >= AT + d
    np.testing.assert_allclose(e_s[later], e_dot[later] + mu * e[later],
                               rtol=1e-9, atol=1e-12)
    # Holding is not the truth: joint 1's input differed during the dropout.
    truth = e_dot[held, 0] + mu * e[held, 0]
    assert np.max(np.abs(e_s[held, 0] - truth)) > 1e-4


def test_derate_clips_at_a_fraction_of_the_rated_limits(nominal, reference):
    factor = 0.05
    log = _run(nominal, [Derate(at=AT, factor=factor)])
    _assert_same_until(log, reference, AT)
    rated = effort_limits_of(load_plant(ROBOT.true_url))
    applied, tau = log.diagnostics["applied_torque"], log.tau
    before, after = log.t < AT, log.t >= AT
    np.testing.assert_array_equal(applied[before], tau[before])
    np.testing.assert_array_equal(
        applied[after], np.clip(tau[after], -factor * rated, factor * rated))
    assert np.any(np.abs(tau[after]) > factor * rated)


def test_impact_is_a_torque_pulse_of_its_duration(nominal, reference):
    pulse, d = np.array([20.0, -10.0]), 0.02
    log = _run(nominal, [Impact(at=AT_OFF, torque=pulse.tolist(),
                                duration=d)])
    _assert_same_until(log, reference, AT_OFF)
    on = (log.t >= AT_OFF) & (log.t < AT_OFF + d)
    assert np.count_nonzero(on) >= 9
    expected = np.where(on[:, None], pulse, 0.0)
    np.testing.assert_array_equal(log.diagnostics["impact"], expected)
    np.testing.assert_allclose(log.diagnostics["applied_torque"] - log.tau,
                               expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("sample_period", [None, 1e-3])
def test_restart_resets_the_adaptive_state(nominal, sample_period):
    at = 0.4005  # between two samples of the 1 kHz controller
    reference = _run(nominal, None, sample_period=sample_period)
    log = _run(nominal, [Restart(at=at)], sample_period=sample_period)
    k = _assert_same_until(log, reference, at)
    state = log.diagnostics["adaptive_state"]
    assert np.all(state[k - 1] > 0.1)  # adapted before
    # At the first sample after the restart the gains are back near their
    # initial values (zeros): at most one log period of adaptation.
    initial = np.concatenate([PARAMS.a_hat_initial, PARAMS.b_hat_initial])
    assert np.all(np.abs(state[k] - initial) < 0.1 * state[k - 1])


def test_restart_resets_drakes_idc_integrator(nominal):
    kp, kd = matched_idc_gains(nominal, PARAMS, [0.3, 0.5])
    idc = InverseDynamicsController(nominal, kp, np.ones(2), kd, True)
    context = idc.CreateDefaultContext()
    context.get_mutable_continuous_state_vector().SetFromVector([1.0, -2.0])
    reset_controller(idc, context)
    np.testing.assert_array_equal(
        context.get_continuous_state_vector().CopyToVector(), [0.0, 0.0])


# ---- recovery after a 2 kg pick-up, against closed forms ----------------------
def test_recovery_after_a_payload_pick_up(nominal):
    """Regulation at q_d on the two-link arm whose true model is its nominal
    one, so the error is zero until a 2 kg payload is picked up at 1 s.

    IDC: at rest, M₀(q) k_p (q_d - q) + G₀(q) = G(q) (the true, loaded
    gravity): the steady error of a wrong model, solved here by fixed-point
    iteration on a plant built independently (Mismatch payload).

    RDAC: at rest e_s = μ e, the σ-laws settle at â = R_rᵀ‖e_s‖/ω_r,
    b̂ = R_uᵀ‖e_s‖/ω_u, so φ̂ = ‖R‖²‖e_s‖/ω, and the torque balance
    G₀(q_d) - (k_a + ρ(s)) e_s = G(q) with ρ(s) = Σ φ̂²/(s φ̂ + ξ), s = ‖e_s‖,
    gives the equilibrium error.

    Recovery bound (quasi-static: the PD poles -μ and -k_a/m are fast
    against the adaptation's 1/(λω)). While ‖e‖ > r, s ≥ s_b = μ r, so
    â₀(τ) ≥ (s_b/ω_r)(1 - e^{-λ_r ω_r τ}) =: φ_r(τ) and likewise φ_u(τ);
    staying outside needs ‖ΔG‖_max ≥ k_a s_b + Σ φ(τ)² s_b/(s_b φ(τ) + ξ),
    which fails beyond τ*. Bound: τ* + 3 max(1/μ, σ_max(M)/k_a) for the
    linear transient.
    """
    q_d = np.array([0.3, 0.5])
    trajectory = SinusoidalTrajectory(q0=q_d, amplitude=[0.0, 0.0],
                                      frequency=[0.0, 0.0])
    events = [Payload(at=1.0, mass=2.0, radius=0.05)]
    logs = {kind: simulate_closed_loop(
        ROBOT.nominal_url, make_controller(kind, nominal, PARAMS, q_ref=q_d),
        trajectory, duration=5.0, events=events, log_period=0.01, name=kind)
        for kind in ("rdac", "idc")}
    true_plant, true_context = load_true_plant(
        ROBOT.nominal_url, Mismatch(payload_mass=2.0, payload_radius=0.05))
    true, nom = ManipulatorDynamics(true_plant, true_context), \
        ManipulatorDynamics(nominal)

    # Before the pick-up both are exact (true = nominal model).
    before = logs["rdac"].t < 1.0
    for log in logs.values():
        assert np.abs(log.e[before]).max() < 1e-9

    # IDC: the steady error of the wrong model.
    kp, _ = matched_idc_gains(nominal, PARAMS, q_d)
    q = q_d.copy()
    for _ in range(60):
        q = q_d - np.linalg.solve(nom.mass_matrix(q), true.gravity(q)
                                  - nom.gravity(q)) / kp
    e_idc = q - q_d
    np.testing.assert_allclose(logs["idc"].e[-1], e_idc, rtol=1e-4)
    assert np.linalg.norm(e_idc) > 0.2

    # RDAC: the robust equilibrium.
    mu, k_a, xi = PARAMS.mu, PARAMS.k_a, PARAMS.xi_alpha

    def robust_gain(s):
        x = s / mu
        R = np.array([x ** j for j in range(3)])
        R_u = np.array([x ** j for j in range(PARAMS.p + 1)])
        phis = (R @ R * s / PARAMS.omega_r, R_u @ R_u * s / PARAMS.omega_u)
        return sum(phi * phi / (s * phi + xi) for phi in phis)

    q = q_d.copy()
    for _ in range(60):
        dG = true.gravity(q) - nom.gravity(q_d)
        g = np.linalg.norm(dG)
        lo, hi = 0.0, g / k_a
        for _ in range(80):
            s = 0.5 * (lo + hi)
            lo, hi = (s, hi) if (k_a + robust_gain(s)) * s < g else (lo, s)
        q = q_d - dG / g * s / mu
    e_rdac = q - q_d
    np.testing.assert_allclose(logs["rdac"].e[-1], e_rdac, rtol=2e-3,
                               atol=1e-6)
    assert np.linalg.norm(e_idc) > 40 * np.linalg.norm(e_rdac)

    # The recovery-time bound for the ball r = 0.02 rad.
    r = 0.02
    s_b = mu * r
    box = [q_d + np.array([a, b]) for a in np.linspace(-0.2, 0.2, 9)
           for b in np.linspace(-0.2, 0.2, 9)]
    # (quasi-statically ‖e‖ <= ‖ΔG‖/(k_a μ) < 0.2 rad: the PD part alone)
    g_max = max(np.linalg.norm(true.gravity(x) - nom.gravity(q_d))
                for x in box)
    assert g_max / (k_a * mu) < 0.2

    def force(tau):
        phis = [s_b / w * (1 - math.exp(-lam * w * tau)) for lam, w in
                ((PARAMS.gamma_r()[0], PARAMS.omega_r),
                 (PARAMS.gamma_u()[0], PARAMS.omega_u))]
        return k_a * s_b + sum(p * p * s_b / (s_b * p + xi) for p in phis)

    tau_star = next(tau for tau in np.arange(0.0, 10.0, 1e-3)
                    if force(tau) > g_max)
    sigma_max = max(np.linalg.eigvalsh(true.mass_matrix(x))[-1] for x in box)
    bound = tau_star + 3 * max(1 / mu, sigma_max / k_a)
    assert bound < 2.0  # what the derivation gives here (about 1.5 s)

    rdac, idc = (event_metrics(logs[k], r)[0] for k in ("rdac", "idc"))
    assert rdac["time_to_ball"] != "never"
    assert 0.0 < rdac["time_to_ball"] <= bound
    # ... and it stays: the last ‖e‖ > r is before at + time_to_ball.
    e_norm = np.linalg.norm(logs["rdac"].e, axis=1)
    assert np.all(e_norm[logs["rdac"].t >= 1.0 + rdac["time_to_ball"]] <= r)
    assert idc["time_to_ball"] == "never"
    assert idc["peak_error"] > 5 * rdac["peak_error"]


# ---- faults and errors -----------------------------------------------------------
NAN_SCENARIO = """\
description: "NaN dropout"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
trajectory: !Sinusoids {q0: [0.3, 0.5], amplitude: [0.6, 0.8],
                        frequency: [0.25, 0.35]}
controllers:
  - {kind: rdac}
  - {kind: idc}
  - {kind: rdac, name: rdac_1khz, sample_period: 0.001}
duration: 0.6
settle_time: 0.1
events:
  - !Impact {at: 0.1, torque: [5.0, 1.0], duration: 0.01}
  - !SensorDropout {at: 0.3, duration: 0.05, joints: [2], mode: nan}
"""


def test_nan_dropout_is_a_reported_fault_with_partial_logs(tmp_path):
    path = tmp_path / "nan.yaml"
    path.write_text(NAN_SCENARIO, encoding="utf-8")
    out = tmp_path / "out"
    # A faulted run makes the exit code 1 (the folder is still written).
    assert cli.main(["compare", str(path), "--out", str(out)]) == 1
    metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    summary = (out / "summary.md").read_text(encoding="utf-8")
    for label in ("rdac", "idc", "rdac_1khz"):
        entry = metrics["controllers"][label]
        assert "fault at t = 0.3" in entry["fault"], entry["fault"]
        assert not entry["diverged"]
        # Its status says it stopped, when, and (below the table) why.
        assert entry["status"] == "faulted"
        assert entry["stopped_at"] == pytest.approx(0.3, abs=1e-9)
        assert f"| {label} | faulted at t = 0.3 s |" in summary
        assert f"- {label}: faulted at t = 0.3 s: fault at t = 0.3" in summary
        # Logs up to the fault: about 0.3 s of the 0.6 s.
        assert 0.29 <= entry["simulated_time"] <= 0.301
        logs = np.load(out / "logs" / f"{label}.npz")
        assert np.all(np.isfinite(logs["q"])) and np.all(
            np.isfinite(logs["tau"]))
    # The controller refuses it, or, for one that does not check its input
    # in Python (a Diagram of C++ blocks, which may abort), the hold does.
    for label in ("rdac", "rdac_1khz"):
        fault = metrics["controllers"][label]["fault"]
        assert "RobustAdaptiveController" in fault or "SensorHold" in fault
    assert "SensorHold" in metrics["controllers"]["idc"]["fault"]
    summary = (out / "summary.md").read_text(encoding="utf-8")
    assert "## Events" in summary and "Faults:" in summary
    # Valid Markdown: every row of the events table has the header's cells.
    table = summary.split("## Events")[1].split("Faults:")[0].strip()
    rows = [line for line in table.splitlines() if line.startswith("|")]
    assert len(rows) == 2 + 3 * 2  # header, rule, 3 controllers x 2 events
    cells = {len(line.replace("\\|", "").split("|")) for line in rows}
    assert len(cells) == 1


def test_shipped_events_scenario():
    # The 1 kHz RDAC and IDC (the continuous RDAC is the stiffest and
    # costliest of the three: about 50 s of CPU for this scenario).
    scenario = load_scenario("two_link_events")
    kinds = {type(e) for e in scenario.events}
    assert kinds == {Payload, SensorDropout, Derate, Impact, Restart}
    scenario.controllers = [c for c in scenario.controllers
                            if c.label in ("rdac_1khz", "idc")]
    logs = run_scenario(scenario)
    rows = {label: event_metrics(log, scenario.ball_radius)
            for label, log in logs.items()}
    for label, log in logs.items():
        assert not log.diverged and not log.fault
        assert len(rows[label]) == len(scenario.events)
    # RDAC is back in its ball after every event but the derating, which
    # leaves less torque than the load needs; IDC after none.
    for row in rows["rdac_1khz"]:
        assert (row["time_to_ball"] == "never") == (row["kind"] == "Derate")
    assert all(r["time_to_ball"] == "never" for r in rows["idc"])
    log = logs["rdac_1khz"]
    derate = next(e for e in scenario.events if isinstance(e, Derate))
    limit = derate.factor * effort_limits_of(load_plant(
        scenario.robot.true_model))
    after = log.t >= derate.at
    assert np.isclose(np.abs(log.diagnostics["applied_torque"][after]
                             / limit).max(), 1.0)


def _scenario_error(tmp_path, events_yaml, duration=2.0):
    path = tmp_path / "bad.yaml"
    path.write_text(f"duration: {duration}\nsettle_time: {duration / 2}\n"
                    f"controllers: [{{kind: rdac}}]\n"
                    f"events:\n{events_yaml}", encoding="utf-8")
    scenario = load_scenario(path)
    return run_scenario(scenario)


@pytest.mark.parametrize("events_yaml, expected", [
    ("  - !Payload {at: 3.0, mass: 1.0}\n",
     r"events\[0\] \(!Payload at 3 s\): 'at' must be inside the run"),
    ("  - !Restart {at: 0.0}\n", r"events\[0\] \(!Restart at 0 s\)"),
    ("  - !Payload {at: 1.0, mass: -2.0}\n",
     r"events\[0\] \(!Payload at 1 s\): mass must be finite and >= 0"),
    ("  - !SensorDropout {at: 0.5, duration: 0.2, joints: [1]}\n"
     "  - !SensorDropout {at: 0.6, duration: 0.1, joints: [1, 2]}\n",
     r"events\[1\] \(!SensorDropout at 0.6 s\): overlaps events\[0\] "
     r"\(!SensorDropout at 0.5 s\) on joint\(s\) 1"),
    ("  - !SensorDropout {at: 0.5, duration: 0.2, mode: lost}\n",
     r"mode must be one of hold, zero, nan"),
    ("  - !Derate {at: 0.5, factor: 1.5}\n", r"factor must be in \(0, 1\]"),
    ("  - {at: 0.5, factor: 0.5}\n", r"'events\[0\]' needs a type tag"),
    ("  - !Crash {at: 0.5}\n", r"!Crash; valid tags: !Payload"),
    ("  - !Impact {at: 0.5, torque: [1.0], durations: 0.1}\n",
     r"unknown key 'events\[0\].durations'"),
])
def test_bad_events_are_named_when_loading(tmp_path, events_yaml, expected):
    with pytest.raises(ScenarioError, match=expected):
        _scenario_error(tmp_path, events_yaml)


@pytest.mark.parametrize("events_yaml, expected", [
    ("  - !Payload {at: 1.0, mass: 1.0, link: gripper}\n",
     r"events\[0\] \(!Payload at 1 s\): the robot has no link 'gripper'; "
     r"its links: .*link2"),
    ("  - !SensorDropout {at: 1.0, duration: 0.1, joints: [3]}\n",
     r"events\[0\] .*joint 3 does not exist; the robot has joints 1..2"),
    ("  - !Impact {at: 1.0, torque: [1.0, 2.0, 3.0]}\n",
     r"events\[0\] .*torque needs 1 or 2 values"),
])
def test_bad_events_are_named_against_the_robot(tmp_path, events_yaml,
                                                 expected):
    # Found when the file is loaded, and the error names the file.
    with pytest.raises(ScenarioError, match=expected) as info:
        _scenario_error(tmp_path, events_yaml)
    assert str(tmp_path / "bad.yaml") in str(info.value)


def test_cli_names_an_event_outside_a_shortened_run(capsys):
    assert cli.main(["run", "two_link_events", "--duration", "1.0",
                     "--out", "/nonexistent/never-written"]) == 2
    error = capsys.readouterr().err
    assert "two_link_events with --duration 1: events[0] (!Payload at 2 s):" \
        " 'at' must be inside the run" in error


def test_validate_events_python_api():
    with pytest.raises(EventError, match=r"events\[0\] is a dict"):
        validate_events([{"at": 1.0}], 2.0)
    validate_events([SensorDropout(at=0.5, duration=0.1, joints=[1]),
                     SensorDropout(at=0.5, duration=0.1, joints=[2]),
                     SensorDropout(at=0.6, duration=0.1)], 2.0)


# ---- the soak, 60 s -------------------------------------------------------------------
SOAK = """\
description: "two-link soak cycle (test)"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
  time_step: 0.001
trajectory: !Sinusoids {q0: [0.3, 0.5], amplitude: [0.6, 0.8],
                        frequency: [0.1, 0.15]}
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
  sinusoids:
    - {amplitude: [2.0, 1.0], frequency: [0.5, 0.7]}
controllers:
  - {kind: rdac, sample_period: 0.001}
duration: 20.0
initial_error: [0.05, -0.05]
ball_radius: 0.02
events:
  - !Payload {at: 5.0, mass: 2.0}
  - !Payload {at: 15.0, mass: 0.0}
"""


def test_soak_60_s(tmp_path):
    # The soak script's checks on a 60 s, two-link version (a discrete
    # plant at 1 kHz and sampled RDAC at 1 kHz; about 15 s of CPU).
    spec = importlib.util.spec_from_file_location(
        "soak", Path(__file__).resolve().parents[1] / "scripts" / "soak.py")
    soak = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(soak)
    path = tmp_path / "soak.yaml"
    path.write_text(SOAK, encoding="utf-8")
    scenario = soak.make_soak(path, duration=60.0, log_period=0.02)
    assert [e.at for e in scenario.events] == [5.0, 15.0, 25.0, 35.0, 45.0,
                                               55.0]
    report = soak.run_soak(scenario)
    assert report["window"] == 10.0
    assert soak.check(report) == []
    assert report["max_error_between_events"] <= 0.02
    assert report["max_a_hat_last"] <= report["max_a_hat_first"]
    assert report["max_b_hat_last"] <= report["max_b_hat_first"]
    assert report["simulated_time"] == pytest.approx(60.0)
