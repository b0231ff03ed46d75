"""rsdac-drake: robust decentralized adaptive trajectory tracking (RDAC) for
robot arms, as Drake systems. See README.md for the public API."""

from .params import RdacParams
from .dynamics import ManipulatorDynamics
from .feedforward import NominalFeedforwardTable
from .controller import RobustAdaptiveController
from .trajectories import (DesiredTrajectorySource, DrakeTrajectory,
                           SinusoidalTrajectory)
from .uncertainty import SinusoidalDisturbance, UnstructuredUncertainty
from .robots import ROBOTS, add_models_package, add_plant, get_robot, \
    load_plant, models_path
from .baselines import make_idc, matched_idc_gains
from .closed_loop import CONTROLLERS, ClosedLoopLog, make_controller, \
    simulate_closed_loop
from .certificate import GuaranteePrediction, RunCertificate, certify_run, \
    fit_uncertainty_bounds, inertia_bounds, joint_damping, \
    lyapunov_envelope, predict_guarantee

__all__ = [
    "RdacParams", "ManipulatorDynamics", "NominalFeedforwardTable",
    "RobustAdaptiveController", "DesiredTrajectorySource", "DrakeTrajectory",
    "SinusoidalTrajectory", "SinusoidalDisturbance",
    "UnstructuredUncertainty", "ROBOTS", "add_models_package", "add_plant",
    "get_robot", "load_plant", "models_path", "make_idc",
    "matched_idc_gains", "CONTROLLERS", "ClosedLoopLog", "make_controller",
    "simulate_closed_loop", "GuaranteePrediction", "RunCertificate",
    "certify_run", "fit_uncertainty_bounds", "inertia_bounds",
    "joint_damping", "lyapunov_envelope", "predict_guarantee",
]
