"""The baselines' own gains: a scenario's ``kp``, ``kd`` for idc (per unit
of nominal inertia, as Drake's InverseDynamicsController takes them) and
pd_gravity (N m/rad, N m s/rad), read back from the systems the runner
builds, checked by the pre-run checks, refused when wrong; absent, the
matched-pole rule. On the unseen light-wrist arm (tests/light_wrist_arm.py)
and a two-joint arm written here."""

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import PidController

from light_wrist_arm import scenario_text, write_light_wrist_arm
from rsdac_drake.baselines.classical import PdGravityController
from rsdac_drake.study import cli
from rsdac_drake.study.scenarios import (ScenarioError, design_checks,
                                         load_plant, load_scenario,
                                         make_scenario_controller,
                                         make_trajectory, model_location,
                                         run_scenario)

Q0 = np.array([0.0, 0.5, -0.8, 0.3])  # scenario_text's q_d(0)


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    folder = tmp_path_factory.mktemp("own_gains")
    nominal, true = write_light_wrist_arm(folder)
    return folder, nominal, true


def _scenario(folder, nominal, true, controllers, name="s.yaml",
              duration=0.3):
    path = folder / name
    path.write_text(scenario_text(nominal, true, controllers,
                                  duration=duration), encoding="utf-8")
    return path


def _mass_diagonal(urdf, q):
    """diag M₀(q), straight from Drake's plant (not the package's
    dynamics)."""
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(urdf))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return np.diag(plant.CalcMassMatrix(context))


def _built(path, label):
    """The controller system the runner builds for ``label``."""
    scenario = load_scenario(path)
    config = next(c for c in scenario.controllers if c.label == label)
    nominal = load_plant(model_location(scenario))
    trajectory = make_trajectory(scenario, nominal.num_velocities())
    params = (config.gains or scenario.gains).to_params()
    return make_scenario_controller(config, nominal, params, trajectory,
                                    trajectory.eval(0.0)[0],
                                    scenario.duration)


def _pid(idc):
    (pid,) = [s for s in idc.GetSystems() if isinstance(s, PidController)]
    return pid


def test_idc_gets_its_own_kp_kd_and_the_matched_ones_without(arm):
    folder, nominal, true = arm
    path = _scenario(folder, nominal, true, """\
  - {kind: idc}
  - {kind: idc, name: own, kp: [400.0, 300.0, 200.0, 100.0], kd: 30.0}
  - {kind: idc, name: own_kp, kp: 250.0}""")
    m = _mass_diagonal(nominal, Q0)
    mu, k_a = 10.0, 20.0  # the default gains
    pid = _pid(_built(path, "idc"))
    np.testing.assert_allclose(pid.get_Kp_vector(), mu * k_a / m,
                               rtol=1e-12)
    np.testing.assert_allclose(pid.get_Kd_vector(), mu + k_a / m,
                               rtol=1e-12)
    pid = _pid(_built(path, "own"))
    np.testing.assert_array_equal(pid.get_Kp_vector(),
                                  [400.0, 300.0, 200.0, 100.0])
    np.testing.assert_array_equal(pid.get_Kd_vector(), [30.0] * 4)
    np.testing.assert_array_equal(pid.get_Ki_vector(), [0.0] * 4)
    # One key given: the other stays matched.
    pid = _pid(_built(path, "own_kp"))
    np.testing.assert_array_equal(pid.get_Kp_vector(), [250.0] * 4)
    np.testing.assert_allclose(pid.get_Kd_vector(), mu + k_a / m,
                               rtol=1e-12)


def test_pd_gravity_gets_its_own_torque_gains(arm):
    folder, nominal, true = arm
    path = _scenario(folder, nominal, true, """\
  - {kind: pd_gravity}
  - {kind: pd_gravity, name: own, kp: 50.0, kd: [9.0, 7.0, 5.0, 0.5]}""")
    m = _mass_diagonal(nominal, Q0)
    matched = _built(path, "pd_gravity")
    assert isinstance(matched, PdGravityController)
    np.testing.assert_allclose(matched.kp, [200.0] * 4, rtol=1e-12)
    np.testing.assert_allclose(matched.kd, 20.0 + 10.0 * m, rtol=1e-12)
    own = _built(path, "own")
    np.testing.assert_array_equal(own.kp, [50.0] * 4)
    np.testing.assert_array_equal(own.kd, [9.0, 7.0, 5.0, 0.5])


