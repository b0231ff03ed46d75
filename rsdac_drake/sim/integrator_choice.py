"""``integration_scheme: auto``: the integrator chosen from the loop's
stiffness (docs/performance.md, "Stiff loops").

An explicit Runge-Kutta scheme is stable only while h |λ| stays inside its
stability region (RK3: h |λ| ≤ 2.51 on the negative real axis), so on a
stiff loop its error control is not what sets the step: the fastest mode
does, at any accuracy. An implicit scheme (Drake's Radau3, with its
finite-difference Jacobian, which works with Python systems) is stable at
any step and pays a Newton solve per step instead. ``auto`` takes, before
the run:

- the closed loop's fastest rate, the spectral radius of the
  finite-difference Jacobian of the true plant's dynamics in the closed
  loop at its initial state (the plant's own modes and whatever controller
  is in the loop: RDAC's PD part k_a / m, IDC's and PD+G's gains, a sliding-mode
  layer, Slotine-Li's), :func:`loop_rate`, scaled to the smallest inertia
  along the trajectory (:func:`inertia_ratio`: a gain over the inertia is
  fastest where the inertia is smallest);
- for the continuous RDAC law, the rate its robust term reaches near
  e_s = 0 once the bounds have adapted, (k_a + Φ̂²/ξ_min) / λ_min(M₀) at
  the bounds' σ-leakage level along the trajectory
  (:func:`~rsdac_drake.analysis.sampling_check.check_stiffness`), since Φ̂ grows
  during the run and the initial Jacobian does not see it,
  :func:`predicted_rate`;

and runs RK3 unless one of them says the loop is stiff
(:data:`LOOP_RATE_LIMIT`, :data:`ROBUST_RATE_LIMIT`), Radau3 where it is,
at the configured accuracy and maximum step. The discontinuous law (ξ = 0)
and ξ → 0 (β > 0), and the sliding-mode baseline without a boundary layer
(ε = 0), stay on RK3: on their switching surface an implicit scheme's Newton
iterations fail step after step, and it runs slower than RK3 (measured in
docs/performance.md); only the sampled law has a bounded cost per
simulated second there. A scheme named by the user is
used as named. :class:`IntegratorChoice` records which scheme ran and why.
Every implicit run (chosen or named) holds its maximum step after a Newton
failure, :class:`NewtonStepLimit`.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
from pydrake.systems.analysis import (ApplySimulatorConfig,
                                      GetIntegrationSchemes, SimulatorConfig)

from ..baselines.classical import SlidingModeController
from ..control.controller import RobustAdaptiveController
from ..analysis.sampling_check import check_stiffness

AUTO = "auto"
"""The ``integration_scheme`` that lets :func:`apply_simulator_config`
choose."""

EXPLICIT = "runge_kutta3"
"""What ``auto`` runs where the loop is not stiff (today's default)."""

IMPLICIT = "radau3"
"""What ``auto`` runs where the loop is stiff. The first-order schemes take
fewer derivative evaluations per simulated second on the stiff arm of
docs/performance.md, but their RMS error is off the accurate one by 1.0 %
(implicit Euler) and 1.5 % (Radau1) at accuracy 1e-4, 0.4 % at 1e-5, where
Radau3's is within 0.002 %."""

RK3_STABILITY = 2.51
"""h |λ| at the edge of RK3's stability region on the negative real axis."""

LOOP_RATE_LIMIT = 5.0e3
"""(1/s) The closed loop's fastest rate at its initial state above which
``auto`` runs :data:`IMPLICIT`: RK3 would need more than 2,000 steps per
simulated second for stability alone, wherever the run goes (the rate of
a PD gain acts everywhere). The same number as
:data:`~rsdac_drake.analysis.sampling_check.PD_RATE_LIMIT`."""

ROBUST_RATE_LIMIT = 1.0e5
"""(1/s) The continuous RDAC law's predicted stiffness (k_a + Φ̂²/ξ_min) /
λ_min(M₀) above which ``auto`` runs :data:`IMPLICIT`. The robust term's
rate acts only inside the boundary layer, so RK3's step count grows with
it more slowly than the rate itself (measured: a fortieth to a ninetieth
of it in steps per second), and this limit is :data:`LOOP_RATE_LIMIT`'s
2,000 RK3 steps per simulated second by that measure. Measured over the
first second of RDAC: the shipped set-ups under it (1.4e4 to 3.2e4 1/s on
the two-link arm, 4e3 on the iiwa) ran faster on RK3 but one
(``two_link_csv_table``, 2.8e4), every loop above it (``two_link_fast``
4.5e5, a light-wrist arm 2.2e5, the stiff arm 2.7e6) faster on Radau3
(docs/simulation.md, "integration_scheme: auto")."""


IMPLICIT_SCHEMES = ("implicit_euler", "radau1", "radau3",
                    "velocity_implicit_euler")
"""Drake's schemes that solve each step with Newton iterations (their
maximum step is held by :class:`NewtonStepLimit`)."""

NEWTON_STEP_GROWTH = 1.05
"""Per step, how fast :class:`NewtonStepLimit` lets the maximum step grow
back after a Newton failure. Measured on the stiff arm of
docs/performance.md ("Stiff loops"), 1 s of RDAC at 1e-4: 6,314, 6,204,
6,628, 7,580 and 10,807 derivative evaluations for growths of 1, 1.02,
1.05, 1.1 and 1.5 per step, against 20,465 without the limit."""


CHOICE_POINTS = 25
"""Points along the trajectory :func:`predicted_rate` and
:func:`inertia_ratio` look at (a few milliseconds before the run)."""


def integration_schemes() -> list[str]:
    """The valid ``integration_scheme`` names: ``auto`` and Drake's."""
    return [AUTO] + list(GetIntegrationSchemes())


def check_simulator_config(config: SimulatorConfig, where: str) -> None:
    """ValueError naming ``where`` (e.g. ``'simulator.integration_scheme'``)
    for a scheme Drake does not know, or an accuracy or maximum step that
    is not finite and > 0, before Drake sees them."""
    schemes = integration_schemes()
    if config.integration_scheme not in schemes:
        raise ValueError(
            f"'{where}.integration_scheme' must be one of "
            f"{', '.join(schemes)}; got {config.integration_scheme!r}")
    for key in ("accuracy", "max_step_size"):
        value = getattr(config, key)
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"'{where}.{key}' must be finite and > 0; got "
                             f"{value!r}")


