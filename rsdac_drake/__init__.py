"""rsdac-drake: robust decentralized adaptive trajectory tracking (RDAC) for
robot arms, as Drake systems. See README.md for the public API."""

from .control.params import RdacParams
from .control.dynamics import ManipulatorDynamics
from .control.feedforward import NominalFeedforwardTable
from .control.controller import RobustAdaptiveController
from .sim.trajectories import (DesiredTrajectorySource, DrakeTrajectory,
                           MinimumJerkTrajectory, SinusoidalTrajectory,
                           TabulatedTrajectory)
from .sim.uncertainty import (RandomDisturbance, SensorNoise,
                          SinusoidalDisturbance, StepDisturbance,
                          SumOfDisturbances, TorqueLimiter,
                          UnstructuredUncertainty, effort_limits_of)
from .sim.robots import (ROBOTS, Mismatch, add_models_package, add_plant,
                     get_robot, load_plant, load_true_plant, models_path)
from .baselines.classical import (PdGravityController, SlidingModeController,
                        make_idc, matched_idc_gains, matched_pd_gains)
from .control.sampling import sample_and_hold
from .sim.closed_loop import (CONTROLLERS, ClosedLoopLog, make_controller,
                          simulate_closed_loop)
from .baselines.regressor import InertialParameterRegressor
from .baselines.slotine_li import (DesiredRegressorTable, SlotineLiController,
                         SlotineLiGains)
from .analysis.certificate import (GuaranteePrediction, RunCertificate, certify_run,
                          fit_uncertainty_bounds, inertia_bounds,
                          joint_damping, lyapunov_envelope,
                          predict_guarantee)
from .analysis.sampling_check import (SamplingCheck, StiffnessCheck, check_sampling,
                             check_stiffness)
from .analysis.prerun_checks import (LimitViolation, LoopCheck, TorqueDemand,
                            check_loop, check_torque_demand,
                            check_trajectory_limits)

__all__ = [
    # the controller and its model
    "RdacParams", "RobustAdaptiveController", "ManipulatorDynamics",
    "NominalFeedforwardTable",
    # trajectories
    "DesiredTrajectorySource", "SinusoidalTrajectory",
    "MinimumJerkTrajectory", "TabulatedTrajectory", "DrakeTrajectory",
    # the true robot's imperfections
    "UnstructuredUncertainty", "SinusoidalDisturbance", "StepDisturbance",
    "RandomDisturbance", "SumOfDisturbances", "SensorNoise",
    "TorqueLimiter", "effort_limits_of",
    # robots
    "ROBOTS", "get_robot", "load_plant", "load_true_plant", "add_plant",
    "add_models_package", "models_path", "Mismatch",
    # baselines
    "make_idc", "matched_idc_gains", "PdGravityController",
    "matched_pd_gains", "SlidingModeController", "sample_and_hold",
    # closed loop
    "CONTROLLERS", "make_controller", "simulate_closed_loop",
    "ClosedLoopLog",
    # guarantees
    "certify_run", "RunCertificate", "predict_guarantee",
    "GuaranteePrediction", "fit_uncertainty_bounds", "lyapunov_envelope",
    "inertia_bounds", "joint_damping",
    # design rules before a run (sampled loop, continuous stiffness)
    "check_sampling", "SamplingCheck", "check_stiffness", "StiffnessCheck",
    "check_loop", "LoopCheck", "check_torque_demand", "TorqueDemand",
    "check_trajectory_limits", "LimitViolation",
    # the centralized adaptive baseline (docs/comparison.md)
    "InertialParameterRegressor", "SlotineLiController", "SlotineLiGains",
    "DesiredRegressorTable",
]