def test_the_matched_gains_written_out_run_the_same_loop(arm):
    """kp, kd equal to the matched values give the run the rule gives."""
    folder, nominal, true = arm
    m = _mass_diagonal(nominal, Q0)
    kp = ", ".join(repr(float(x)) for x in 10.0 * 20.0 / m)
    kd = ", ".join(repr(float(x)) for x in 10.0 + 20.0 / m)
    path = _scenario(folder, nominal, true, f"""\
  - {{kind: idc}}
  - {{kind: idc, name: written, kp: [{kp}], kd: [{kd}]}}""",
                     name="written.yaml", duration=0.2)
    logs = run_scenario(load_scenario(path), warn=lambda message: None)
    np.testing.assert_allclose(logs["written"].tau, logs["idc"].tau,
                               rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(logs["written"].q, logs["idc"].q,
                               rtol=1e-9, atol=1e-12)


def test_the_checks_before_the_run_see_the_own_gains(arm):
    """On a true arm equal to the model, idc's loop is ë + kd ė + kp e = 0
    on every joint: its fastest rate is √kp when kd² < 4 kp."""
    folder, nominal, _ = arm
    for kp, kd in ((400.0, 10.0), (1.0e8, 100.0)):
        path = _scenario(folder, nominal, nominal,
                         f"  - {{kind: idc, kp: {kp}, kd: {kd}}}",
                         name="checks.yaml")
        (loop,) = [c.check for c in design_checks(load_scenario(path))
                   if type(c.check).__name__ == "LoopCheck"]
        assert loop.stiffness == pytest.approx(np.sqrt(kp), rel=1e-6)
        assert loop.stable_on_true
    # The stiff one says how far to scale its own gains down, and that
    # factor passes.
    assert loop.stiff and "scale its kp and kd by at most" in loop.warning
    factor = loop.gain_scale_limit
    path = _scenario(folder, nominal, nominal,
                     f"  - {{kind: idc, kp: {kp * factor * 0.99}, "
                     f"kd: {kd * factor * 0.99}}}", name="checks.yaml")
    (loop,) = [c.check for c in design_checks(load_scenario(path))
               if type(c.check).__name__ == "LoopCheck"]
    assert not loop.stiff


BAD = [
    ("{kind: idc, kp: -1.0, kd: 2.0}", "'controllers[0].kp'",
     "must be finite numbers > 0"),
    ("{kind: idc, kp: 10.0, kd: [0.0]}", "'controllers[0].kd'",
     "must be finite numbers > 0"),
    ("{kind: idc, kp: [.nan], kd: 2.0}", "'controllers[0].kp'",
     "must be finite numbers > 0"),
    ("{kind: pd_gravity, kp: .inf, kd: 2.0}", "'controllers[0].kp'",
     "must be finite numbers > 0"),
    ("{kind: idc, kp: [1.0, 2.0], kd: 2.0}", "'controllers[0].kp'",
     "needs 1 value (for every joint) or 4 (one per joint"),
    ("{kind: pd_gravity, kp: 1.0, kd: [1, 2, 3, 4, 5]}",
     "'controllers[0].kd'", "or 4 (one per joint of the robot); got 5"),
    ("{kind: rdac, kp: 1.0}", "'controllers[0].kp'",
     "is read by idc and pd_gravity only"),
    ("{kind: sliding_mode, kd: 1.0}", "'controllers[0].kd'",
     "is read by idc and pd_gravity only"),
    ("{kind: idc, kp: fast, kd: 1.0}", "'controllers[0].kp'",
     "must be a number or a list of numbers"),
]


@pytest.mark.parametrize("entry, key, message", BAD)
def test_bad_own_gains_are_refused_before_any_run(arm, tmp_path, entry, key,
                                                  message, capsys):
    _, nominal, true = arm
    path = _scenario(tmp_path, nominal, true, f"  - {entry}")
    with pytest.raises(ScenarioError) as error:
        run_scenario(load_scenario(path))
    text = str(error.value)
    assert str(path) in text and key in text and message in text, text
    assert "\n" not in text
    out = tmp_path / "out"
    assert cli.main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rsdac-drake: error: ") and key in err
    assert not out.exists()
