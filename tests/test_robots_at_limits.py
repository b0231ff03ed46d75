"""Robots at their limits, on unseen robots (tests/limit_robots.py): a
SCARA with a vertical prismatic quill, a UR5-like six-joint arm with its
joint, velocity and effort limits, and a one-joint pendulum, run through
the command line (``rsdac_drake.study.cli.main``) as a user would.

Each test is one hard moment of a real robot: heavy saturation, a joint
stop on a discrete plant, a derated drive, a trajectory past the limits, a
continuous law on a discrete plant, a chattering sampled law's torque log,
and every controller kind on n = 1. Runs are 0.2-0.6 s simulated.
"""

import json
import math

import numpy as np
import pytest

from rsdac_drake.study import cli

from limit_robots import (PENDULUM_EFFORT, SCARA_EFFORT, UR5_EFFORT,
                          UR5_JOINTS, UR5_UPPER, UR5_VELOCITY, write_pendulum,
                          write_scara, write_ur5_like)

UR5_Q0 = "[0.0, -1.2, 1.5, -1.57, -1.57, 0.0]"


def _ur5_scenario(tmp_path, body: str, name: str = "ur5.yaml"):
    write_ur5_like(tmp_path)
    path = tmp_path / name
    path.write_text("robot:\n  nominal_model: ur5_nominal.urdf\n"
                    "  true_model: ur5_true.urdf\n" + body, encoding="utf-8")
    return path


def _metrics(out):
    return json.loads((out / "metrics.json").read_text(encoding="utf-8"))


def _log(out, name):
    return np.load(out / "logs" / f"{name}.npz")


# ---------------------------------------------------------------------------
# 1. Heavy torque saturation: compare writes everything, exits 0 or 1
# ---------------------------------------------------------------------------
SATURATED = f"""\
description: "UR5-like, fast sinusoids against its 150 / 28 N m limits"
trajectory: !Sinusoids
  q0: {UR5_Q0}
  amplitude: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  frequency: [1.0, 1.3, 1.6, 1.9, 2.2, 2.5]
uncertainty:
  torque_limits: true
gains:
  xi_alpha: 0.5
controllers:
  - {{kind: rdac}}
  - {{kind: idc}}
  - {{kind: pd_gravity}}
duration: 0.3
settle_time: 0.1
"""


def test_heavy_saturation_on_the_ur5_like_arm_writes_every_result(
        tmp_path, capsys):
    path = _ur5_scenario(tmp_path, SATURATED)
    out = tmp_path / "out"
    code = cli.main(["compare", str(path), "--out", str(out)])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    metrics = _metrics(out)
    names = ("rdac", "idc", "pd_gravity")
    assert set(metrics["controllers"]) == set(names)
    not_available = False
    for name in names:
        entry = metrics["controllers"][name]
        log = _log(out, name)
        assert log["tau"].shape[1] == 6 and log["t"][-1] == pytest.approx(0.3)
        # The arm is saturated: the commanded torque exceeds the limits
        # (the ratio is recomputed here from the log and the URDF's limits).
        ratio = np.max(np.abs(log["tau"]) / np.array(UR5_EFFORT))
        assert ratio > 1.0
        assert entry["metrics"]["peak_torque_ratio"] == pytest.approx(
            ratio, rel=1e-9)
        not_available |= bool(entry.get("not_available"))
    # 0: everything available; 1: something after a run is not, and says
    # why ("not available: ..."), the folder still whole.
    assert code in (0, 1) and (code == 1) == not_available
    cert = metrics["controllers"]["rdac"].get("certificate")
    if cert is None:
        assert "not available" in json.dumps(
            metrics["controllers"]["rdac"]["not_available"])
    else:
        assert cert["saturated"] is True
    for figure in ("tracking.png", "torques.png", "summary.md",
                   "summary.csv"):
        assert (out / figure).is_file()


# ---------------------------------------------------------------------------
# 2. Windup past a joint stop and under a derated drive
# ---------------------------------------------------------------------------
JOINT_STOP = """\
description: "UR5-like pushed past shoulder_lift's 0.0 stop, discrete plant"
trajectory: !Sinusoids
  q0: [0.0, -0.5, 1.5, -1.57, -1.57, 0.0]
  amplitude: [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
  frequency: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
uncertainty:
  torque_limits: true
gains:
  anti_windup: {flag}
controllers:
  - {{kind: rdac, sample_period: 0.001}}
duration: 0.6
settle_time: 0.3
"""


