"""A zero-order hold around any controller with Drake's controller ports.

:func:`sample_and_hold` samples a continuous-time controller at a fixed
period, the way a digital controller runs, without changing the controller:
the ``generalized_force`` (and ``actuation``) it exports is the controller's
output sampled at t_k = k h and held until t_{k+1} by Drake's
``ZeroOrderHold``. Other outputs are exported unheld. The RDAC controller has
its own sampled mode (``RobustAdaptiveController(sample_period=h)``), which
also discretizes its adaptive state; use this for the baselines.
"""

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ZeroOrderHold

_INPUTS = ("estimated_state", "desired_state", "desired_acceleration")
_HELD = ("generalized_force", "actuation")


def sample_and_hold(controller, period: float):
    """A Diagram with ``controller``'s ports whose torque outputs are held
    over ``period`` seconds."""
    if (isinstance(period, bool) or not isinstance(period, (int, float))
            or not np.isfinite(period) or period <= 0.0):
        raise ValueError(f"sample_and_hold: period must be a finite number > "
                         f"0 (seconds); got {period!r}")
    builder = DiagramBuilder()
    builder.AddSystem(controller)
    for name in _INPUTS:
        if controller.HasInputPort(name):
            builder.ExportInput(controller.GetInputPort(name), name)
    for index in range(controller.num_output_ports()):
        port = controller.get_output_port(index)
        if port.get_name() in _HELD:
            hold = builder.AddSystem(ZeroOrderHold(period, port.size()))
            builder.Connect(port, hold.get_input_port())
            builder.ExportOutput(hold.get_output_port(), port.get_name())
        else:
            builder.ExportOutput(port, port.get_name())
    diagram = builder.Build()
    diagram.set_name(f"sampled {controller.get_name() or 'controller'}")
    return diagram