def with_scheme(config: SimulatorConfig, scheme: str) -> SimulatorConfig:
    """A copy of ``config`` that names ``scheme``."""
    resolved = copy.copy(config)
    resolved.integration_scheme = scheme
    return resolved


def is_auto(config: SimulatorConfig | None) -> bool:
    """True if ``config`` asks for the automatic choice."""
    return config is not None and config.integration_scheme == AUTO


@dataclasses.dataclass
class IntegratorChoice:
    """Which integration scheme a run used and why.

    ``requested`` is the configured ``integration_scheme`` (``auto`` or a
    name), ``scheme`` the one that ran; ``loop_rate`` and ``predicted_rate``
    (1/s, NaN where not computed) the numbers ``auto`` read;
    ``statistics`` the integrator's work counts of the run (with events,
    of its last segment: each segment's initialization resets them)."""

    scheme: str
    requested: str
    reason: str
    accuracy: float
    max_step_size: float
    loop_rate: float = math.nan
    predicted_rate: float = math.nan
    statistics: dict = dataclasses.field(default_factory=dict)

    def record_statistics(self, integrator) -> None:
        """Keeps the integrator's work counts after the run (for an
        implicit scheme: Jacobian evaluations and the derivative
        evaluations they took, Newton iterations, matrix factorizations;
        docs/performance.md "Stiff loops")."""
        summary = getattr(integrator, "GetStatisticsSummary", None)
        if summary is None:
            return
        self.statistics = {
            name.removeprefix("integrator_"): value
            for name, value in summary()
            if name.startswith("integrator_num_") and "error_estimator"
            not in name and "integrator_integrator" not in name}

    def as_dict(self) -> dict:
        """The choice as plain values (metrics.json's ``integrator``)."""
        return {key: (None if isinstance(value, float)
                      and not math.isfinite(value) else value)
                for key, value in dataclasses.asdict(self).items()}

    def summary(self) -> str:
        """One line: the scheme and why."""
        return f"{self.scheme} ({self.reason})"


