"""What RDAC is compared with: Drake's InverseDynamicsController with
matched gains, PD plus gravity, sliding mode, and Slotine-Li parameter
adaptation with its regressor. Imports only ``control``."""

# The names of the former module rsdac_drake.baselines.
from .classical import (PdGravityController,  # noqa: F401
                        SlidingModeController, make_idc,
                        matched_idc_gains, matched_pd_gains)