def _joint_stop(tmp_path, flag, capsys):
    path = _ur5_scenario(tmp_path, JOINT_STOP.format(flag=flag),
                         f"stop_{flag}.yaml")
    text = path.read_text().replace(
        "  true_model: ur5_true.urdf\n",
        "  true_model: ur5_true.urdf\n  time_step: 0.001\n")
    path.write_text(text)
    out = tmp_path / f"out_{flag}"
    code = cli.main(["run", str(path), "--out", str(out)])
    err = capsys.readouterr().err
    return code, err, _metrics(out)["controllers"]["rdac"], _log(out, "rdac")


def test_past_a_joint_stop_anti_windup_keeps_the_bounds_down(
        tmp_path, capsys):
    # q_d of shoulder_lift = −0.5 + sin(π t) passes its upper stop 0.0 at
    # t = 1/6 s and peaks 0.5 rad past it at 0.5 s: the discrete plant
    # stops the arm there, and the torque saturates on that joint.
    code_on, err_on, on, log_on = _joint_stop(tmp_path, "null", capsys)
    code_off, err_off, off, log_off = _joint_stop(tmp_path, "false", capsys)
    assert code_on in (0, 1) and code_off in (0, 1)
    # The stop holds on the discrete plant (within Drake's compliant limit).
    assert np.max(log_on["q"][:, 1]) < UR5_UPPER[1] + 0.05
    assert np.max(log_off["q"][:, 1]) < UR5_UPPER[1] + 0.05
    # Both saturate on shoulder_lift for most of the run.
    for log in (log_on, log_off):
        assert np.mean(np.abs(log["tau"][:, 1]) >= UR5_EFFORT[1]) > 0.5
    phi_on = log_on["bound_estimates"].sum(axis=1)
    phi_off = log_off["bound_estimates"].sum(axis=1)
    g_on, g_off = log_on["adaptive_state"], log_off["adaptive_state"]
    # Without anti-windup (7), (8) integrate ‖e_s‖ ≈ μ 0.5 = 5 at λ = 100
    # from the stop on: â₀ climbs past 100 and φ̂ past 1,000 (measured:
    # â₀ 176, peak φ̂ 2,498).
    assert g_off[-1, 0] > 100.0 and np.max(phi_off) > 1000.0
    # With it the drive is off while the torque exceeds 150 N m. At the
    # stop the commanded torque hovers at the limit, and in the samples
    # where it dips under, the adaptation runs on the error the stop (not
    # the torque) keeps: â₀ still rises (measured 31), but several times
    # less, and the peak bound an order of magnitude less (measured 181).
    assert g_on[-1, 0] < 0.25 * g_off[-1, 0]
    assert np.max(phi_on) < 0.15 * np.max(phi_off)
    assert "windup" not in err_on and "warnings" not in on
    assert "the adaptive bounds rose" in err_off
    assert any("windup" in w for w in off["warnings"])


DERATED = f"""\
description: "UR5-like, shoulder_lift derated to 20 % mid-run"
trajectory: !Sinusoids
  q0: [0.0, -1.57, 0.3, -1.57, -1.57, 0.0]
  amplitude: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
  frequency: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
events:
  - !Derate {{at: 0.2, factor: 0.2, joints: [shoulder_lift]}}
controllers:
  - {{kind: rdac, sample_period: 0.001}}
duration: 0.5
settle_time: 0.1
"""