class NewtonStepLimit:
    """A per-step monitor's work for an implicit scheme: after a step whose
    Newton iterations failed (Drake then retries with a fresh Jacobian and
    shrinks the step until they converge), the integrator's maximum step is
    held at the step that converged, then let grow by
    :data:`NEWTON_STEP_GROWTH` per step back to the configured maximum.

    Drake's error control alone grows the step straight back to where the
    iterations failed, so on a loop whose right-hand side bends sharply (the
    robust term's boundary layer) nearly every step fails once: on the stiff
    arm of docs/performance.md 251 failures in 264 steps, each a fresh
    Jacobian and a halved step, three quarters of the run's derivative
    evaluations. The integrator's own options that would change its Newton
    iterations (``ImplicitIntegrator``'s Jacobian scheme, reuse, full
    Newton) are not bound in pydrake; the maximum step is
    (``IntegratorBase.set_maximum_step_size``). Nothing changes on a run
    without failures."""

    def __init__(self, integrator, start_time: float,
                 growth: float = NEWTON_STEP_GROWTH):
        self._integrator = integrator
        self._growth = growth
        self._maximum = integrator.get_maximum_step_size()
        self._cap = self._maximum
        self._failures = integrator.get_num_substep_failures()
        self._t = start_time
        self.holds = 0
        """How many failed steps held the maximum step."""

    def __call__(self, root_context) -> None:
        t = root_context.get_time()
        step, self._t = t - self._t, t
        failures = self._integrator.get_num_substep_failures()
        # The counts restart with each segment of a run with events.
        failed, self._failures = failures > self._failures, failures
        if failed and step > 0.0:
            self._cap = step
            self.holds += 1
        elif self._cap < self._maximum:
            self._cap = min(self._maximum, self._cap * self._growth)
        else:
            return
        self._integrator.set_maximum_step_size(self._cap)


def with_step_limit(simulator, scheme: str, every_step=None):
    """A per-step monitor's work: ``every_step(root_context)`` (or nothing,
    None) with, if ``scheme`` is implicit, the :class:`NewtonStepLimit` of
    ``simulator``'s integrator (configured, before the run); None if there
    is nothing to do per step."""
    if scheme not in IMPLICIT_SCHEMES:
        return every_step
    limit = NewtonStepLimit(simulator.get_integrator(),
                            simulator.get_context().get_time())
    if every_step is None:
        return limit

    def both(root_context):
        limit(root_context)
        every_step(root_context)
    return both


def loop_rate(diagram, context, plant=None) -> float:
    """The spectral radius (1/s) of the forward-difference Jacobian of
    ``diagram``'s continuous dynamics at ``context`` (not changed): the
    closed loop's fastest mode there. With ``plant`` (a MultibodyPlant in
    the diagram), of the plant's own block ∂(q̇, v̇)/∂(q, v) with the rest
    of the loop responding (the controller's torque, T_u): the modes of a
    gain over the inertia, at 2 n + 1 evaluations whatever the
    controller's state (Slotine-Li adapts 10 parameters per body). 0
    without continuous state."""
    scratch = context.Clone()
    if plant is None:
        system, sub = diagram, scratch

        def get():
            return sub.get_continuous_state_vector().CopyToVector()

        def put(x):
            sub.SetContinuousState(x)
    else:
        system, sub = plant, plant.GetMyMutableContextFromRoot(scratch)
        if plant.num_continuous_states() == 0:
            return 0.0

        def get():
            return plant.GetPositionsAndVelocities(sub).copy()

        def put(x):
            plant.SetPositionsAndVelocities(sub, x)
    x0 = get()
    if x0.size == 0:
        return 0.0
    f0 = system.EvalTimeDerivatives(sub).CopyToVector()
    jacobian = np.empty((x0.size, x0.size))
    for i in range(x0.size):
        x = x0.copy()
        dx = 1e-7 * max(1.0, abs(x0[i]))
        x[i] += dx
        put(x)
        jacobian[:, i] = (system.EvalTimeDerivatives(sub).CopyToVector()
                          - f0) / dx
    if not np.all(np.isfinite(jacobian)):
        return math.inf
    return float(np.max(np.abs(np.linalg.eigvals(jacobian))))


