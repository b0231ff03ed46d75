"""The regressor Y(q, v, a, b) of a MultibodyPlant: its manipulator torque
written as a matrix times the lumped inertial parameters θ.

    Y(q, v, a, b) θ + I_r ⊙ a  =  M(q) a + C(q, v) b + G(q)   [+ F_v b]

θ holds 10 lumped parameters per rigid body (per group of bodies welded
together, the group's composite), in the body frame B and about its origin
Bo:

    θ_B = [m, m c_x, m c_y, m c_z, I_xx, I_yy, I_zz, I_xy, I_xz, I_yz]

(m the mass, c the centre of mass, I the rotational inertia about Bo; the
order of Drake's ``UnitInertia``), and, with ``viscous_friction``, one
viscous coefficient F_v,j per joint (columns diag(b)). C is the
Christoffel-symbol Coriolis matrix (as in :mod:`rsdac_drake.control.dynamics`).
I_r is the reflected rotor inertia of the drives (gear ratio² × rotor
inertia), which Drake adds to M's diagonal: a drive property, not a body's,
so it is a known term by default; ``adapt_reflected_inertia`` makes it n
more parameters (columns diag(a)).

How Y is computed: the manipulator torque is linear in θ, so Y = ∂τ/∂θ
exactly. An AutoDiffXd copy of the plant holds θ₀ in its context, seeded
with the identity (each body's spatial inertia is built from its 10 seeded
parameters as SpatialInertia(m, h/m, I/m)); inverse dynamics evaluated at
float (q, v, a, b) then carries Y in its derivatives. The Coriolis product
with b ≠ v comes from the polarization of :mod:`rsdac_drake.control.dynamics`,

    M a + C(q, v) b = ¼ [ID(q, v + b, 2a) − ID(q, v − b, −2a)],

and G = −τ_g from ``CalcGravityGeneralizedForces``: three AutoDiffXd calls,
nothing written by hand for a particular robot. docs/comparison.md compares
the cost with Drake's symbolic ``DecomposeLumpedParameters``.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import (AutoDiffXd, ExtractGradient,
                                   InitializeAutoDiff)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (BodyIndex, MultibodyForces_,
                                    SpatialInertia_, UnitInertia_)

from ..control.plant_facts import reflected_inertia

PARAMETERS_PER_BODY = ("m", "m*cx", "m*cy", "m*cz", "Ixx", "Iyy", "Izz",
                       "Ixy", "Ixz", "Iyz")


def _check_plant(plant, who: str) -> None:
    if not isinstance(plant, MultibodyPlant):
        raise ValueError(f"{who}: plant must be a MultibodyPlant (float); "
                         f"got {type(plant).__name__}")
    if not plant.is_finalized():
        raise ValueError(f"{who}: the plant is not finalized; call "
                         "plant.Finalize() first")
    if plant.num_positions() != plant.num_velocities():
        raise ValueError(
            f"{who}: the plant has nq = {plant.num_positions()} != nv = "
            f"{plant.num_velocities()}; the regressor is written in joint "
            "coordinates (weld any floating base to the world)")


def parameter_groups(plant: MultibodyPlant) -> list:
    """The parameterized bodies of ``plant``: one per group of bodies welded
    together that is not welded to the world (the group's lowest-index
    body), in index order. Each entry is (body, [bodies of its group])."""
    groups, seen = [], set()
    for i in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        if int(body.index()) in seen or plant.IsAnchored(body):
            continue
        members = sorted(plant.GetBodiesWeldedTo(body),
                         key=lambda b: int(b.index()))
        seen.update(int(b.index()) for b in members)
        groups.append((members[0], members))
    return groups


def _theta_of(mass: float, com, inertia) -> np.ndarray:
    """[m, m c, I_xx, I_yy, I_zz, I_xy, I_xz, I_yz] from m, c and the 3x3
    rotational inertia about the body origin."""
    I = np.asarray(inertia)
    return np.array([mass, *(mass * np.asarray(com)), I[0, 0], I[1, 1],
                     I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


def composite_parameters(plant: MultibodyPlant, context, body,
                         members) -> np.ndarray:
    """θ_B of ``body``: the composite of the welded ``members`` (their masses
    as set in ``context``), in B's frame and about B's origin."""
    total = np.zeros(10)
    for member in members:
        M_MMo_M = member.CalcSpatialInertiaInBodyFrame(context)
        X_BM = plant.CalcRelativeTransform(context, body.body_frame(),
                                           member.body_frame())
        # Re-expressed in B, then shifted from Mo to Bo.
        M_MBo_B = M_MMo_M.ReExpress(X_BM.rotation()).Shift(
            -X_BM.translation())
        total += _theta_of(M_MBo_B.get_mass(), M_MBo_B.get_com(),
                           M_MBo_B.CalcRotationalInertia().CopyToFullMatrix3())
    return total


def joint_viscous_damping(plant: MultibodyPlant, context) -> np.ndarray:
    """The plant's joint damping per generalized velocity (N m s/rad)."""
    damping = np.zeros(plant.num_velocities())
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities() == 0:
            continue
        start = joint.velocity_start()
        damping[start:start + joint.num_velocities()] += np.asarray(
            joint.GetDampingVector(context), dtype=float)
    return damping