def test_a_derated_ur5_like_drive_uses_the_limit_in_force(tmp_path, capsys):
    path = _ur5_scenario(tmp_path, DERATED)
    out = tmp_path / "out"
    code = cli.main(["run", str(path), "--out", str(out)])
    capsys.readouterr()
    assert code in (0, 1)
    rdac = _metrics(out)["controllers"]["rdac"]
    log = _log(out, "rdac")
    t, tau = log["t"], log["tau"]
    limit = np.tile(np.array(UR5_EFFORT), (t.size, 1))
    limit[t >= 0.2, 1] *= 0.2                      # 30 N m in force
    # Arm stretched out: shoulder_lift holds about 60 N m of gravity
    # (G of the true arm, 65.7 N m at q = (0, −π/2, 0, ...)); 30 N m cannot,
    # so it saturates after the derating.
    assert np.max(np.abs(tau[t >= 0.25, 1])) >= 30.0
    ratio = np.max(np.abs(tau) / limit)
    # The ratio uses the limit in force (30 N m), not the rated 150.
    assert rdac["metrics"]["peak_torque_ratio"] == pytest.approx(ratio,
                                                                 rel=1e-6)
    assert rdac["metrics"]["peak_torque_ratio"] >= 1.0
    # With anti-windup (on by default with a !Derate) the adaptation only
    # leaks from the derating on (saturated throughout: |T_2| > 30 N m),
    # so the bounds stay where they were (measured φ̂ ≤ 9.4, against 7.45e4
    # without in the same situation); the torque above the limit is the PD
    # part's k_a |e_s| on the arm falling under its 60 N m of gravity
    # (measured 255 N m = 8.5 × the limit in force after 0.3 s of falling).
    late = t >= 0.22
    assert np.all(np.abs(tau[late, 1]) > 30.0)
    g = log["adaptive_state"][late]
    assert np.all(np.diff(g, axis=0) <= 1e-12)
    assert np.max(log["bound_estimates"].sum(axis=1)) < 20.0
    robust = np.abs(log["robust_torque"][:, 1])
    assert np.all(robust <= log["bound_estimates"].sum(axis=1) + 1e-9)
    assert ratio < 10.0


# ---------------------------------------------------------------------------
# 3. q_d and q̇_d against the limits, strict
# ---------------------------------------------------------------------------
PAST_LIMITS = f"""\
description: "UR5-like, q_d past shoulder_lift's 0.0 and a fast wrist_3"
trajectory: !Sinusoids
  q0: [0.0, -0.7, 1.5, -1.57, -1.57, 0.0]
  amplitude: [0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
  frequency: [0.5, 0.25, 0.5, 0.5, 0.5, 2.5]
controllers:
  - {{kind: pd_gravity}}
duration: 1.0
settle_time: 0.5
"""