def inertia_ratio(plant, plant_context, trajectory, duration: float,
                  num_points: int = CHOICE_POINTS) -> float:
    """λ_min(M(q(0))) / min_t λ_min(M(q_d(t))) of ``plant`` (at
    ``plant_context``'s parameters; its positions are restored) over
    [0, ``duration``]: how much faster than at the start a gain over the
    inertia (a PD part, a baseline's gains) gets along the trajectory,
    ≥ 1."""
    q0 = plant.GetPositions(plant_context).copy()

    def smallest(q):
        plant.SetPositions(plant_context, q)
        return float(np.linalg.eigvalsh(
            plant.CalcMassMatrix(plant_context))[0])

    try:
        start = smallest(q0)
        along = min(smallest(np.asarray(trajectory.eval(float(t))[0],
                                        float))
                    for t in np.linspace(0.0, duration, num_points))
    finally:
        plant.SetPositions(plant_context, q0)
    return max(1.0, start / along) if along > 0.0 else math.inf


def predicted_rate(controller, trajectory, duration: float, plant=None,
                   plant_context=None, uncertainty=None) -> float:
    """The continuous RDAC law's stiffness at the bounds its run can reach
    (:func:`~rsdac_drake.analysis.sampling_check.check_stiffness`, with the true
    ``plant`` at ``plant_context`` and the T_u block ``uncertainty`` where
    given, as the scenario's design check; the context's state is
    restored); inf for ξ_min = 0, the discontinuous law, and for β > 0,
    ξ → 0, its limit, and for the sliding-mode baseline without a boundary
    layer (ε = 0), discontinuous too; NaN for any other controller, whose
    rates :func:`loop_rate` sees."""
    if (isinstance(controller, SlidingModeController)
            and controller.boundary_layer == 0.0):
        return math.inf
    if not (isinstance(controller, RobustAdaptiveController)
            and controller.sample_period is None
            and controller.use_robust_term):
        return math.nan
    if controller.params.xi_beta > 0.0:
        return math.inf  # ξ → 0: the discontinuous law in the limit
    if plant is None:
        return float(check_stiffness(controller.nominal_plant,
                                     controller.params, trajectory,
                                     duration=duration,
                                     num_points=CHOICE_POINTS).stiffness)
    x = plant.GetPositionsAndVelocities(plant_context).copy()
    try:
        return float(check_stiffness(
            controller.nominal_plant, controller.params, trajectory,
            duration=duration, num_points=CHOICE_POINTS, true_plant=plant,
            true_context=plant_context,
            uncertainty=(uncertainty if hasattr(uncertainty, "T_u")
                         else None)).stiffness)
    finally:
        plant.SetPositionsAndVelocities(plant_context, x)


def design_note(stiffness: float, pd_part: bool = False) -> str:
    """What ``auto`` does about a stiffness the design check warns of
    (:func:`~rsdac_drake.analysis.sampling_check.check_stiffness`'s ``stiffness``;
    ``pd_part``: the warning is the PD part's), for the warning's text."""
    if math.isinf(stiffness):
        return (f"integration_scheme auto keeps {EXPLICIT}: implicit "
                "schemes are slower on the discontinuous law and as ξ → 0")
    if stiffness > ROBUST_RATE_LIMIT:
        return (f"integration_scheme auto integrates this loop with "
                f"{IMPLICIT} (implicit), which is not held to tiny steps")
    if pd_part:
        return (f"integration_scheme auto runs {IMPLICIT} (implicit) where "
                f"the closed loop's own fastest rate exceeds "
                f"{LOOP_RATE_LIMIT:.3g} 1/s; the run's output names the "
                "scheme it used")
    return (f"integration_scheme auto keeps {EXPLICIT} (the stiffness is "
            f"under its implicit limit {ROBUST_RATE_LIMIT:.3g} 1/s, where "
            f"RK3 is measured faster); simulator: {{integration_scheme: "
            f"{IMPLICIT}}} forces the implicit scheme")


