"""M(q), the Christoffel Coriolis matrix C(q, v), C(q, y) z and G(q) of a
MultibodyPlant, in the paper's form (eq. 1):

    M(q) q̈ + C(q, q̇) q̇ + G(q) = T

Drake gives M (``CalcMassMatrix``), the bias C(q, v) v (``CalcBiasTerm``) and
the gravity generalized force τ_g (``CalcGravityGeneralizedForces``), which
sits on the other side of the equation: G(q) = -τ_g(q).

Drake has no Coriolis *matrix*. For fixed q the bias c(v) = C(q, v) v is a
quadratic form in v, and the Christoffel-symbol C of Property 2 is the one
whose bilinear form B(y, z) = C(q, y) z is symmetric (Property 3). So

- polarization:  C(q, y) z = ¼ [c(y + z) - c(y - z)]          (2 bias calls)
- autodiff:      C(q, v) = ½ ∂c/∂v                            (AutoDiffXd plant)

The two methods are independent and the tests check one against the other.

The controller needs M(q) a + C(q, v) y + G(q) at one q (T^n with q = q_d,
v = q̇_d, y = ė_r, a = ë_r). :meth:`ManipulatorDynamics.manipulator_torque`
gets it from two inverse-dynamics calls, ID(q, w, a) = M(q) a + c(q, w)
(``CalcInverseDynamics`` with no applied forces: no gravity, no damping):

    M a + C(q, v) y = ¼ [ID(q, v + y, 2a) − ID(q, v − y, −2a)]

(the polarization above, with the acceleration terms adding up to 4 M a).
That is O(n) work and no mass matrix.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import InitializeAutoDiff, ExtractGradient
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import Context, ValueProducer


class ManipulatorDynamics:
    """The manipulator-equation terms of a finalized float MultibodyPlant.

    Args:
        plant: a finalized ``MultibodyPlant`` (float) with nq == nv.
        context: the plant context to evaluate in. If omitted, this object
            creates and owns a scratch context (so it is not thread-safe;
            pass a context per thread or per system context instead).

    Each method sets the positions (and velocities) it needs in the context
    and leaves them there.
    """

    def __init__(self, plant: MultibodyPlant, context: Context | None = None):
        if not plant.is_finalized():
            raise ValueError(
                "ManipulatorDynamics needs a finalized MultibodyPlant; call "
                "plant.Finalize() first")
        if plant.num_positions() != plant.num_velocities():
            raise ValueError(
                f"ManipulatorDynamics needs nq == nv (got nq = "
                f"{plant.num_positions()}, nv = {plant.num_velocities()}): "
                "the manipulator equation M(q) q̈ + C q̇ + G = T is written in "
                "joint coordinates; weld a floating base to the world")
        self._plant = plant
        self._n = plant.num_velocities()
        self._context = context if context is not None else (
            plant.CreateDefaultContext())
        self._ad_plant = None
        self._ad_context = None
        self._no_forces = MultibodyForces(plant)

    def __deepcopy__(self, memo):
        # A copy shares the plant (a model, not per-context data) and gets a
        # clone of the context: so a cache entry holding this object gives
        # every cloned system context a plant context of its own.
        return ManipulatorDynamics(self._plant, self._context.Clone())

    @property
    def plant(self) -> MultibodyPlant:
        return self._plant

    @property
    def context(self) -> Context:
        return self._context

    @property
    def num_joints(self) -> int:
        return self._n

    # ---- the paper's terms ------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        """M(q), n x n (includes the reflected rotor inertia of the drives)."""
        self._set_q(q, "mass_matrix")
        return self._plant.CalcMassMatrix(self._context)

    def gravity(self, q) -> np.ndarray:
        """G(q) of eq. (1): minus Drake's gravity generalized force."""
        self._set_q(q, "gravity")
        return -self._plant.CalcGravityGeneralizedForces(self._context)

    def bias(self, q, v) -> np.ndarray:
        """C(q, v) v: Coriolis, centripetal and gyroscopic terms."""
        self._set_q(q, "bias")
        return self._bias_at_current_q(self._vector("v", v, "bias"))

    def coriolis_product(self, q, y, z) -> np.ndarray:
        """C(q, y) z = C(q, z) y (Property 3), by polarization of the bias."""
        self._set_q(q, "coriolis_product")
        y = self._vector("y", y, "coriolis_product")
        z = self._vector("z", z, "coriolis_product")
        return 0.25 * (self._bias_at_current_q(y + z)
                       - self._bias_at_current_q(y - z))

    def coriolis_matrix(self, q, v) -> np.ndarray:
        """The Christoffel-symbol Coriolis matrix C(q, v), by polarization:
        column j is C(q, v) e_j = C(q, e_j) v."""
        self._set_q(q, "coriolis_matrix")
        v = self._vector("v", v, "coriolis_matrix")
        C = np.empty((self._n, self._n))
        for j in range(self._n):
            e_j = np.zeros(self._n)
            e_j[j] = 1.0
            C[:, j] = 0.25 * (self._bias_at_current_q(v + e_j)
                              - self._bias_at_current_q(v - e_j))
        return C

    def coriolis_matrix_autodiff(self, q, v) -> np.ndarray:
        """C(q, v) = ½ ∂(C(q, v) v)/∂v, by automatic differentiation of
        CalcBiasTerm on an AutoDiffXd copy of the plant (a second method,
        independent of the polarization in :meth:`coriolis_matrix`)."""
        if self._ad_plant is None:
            self._ad_plant = self._plant.ToAutoDiffXd()
            self._ad_context = self._ad_plant.CreateDefaultContext()
        q = self._vector("q", q, "coriolis_matrix_autodiff")
        v = self._vector("v", v, "coriolis_matrix_autodiff")
        # Same parameters as this object's context (masses may be changed).
        self._ad_context.SetTimeStateAndParametersFrom(self._context)
        # q is constant: zero derivatives with respect to the n velocities.
        self._ad_plant.SetPositions(
            self._ad_context,
            InitializeAutoDiff(q, np.zeros((self._n, self._n))).reshape(-1))
        self._ad_plant.SetVelocities(self._ad_context,
                                     InitializeAutoDiff(v).reshape(-1))
        c = self._ad_plant.CalcBiasTerm(self._ad_context)
        return 0.5 * ExtractGradient(c)

    def manipulator_torque(self, q, v, y, a) -> np.ndarray:
        """M(q) a + C(q, v) y + G(q), from two inverse-dynamics calls (see
        the module docstring)."""
        plant, context = self._plant, self._context
        who = "manipulator_torque"
        v = self._vector("v", v, who)
        y = self._vector("y", y, who)
        a = self._vector("a", a, who)
        self._set_q(q, who)
        plant.SetVelocities(context, v + y)
        plus = plant.CalcInverseDynamics(context, 2.0 * a, self._no_forces)
        plant.SetVelocities(context, v - y)
        minus = plant.CalcInverseDynamics(context, -2.0 * a, self._no_forces)
        return (0.25 * (plus - minus)
                - plant.CalcGravityGeneralizedForces(context))

    # ---- internals --------------------------------------------------------
    def _vector(self, name: str, value, who: str) -> np.ndarray:
        """``value`` as a float array of n; ValueError otherwise (a wrong
        size would abort the process inside Drake, not raise)."""
        array = np.asarray(value, dtype=float)
        if array.shape != (self._n,):
            raise ValueError(
                f"ManipulatorDynamics.{who}: {name} must have {self._n} "
                f"values (one per joint of the plant); got shape "
                f"{array.shape}")
        return array

    def _set_q(self, q, who: str) -> None:
        self._plant.SetPositions(self._context, self._vector("q", q, who))

    def _bias_at_current_q(self, v) -> np.ndarray:
        self._plant.SetVelocities(self._context, v)
        return self._plant.CalcBiasTerm(self._context)


def declare_dynamics_scratch(system, plant: MultibodyPlant,
                             description: str):
    """Declares on the LeafSystem ``system`` a cache entry holding a
    :class:`ManipulatorDynamics` of ``plant``: one plant context per system
    context (deep-copied on Clone), a scratch that depends on nothing and
    is never recomputed. ``entry.Eval(context)`` returns it."""
    return system.DeclareCacheEntry(
        description=description,
        value_producer=ValueProducer(
            allocate=lambda: AbstractValue.Make(ManipulatorDynamics(plant)),
            calc=lambda context, value: None),
        prerequisites_of_calc={system.nothing_ticket()})
