"""simulate_closed_loop refuses a true model whose joints are not the
controller's nominal plant's (name, type, order), with a ModelError before
it builds anything, for every controller that exposes its plant: RDAC, the
baselines, Drake's InverseDynamicsController and a sampled baseline."""

import numpy as np
import pytest

from arm4 import write_arm4
from rsdac_drake.baselines.classical import (PdGravityController,
                                             SlidingModeController)
from rsdac_drake.control.params import RdacParams
from rsdac_drake.control.sampling import sample_and_hold
from rsdac_drake.sim import closed_loop
from rsdac_drake.sim.closed_loop import (make_controller, nominal_plant_of,
                                         simulate_closed_loop)
from rsdac_drake.sim.robots import ModelError, load_plant
from rsdac_drake.sim.trajectories import SinusoidalTrajectory


def _controllers(nominal):
    params = RdacParams()
    yield "rdac", make_controller("rdac", nominal, params)
    yield "idc", make_controller("idc", nominal, params)
    yield "slotine_li", make_controller("slotine_li", nominal, params)
    yield "pd_gravity", PdGravityController(nominal, 100.0, 20.0)
    yield "sliding_mode", SlidingModeController(nominal, params, 1.0)
    yield "pd_gravity sampled", sample_and_hold(
        PdGravityController(nominal, 100.0, 20.0), 0.002)


@pytest.mark.parametrize("true_options, joint, words", [
    ({"prismatic": True}, 3, ("'j3' (revolute)", "'j3' (prismatic)")),
    ({"joint_names": ("j1", "j2", "elbow", "j4")}, 3, ("'j3'", "'elbow'")),
])
def test_a_true_model_with_other_joints_is_refused_before_the_build(
        tmp_path, monkeypatch, true_options, joint, words):
    nominal_path, true_path = write_arm4(tmp_path, true=true_options)
    nominal = load_plant(str(nominal_path))

    def no_build(*args, **kwargs):
        raise AssertionError("the diagram was built")
    monkeypatch.setattr(closed_loop, "add_plant", no_build)
    trajectory = SinusoidalTrajectory(np.zeros(4), np.full(4, 0.05),
                                      np.full(4, 0.5))
    for name, controller in _controllers(nominal):
        assert nominal_plant_of(controller) is not None, name
        with pytest.raises(ModelError) as raised:
            simulate_closed_loop(str(true_path), controller, trajectory,
                                 duration=0.1)
        text = str(raised.value)
        assert f"joint {joint} is" in text and str(true_path) in text, name
        assert all(word in text for word in words), (name, text)
        assert "\n" not in text


def test_the_nominal_plant_is_the_one_the_controller_was_built_with(
        tmp_path):
    nominal = load_plant(str(write_arm4(tmp_path)[0]))
    for name, controller in _controllers(nominal):
        if name == "idc":  # Drake keeps its own copy of the plant
            plant = nominal_plant_of(controller)
            assert plant.num_velocities() == 4 and [
                plant.get_joint(plant.get_joint_actuator(a).joint().index())
                .name() for a in plant.GetJointActuatorIndices()] == [
                "j1", "j2", "j3", "j4"]
        else:
            assert nominal_plant_of(controller) is nominal, name