def test_trajectory_past_the_ur5_like_limits_warns_and_strict_refuses(
        tmp_path, capsys):
    from rsdac_drake.analysis.prerun_checks import check_trajectory_limits
    from rsdac_drake.sim.robots import load_plant
    from rsdac_drake.sim.trajectories import SinusoidalTrajectory
    write_ur5_like(tmp_path)
    true = load_plant(str(tmp_path / "ur5_true.urdf"))
    nominal = load_plant(str(tmp_path / "ur5_nominal.urdf"))
    q0 = [0.0, -0.7, 1.5, -1.57, -1.57, 0.0]
    trajectory = SinusoidalTrajectory(q0, [0, 1.0, 0, 0, 0, 1.0],
                                      [0.5, 0.25, 0.5, 0.5, 0.5, 2.5])
    # By hand: q_d of shoulder_lift = −0.7 + sin(π t / 2) first passes 0.0
    # at t = (2/π) asin(0.7) = 0.4936 s and peaks at 0.3 at t = 1 s;
    # q̇_d of wrist_3 = 2π 2.5 cos(5π t), 15.71 rad/s at t = 0 > 3.2.
    first_q = 2.0 / math.pi * math.asin(0.7)
    violations = check_trajectory_limits(trajectory, true, nominal, 1.0)
    found = {(v.quantity, v.joint): v for v in violations}
    position = found[("position", "shoulder_lift")]
    assert position.time == pytest.approx(first_q, abs=1.5e-3)
    assert position.worst_value == pytest.approx(0.3, abs=1e-6)
    speed = found[("velocity", "wrist_3")]
    assert speed.time == pytest.approx(0.0)
    assert speed.worst_value == pytest.approx(5.0 * math.pi, rel=1e-6)
    assert ("position", "elbow") not in found

    path = _ur5_scenario(tmp_path, PAST_LIMITS)
    out = tmp_path / "out"
    code = cli.main(["run", str(path), "--out", str(out)])
    err = capsys.readouterr().err
    assert code in (0, 1)
    lines = [line for line in err.splitlines() if "trajectory:" in line]
    q_line = next(line for line in lines if "'shoulder_lift'" in line
                  and "position" in line)
    assert f"t = {first_q:.3g} s" in q_line or "t = 0.494 s" in q_line
    assert "0.3 rad" in q_line
    v_line = next(line for line in lines if "'wrist_3'" in line)
    assert "15.71 rad/s" in v_line and "t = 0 s" in v_line
    assert f"{UR5_VELOCITY[5]:g} rad/s" in v_line
    assert not any("'elbow'" in line for line in lines)

    strict = tmp_path / "strict.yaml"
    strict.write_text(path.read_text() + "strict: true\n")
    strict_out = tmp_path / "strict_out"
    assert cli.main(["run", str(strict), "--out", str(strict_out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rsdac-drake: error: ")
    assert "shoulder_lift" in err and "strict: true" in err
    assert not strict_out.exists()


# ---------------------------------------------------------------------------
# 4. A continuous law on a discrete plant
# ---------------------------------------------------------------------------
def test_continuous_rdac_on_a_discrete_six_joint_plant_says_sample_period(
        tmp_path):
    from rsdac_drake.study.scenarios import design_warnings, load_scenario
    path = _ur5_scenario(tmp_path, f"""\
trajectory: !Sinusoids
  q0: {UR5_Q0}
  amplitude: [0.2, 0.2, 0.2, 0.2, 0.2, 0.2]
  frequency: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
controllers:
  - {{kind: rdac}}
  - {{kind: rdac, name: rdac_1khz, sample_period: 0.001}}
duration: 0.5
settle_time: 0.2
""")
    path.write_text(path.read_text().replace(
        "  true_model: ur5_true.urdf\n",
        "  true_model: ur5_true.urdf\n  time_step: 0.001\n"))
    warnings = design_warnings(load_scenario(path))
    rdac = [w for w in warnings if w.startswith("rdac:")]
    assert any("sample_period: 0.001" in w and "discrete" in w
               for w in rdac), warnings
    assert not any("sample_period: 0.001" in w and "discrete" in w
                   for w in warnings if w.startswith("rdac_1khz:"))


# ---------------------------------------------------------------------------
# 5. SCARA, sliding_mode at 1 kHz: holds logged once, per-joint units
# ---------------------------------------------------------------------------
SCARA = """\
description: "SCARA, sliding_mode sampled at 1 kHz"
robot:
  nominal_model: scara_nominal.urdf
  true_model: scara_true.urdf
trajectory: !Sinusoids
  q0: [0.3, 0.6, -0.1, 0.0]
  amplitude: [0.3, 0.3, 0.05, 0.5]
  frequency: [0.5, 0.5, 0.5, 0.5]
uncertainty:
  torque_limits: true
controllers:
  - {kind: sliding_mode, sample_period: 0.001}
duration: 0.4
settle_time: 0.2
"""


def test_scara_sliding_mode_torque_metrics_come_from_the_holds(
        tmp_path, capsys):
    write_scara(tmp_path)
    path = tmp_path / "scara.yaml"
    path.write_text(SCARA, encoding="utf-8")
    out = tmp_path / "out"
    code = cli.main(["run", str(path), "--out", str(out)])
    err = capsys.readouterr().err
    assert code in (0, 1)
    entry = _metrics(out)["controllers"]["sliding_mode"]
    log = _log(out, "sliding_mode")
    t_holds, holds = log["t_holds"], log["tau_holds"]
    hold_end = float(log["hold_end"])
    # One hold per 1 ms sample, each once.
    np.testing.assert_allclose(np.diff(t_holds), 1e-3, atol=1e-9)
    assert t_holds.size == pytest.approx(400, abs=1)
    tv = float(np.sum(np.abs(np.diff(holds, axis=0))))
    metrics = entry["metrics"]
    assert metrics["torque_total_variation"] == pytest.approx(tv, rel=1e-9)
    assert metrics["torque_total_variation_rate"] == pytest.approx(
        tv / (hold_end - t_holds[0]), rel=1e-9)
    assert metrics["peak_torque"] == pytest.approx(np.max(np.abs(holds)),
                                                   rel=1e-12)
    energy = float(np.sum(np.sum(holds ** 2, axis=1)
                          * np.diff(np.append(t_holds, hold_end))))
    assert metrics["torque_energy"] == pytest.approx(energy, rel=1e-9)
    # The 2 ms log would see half the flips: its TV is smaller.
    tv_log = float(np.sum(np.abs(np.diff(log["tau"], axis=0))))
    assert tv > tv_log
    assert entry["torque_metrics"]["from"] != "log"
    ratio = np.max(np.abs(holds) / np.array(SCARA_EFFORT))
    assert metrics["peak_torque_ratio"] == pytest.approx(ratio, rel=1e-9)
    # Units per joint: the quill's error in m, its force in N.
    summary = (out / "summary.md").read_text(encoding="utf-8")
    assert "RMS ‖e‖ after settling (mixed: rad, m)" in summary
    assert "peak \\|T\\| (mixed: N m, N)" in summary
    assert "Joints (position, effort unit): " in summary
    assert "quill (m, N)" in summary and "wrist (rad, N m)" in summary
    # The sampled-loop check covers sliding_mode: its PD part held over
    # h = 1 ms on the wrist (the true tool's I_zz = 0.003 × 1.3 + 0.002 ×
    # 0.5 = 0.0049 kg m²) is outside its stable region. By hand, the
    # one-period map of I ë = u held, u = −k_a μ e − (k_a + I₀ μ) ė:
    h, inertia = 1e-3, 0.003 * 1.3 + 0.002 * 0.5
    k_p, k_d = 20.0 * 10.0, 20.0 + 0.003 * 10.0
    step = (np.array([[1.0, h], [0.0, 1.0]])
            + np.array([[h * h / (2 * inertia)], [h / inertia]])
            @ np.array([[-k_p, -k_d]]))
    radius = max(abs(np.linalg.eigvals(step)))        # 3.10
    assert radius > 1.0
    from rsdac_drake.study.scenarios import design_checks, load_scenario
    loop = next(c.check for c in design_checks(load_scenario(path))
                if c.label == "sliding_mode"
                and getattr(c.check, "sampled_radius", None) is not None)
    assert not loop.sampled_stable
    assert loop.sampled_radius == pytest.approx(radius, rel=0.05)
    assert ("sliding_mode: the sliding_mode loop sampled at h = 1 ms is "
            "unstable" in err)


# ---------------------------------------------------------------------------
# 6. The pendulum runs every controller kind
# ---------------------------------------------------------------------------
KINDS = ("rdac", "rdac_nominal", "idc", "pd_gravity", "sliding_mode",
         "slotine_li", "slotine_li_desired")


def test_the_pendulum_runs_every_controller_kind(tmp_path, capsys):
    write_pendulum(tmp_path)
    controllers = "\n".join(
        f"  - {{kind: {k}"
        + (", sample_period: 0.001}" if k == "sliding_mode" else "}")
        for k in KINDS)
    path = tmp_path / "pendulum.yaml"
    path.write_text(f"""\
robot:
  nominal_model: pendulum.urdf
  true_model: pendulum.urdf
  mismatch: {{mass_scale: 1.3}}
trajectory: !Sinusoids
  q0: [0.5]
  amplitude: [0.4]
  frequency: [0.5]
controllers:
{controllers}
duration: 0.5
settle_time: 0.25
""", encoding="utf-8")
    out = tmp_path / "out"
    code = cli.main(["compare", str(path), "--out", str(out)])
    capsys.readouterr()
    metrics = _metrics(out)["controllers"]
    assert code == 0 and set(metrics) == set(KINDS)
    for kind in KINDS:
        log = _log(out, kind)
        assert log["q"].shape[1] == 1
        assert metrics[kind]["status"] == "finished"
        # Tracks a reachable swing: the error stays well under 0.4 rad
        # and the torque under the 20 N m limit's 2 m g l ≈ 7.8 N m.
        e = log["q"][:, 0] - log["q_d"][:, 0]
        assert np.max(np.abs(e)) < 0.2, kind
        if kind != "sliding_mode":  # its fixed bound ρ is not small
            assert np.max(np.abs(log["tau"])) < PENDULUM_EFFORT, kind