def choose(config: SimulatorConfig, rate: float,
           robust: float = math.nan) -> IntegratorChoice:
    """The scheme ``auto`` picks for a loop whose fastest rate at its start
    is ``rate`` and whose continuous RDAC law is predicted to reach
    ``robust`` (NaN: no such law). ``config`` gives the accuracy and the
    maximum step."""
    common = dict(requested=config.integration_scheme,
                  accuracy=config.accuracy,
                  max_step_size=config.max_step_size, loop_rate=rate,
                  predicted_rate=robust)
    if rate == 0.0 and math.isnan(robust):
        return IntegratorChoice(EXPLICIT, reason="auto: no continuous "
                                "state to integrate stiffly", **common)
    if math.isinf(robust):
        return IntegratorChoice(EXPLICIT, reason=(
            "auto: ξ = 0 or ξ → 0 (β > 0), or a sliding-mode law with "
            "ε = 0: a discontinuous law or its limit, where an implicit "
            "scheme's Newton iterations fail on the switching surface "
            "(slower than RK3, measured); run it sampled for a bounded cost "
            "per simulated second"), **common)
    if rate > LOOP_RATE_LIMIT:
        return IntegratorChoice(IMPLICIT, reason=(
            f"auto: stiff, the loop's fastest rate {rate:.3g} 1/s exceeds "
            f"{LOOP_RATE_LIMIT:.3g}; RK3 would need steps under "
            f"{RK3_STABILITY / rate * 1e3:.2g} ms"), **common)
    if robust > ROBUST_RATE_LIMIT:
        return IntegratorChoice(IMPLICIT, reason=(
            f"auto: stiff, the robust term's predicted rate {robust:.3g} "
            f"1/s exceeds {ROBUST_RATE_LIMIT:.3g}"), **common)
    what = f"the loop's fastest rate {rate:.3g} 1/s" + (
        "" if math.isnan(robust) else
        f", the robust term's predicted {robust:.3g} 1/s")
    return IntegratorChoice(EXPLICIT, reason=f"auto: not stiff ({what})",
                            **common)


def apply_simulator_config(config: SimulatorConfig, simulator, *,
                           robust: float = math.nan, scale: float = 1.0,
                           plant=None) -> IntegratorChoice:
    """Drake's ``ApplySimulatorConfig`` with ``auto`` resolved: for a named
    scheme, exactly that; for ``auto``, :func:`choose` from
    :func:`loop_rate` at the simulator's context as it is now (set the
    initial state first; of ``plant``'s block where given) times ``scale`` (:func:`inertia_ratio`) and the
    predicted ``robust`` rate (:func:`predicted_rate`). Returns the
    choice."""
    check_simulator_config(config, "simulator")
    if not is_auto(config):
        ApplySimulatorConfig(config, simulator)
        return IntegratorChoice(
            config.integration_scheme, requested=config.integration_scheme,
            reason="named in the simulator configuration",
            accuracy=config.accuracy, max_step_size=config.max_step_size)
    try:
        rate = scale * loop_rate(simulator.get_system(),
                                 simulator.get_context(), plant)
    except RuntimeError as error:
        # A system refused the initial state (a NaN, ...): the run itself
        # reports it, on the scheme of old.
        choice = IntegratorChoice(
            EXPLICIT, requested=AUTO, accuracy=config.accuracy,
            max_step_size=config.max_step_size, predicted_rate=robust,
            reason=f"auto: the loop's derivatives at the start raised "
            f"({str(error).splitlines()[0][:80]}...), so no stiffness to "
            "read")
    else:
        choice = choose(config, rate, robust)
    ApplySimulatorConfig(with_scheme(config, choice.scheme), simulator)
    return choice