class InertialParameterRegressor:
    r"""Y(q, v, a, b) of a finalized float MultibodyPlant (see the module
    docstring for θ, its order and the method).

    Args:
        plant: a finalized float MultibodyPlant with nq == nv (the nominal
            model). Not owned; keep it alive.
        viscous_friction: append one viscous coefficient per joint (θ₀: the
            plant's joint damping; columns diag(b)).
        adapt_reflected_inertia: make I_r n parameters (columns diag(a))
            instead of a known term.
        context: the plant context θ₀ is read from (default: the plant's
            default context).

    Not thread-safe (it owns an AutoDiffXd context); a deep copy gets a
    context of its own, so a copy per system context is safe.
    """

    def __init__(self, plant: MultibodyPlant, *,
                 viscous_friction: bool = False,
                 adapt_reflected_inertia: bool = False, context=None):
        who = "InertialParameterRegressor"
        _check_plant(plant, who)
        self._plant = plant
        self._n = n = plant.num_velocities()
        self._viscous = bool(viscous_friction)
        self._adapt_I_r = bool(adapt_reflected_inertia)
        context = context if context is not None else (
            plant.CreateDefaultContext())
        self._groups = parameter_groups(plant)
        if not self._groups:
            raise ValueError(f"{who}: the plant has no moving bodies")
        names = []
        theta = []
        for body, members in self._groups:
            names += [f"{body.name()}.{p}" for p in PARAMETERS_PER_BODY]
            theta.append(composite_parameters(plant, context, body, members))
        self._I_r = reflected_inertia(plant, context)
        if self._adapt_I_r:
            names += [f"I_r[{j}]" for j in range(n)]
            theta.append(self._I_r)
        if self._viscous:
            names += [f"F_v[{j}]" for j in range(n)]
            theta.append(joint_viscous_damping(plant, context))
        self._names = tuple(names)
        self._theta0 = np.concatenate(theta)
        self._num_inertial = 10 * len(self._groups)
        self._build_autodiff(context)

    def _build_autodiff(self, context) -> None:
        plant = self._plant
        self._ad_plant = plant.ToAutoDiffXd()
        self._ad_context = self._ad_plant.CreateDefaultContext()
        self._ad_context.SetTimeStateAndParametersFrom(context)
        p = self._num_inertial
        seeded = InitializeAutoDiff(self._theta0[:p]).reshape(-1)
        for k, (body, members) in enumerate(self._groups):
            t = seeded[10 * k:10 * k + 10]
            m = t[0]
            com = np.array([t[1] / m, t[2] / m, t[3] / m])
            G = UnitInertia_[AutoDiffXd](t[4] / m, t[5] / m, t[6] / m,
                                         t[7] / m, t[8] / m, t[9] / m)
            # The group's composite goes on its first body; the others
            # keep their (constant) inertia, which has no derivative.
            self._ad_plant.get_body(body.index()).SetSpatialInertiaInBodyFrame(
                self._ad_context,
                SpatialInertia_[AutoDiffXd](m, com, G, True))
        self._ad_forces = MultibodyForces_[AutoDiffXd](self._ad_plant)
        self._no_derivatives = np.zeros((self._n, 0))

    def __deepcopy__(self, memo):
        copy = object.__new__(InertialParameterRegressor)
        copy.__dict__.update(self.__dict__)
        copy._ad_context = self._ad_context.Clone()
        return copy

    # ---- accessors ----------------------------------------------------------
    @property
    def plant(self) -> MultibodyPlant:
        return self._plant

    @property
    def num_joints(self) -> int:
        return self._n

    @property
    def num_parameters(self) -> int:
        return self._theta0.size

    @property
    def parameter_names(self) -> tuple:
        """Names of θ's entries (``link1.m``, ``link1.m*cx``, ``F_v[0]``)."""
        return self._names

    @property
    def body_names(self) -> tuple:
        """The parameterized bodies, in θ's order."""
        return tuple(body.name() for body, _ in self._groups)

    @property
    def theta0(self) -> np.ndarray:
        """θ₀, the plant's own parameters (a copy)."""
        return self._theta0.copy()

    @property
    def known_reflected_inertia(self) -> np.ndarray:
        """I_r of the known term (zeros if I_r is adapted)."""
        return (np.zeros(self._n) if self._adapt_I_r
                else self._I_r.copy())

    def parameters_of(self, plant: MultibodyPlant, context) -> np.ndarray:
        """θ of another plant (e.g. the true robot) in this regressor's
        order: each parameterized body matched by name, with every body
        welded to it in ``plant`` (a payload) in its composite; I_r and F_v
        from that plant's actuators and joint damping (T_u's friction is not
        part of a plant)."""
        who = "InertialParameterRegressor.parameters_of"
        _check_plant(plant, who)
        if plant.num_velocities() != self._n:
            raise ValueError(f"{who}: the plant has {plant.num_velocities()}"
                             f" velocities, the regressor {self._n}")
        by_name = {}
        for i in range(plant.num_bodies()):
            body = plant.get_body(BodyIndex(i))
            by_name.setdefault(body.name(), []).append(body)
        theta = []
        names = set(self.body_names)
        for name in self.body_names:
            matches = by_name.get(name, [])
            if len(matches) != 1:
                raise ValueError(f"{who}: the plant has {len(matches)} bodies"
                                 f" named '{name}'; need exactly one")
            body = matches[0]
            members = [b for b in plant.GetBodiesWeldedTo(body)
                       if b.name() not in names or b.index() == body.index()]
            theta.append(composite_parameters(plant, context, body, members))
        if self._adapt_I_r:
            theta.append(reflected_inertia(plant, context))
        if self._viscous:
            theta.append(joint_viscous_damping(plant, context))
        return np.concatenate(theta)

    # ---- the regressor ------------------------------------------------------
    def _vector(self, name, value) -> np.ndarray:
        array = np.asarray(value, dtype=float)
        if array.shape != (self._n,):
            raise ValueError(
                f"InertialParameterRegressor: {name} must have {self._n} "
                f"values (one per joint); got shape {array.shape}")
        return array

    def calc(self, q, v, a, b) -> np.ndarray:
        """Y(q, v, a, b), n x num_parameters, with Y θ + I_r ⊙ a =
        M(q) a + C(q, v) b + G(q) (+ F_v ⊙ b)."""
        q, v, a, b = (self._vector(name, value) for name, value in
                      (("q", q), ("v", v), ("a", a), ("b", b)))
        ad, context, z = self._ad_plant, self._ad_context, self._no_derivatives
        ad.SetPositions(context, InitializeAutoDiff(q, z).reshape(-1))
        ad.SetVelocities(context, InitializeAutoDiff(v + b, z).reshape(-1))
        plus = ad.CalcInverseDynamics(
            context, InitializeAutoDiff(2.0 * a, z).reshape(-1),
            self._ad_forces)
        ad.SetVelocities(context, InitializeAutoDiff(v - b, z).reshape(-1))
        minus = ad.CalcInverseDynamics(
            context, InitializeAutoDiff(-2.0 * a, z).reshape(-1),
            self._ad_forces)
        tau = 0.25 * (plus - minus) - ad.CalcGravityGeneralizedForces(context)
        Y = np.zeros((self._n, self._theta0.size))
        gradient = ExtractGradient(tau)
        if gradient.shape[1]:  # (no derivatives at all would mean Y = 0)
            Y[:, :self._num_inertial] = gradient
        column = self._num_inertial
        if self._adapt_I_r:
            Y[:, column:column + self._n] = np.diag(a)
            column += self._n
        if self._viscous:
            Y[:, column:column + self._n] = np.diag(b)
        return Y

    __call__ = calc

    def model_torque(self, q, v, a, b, theta) -> np.ndarray:
        """Y(q, v, a, b) θ + I_r ⊙ a (I_r the known term)."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape != self._theta0.shape:
            raise ValueError(
                f"InertialParameterRegressor.model_torque: θ must have "
                f"{self._theta0.size} values; got shape {theta.shape}")
        return (self.calc(q, v, a, b) @ theta
                + self.known_reflected_inertia * self._vector("a", a))


def parameter_scales(regressor: InertialParameterRegressor) -> np.ndarray:
    """A natural size of each parameter, from θ₀: per body, with m₀ its mass
    and ℓ = sqrt(tr I₀ / (2 m₀)) its radius of gyration about the origin,
    m₀ for the mass, m₀ ℓ for the first moments and m₀ ℓ² for the inertia
    entries (so zero entries, e.g. products of inertia, get a size too);
    |I_r| and |F_v| (at least 1e-3 of the largest) for the drive terms. Used
    to scale Γ and the projection box (docs/slotine_li.md)."""
    theta0 = regressor.theta0
    scales = np.empty_like(theta0)
    bodies = len(regressor.body_names)
    for k in range(bodies):
        t = theta0[10 * k:10 * k + 10]
        m0 = max(abs(t[0]), 1e-6)
        ell = np.sqrt(max(t[4] + t[5] + t[6], 1e-12) / (2.0 * m0))
        scales[10 * k] = m0
        scales[10 * k + 1:10 * k + 4] = m0 * ell
        scales[10 * k + 4:10 * k + 10] = m0 * ell**2
    rest = theta0[10 * bodies:]
    if rest.size:
        floor = max(1e-3 * np.max(np.abs(rest)), 1e-6)
        scales[10 * bodies:] = np.maximum(np.abs(rest), floor)
    return scales
