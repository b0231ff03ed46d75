"""Baseline controllers compared against RDAC, with gains matched to it.

Matched poles. Linearized about e = 0 with a decoupled inertia m_i (the
diagonal of M₀ at a reference configuration), RDAC's nominal loop on joint i is

    m_i ė_s = -k_a e_s,   ė = -μ e + e_s   →   (s + μ)(s + k_a / m_i),

and Drake's InverseDynamicsController gives ë + k_d ė + k_p e = 0. The same
poles need

    k_p,i = μ k_a / m_i,    k_d,i = μ + k_a / m_i,    k_i = 0.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import InverseDynamicsController

from .controller import check_nominal_plant
from .dynamics import ManipulatorDynamics
from .params import RdacParams


def matched_idc_gains(nominal_plant: MultibodyPlant, params: RdacParams,
                      q_ref) -> tuple[np.ndarray, np.ndarray]:
    """(k_p, k_d) per joint giving the poles -μ and -k_a / m_i of RDAC's PD
    part, with m_i = M₀(q_ref)_ii."""
    n = nominal_plant.num_velocities()
    m = np.diag(ManipulatorDynamics(nominal_plant).mass_matrix(q_ref))
    mu = params.per_joint("mu", n)
    k_a = params.per_joint("k_a", n)
    return mu * k_a / m, mu + k_a / m


def make_idc(nominal_plant: MultibodyPlant, params: RdacParams, q_ref
             ) -> InverseDynamicsController:
    """Drake's InverseDynamicsController on the nominal plant, with a
    reference acceleration input and gains matched to ``params``."""
    check_nominal_plant(nominal_plant, "make_idc")
    kp, kd = matched_idc_gains(nominal_plant, params, q_ref)
    return InverseDynamicsController(
        robot=nominal_plant, kp=kp, ki=np.zeros_like(kp), kd=kd,
        has_reference_acceleration=True)
