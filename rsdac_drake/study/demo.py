"""The README's demo: the mismatched two-link arm under RDAC, Drake's
InverseDynamicsController and RDAC with its robust term off.

The true arm (``two_link_true.urdf``) is heavier than the nominal model, its
centres of mass sit further out, it carries an unmodelled 0.5 kg tip payload
and has joint damping (docs/models.md); on top of that T_u adds viscous and
Coulomb friction and a sinusoidal disturbance torque.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..sim.closed_loop import ClosedLoopLog, make_controller, simulate_closed_loop
from ..analysis.metrics import tracking_metrics
from ..control.params import RdacParams
from .results import markdown_rows
from ..sim.robots import Robot, get_robot, load_plant
from ..sim.trajectories import SinusoidalTrajectory
from ..sim.uncertainty import SinusoidalDisturbance, UnstructuredUncertainty

DEMO_CONTROLLERS = ("rdac", "idc", "rdac_nominal")


@dataclasses.dataclass
class DemoSetup:
    """Everything the demo run fixes besides the controller."""

    robot: Robot
    trajectory: SinusoidalTrajectory
    initial_error: np.ndarray
    settle_time: float
    viscous: float = 0.5
    coulomb: float = 1.0
    disturbance_amplitude: tuple = (2.0, 1.0)
    disturbance_frequency: tuple = (0.5, 0.7)

    def make_uncertainty(self) -> UnstructuredUncertainty:
        """A fresh T_u block (a system belongs to one diagram)."""
        return UnstructuredUncertainty(
            self.trajectory.num_joints, viscous=self.viscous,
            coulomb=self.coulomb,
            disturbance=SinusoidalDisturbance(self.disturbance_amplitude,
                                              self.disturbance_frequency))


def two_link_setup() -> DemoSetup:
    """The demo's trajectory, uncertainty and initial error."""
    return DemoSetup(
        robot=get_robot("two_link"),
        trajectory=SinusoidalTrajectory(q0=[0.3, 0.5], amplitude=[0.6, 0.8],
                                        frequency=[0.25, 0.35]),
        initial_error=np.array([0.05, -0.05]),
        settle_time=2.0)


def iiwa_setup() -> DemoSetup:
    """The seven-joint arm: iiwa 14 nominal model against the heavier true
    arm with a 2 kg tip payload (docs/models.md), sinusoids on every joint,
    friction and a disturbance torque. Gains: see :func:`iiwa_params`."""
    n = 7
    return DemoSetup(
        robot=get_robot("iiwa14"),
        trajectory=SinusoidalTrajectory(
            q0=[0.0, 0.5, 0.0, -1.0, 0.0, 0.6, 0.0],
            amplitude=[0.5, 0.3, 0.4, 0.4, 0.5, 0.4, 0.5],
            frequency=[0.2, 0.25, 0.3, 0.2, 0.35, 0.3, 0.4]),
        initial_error=np.full(n, 0.02),
        settle_time=2.0, viscous=1.0, coulomb=2.0,
        disturbance_amplitude=(2.0,) * n, disturbance_frequency=(0.5,) * n)


def iiwa_params() -> RdacParams:
    """Boundary-layer gains for the iiwa set-up (k_a = 50 N m s/rad: the
    reflected rotor inertia, about 1.2 to 8.6 kg m², dominates M)."""
    return RdacParams(k_a=50.0)


def run_demo(duration: float = 10.0, params: RdacParams | None = None,
             controllers=DEMO_CONTROLLERS, setup: DemoSetup | None = None
             ) -> dict[str, ClosedLoopLog]:
    """Runs each controller of ``controllers`` on the demo set-up; returns
    the logs by controller name."""
    setup = setup or two_link_setup()
    params = params or RdacParams()
    nominal = load_plant(setup.robot.nominal_url)
    q_ref = setup.trajectory.eval(0.0)[0]
    logs = {}
    for kind in controllers:
        controller = make_controller(kind, nominal, params, q_ref=q_ref)
        logs[kind] = simulate_closed_loop(
            setup.robot.true_url, controller, setup.trajectory,
            duration=duration, uncertainty=setup.make_uncertainty(),
            initial_error=setup.initial_error, name=kind)
    return logs


def metrics_table(logs: dict[str, ClosedLoopLog], settle_time: float) -> str:
    """A Markdown table of :func:`~rsdac_drake.analysis.metrics.tracking_metrics`."""
    header = ["controller", "RMS ‖e‖ after settling (rad)",
              "max ‖e‖ after settling (rad)", "peak torque (N m)",
              "∫‖T‖² dt (N² m² s)", "wall time (s)"]
    rows = []
    for name, log in logs.items():
        m = tracking_metrics(log, settle_time)
        rows.append([name, f"{m['rms_error']:.2e}", f"{m['max_error']:.2e}",
                     f"{m['peak_torque']:.1f}", f"{m['torque_energy']:.0f}",
                     f"{log.wall_time:.1f}"])
    return markdown_rows(header, rows)
