"""The sampled law of :class:`~rsdac_drake.control.robust_term.RobustTerm`:
its discrete state, its events, and the law at one sample, with the
sampled remedies (docs/sampled.md).

At t_k = k h it reads its inputs once, holds [T, T^n, T^r, e_s, φ̂_r, φ̂_u]
(discrete group 1) and advances ĝ = [â, b̂] (group 0) by the exact
solution of (7), (8) over one period with R_k ‖e_s,k‖ held; with a
computation delay, group 2 is the applied torque. The remedies: the dead
zone of the adaptation (the default; :func:`~rsdac_drake.control.law.
chatter_dead_zone`) with its safety net, and the sampling-aware boundary
layer (:func:`~rsdac_drake.control.law.sampled_robust_torque`), with M₀ at
the samples from :mod:`rsdac_drake.control.sample_inertia`. The outputs
are the held groups themselves (C++ state output ports): one Python call
per sample, the update event, is all the law costs.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, DiscreteStateIndex

from .dynamics import declare_dynamics_scratch
from .law import (chatter_dead_zone, dead_zone_drive, exceeds_limits,
                  robust_gain, sampled_robust_torque)
from .sample_inertia import SampleInertia

_hypot, _isfinite, _array = math.hypot, math.isfinite, np.array

HELD_SAMPLE = "held_sample"
"""Name of the sampled law's output of its held sample, discrete group 1:
[T, T^n, T^r, e_s (n each), φ̂_r, φ̂_u] (4n + 2)."""

APPLIED_TORQUE = "applied_torque"
"""Name of the sampled law's output of the applied torque with
``computation_delay`` (discrete group 2, n)."""


class SampledRobustTerm:
    """The sampled law's part of
    :class:`~rsdac_drake.control.robust_term.RobustTerm` (a mixin: it
    uses the attributes and the checks RobustTerm sets up): its discrete
    state and events, its state output ports, and the law at one sample."""

    def _declare_sampled_law(self, n: int, sample_period: float,
                             nominal_plant, inertia_grid):
        """The sampled law's state (ĝ, the held sample, the applied
        torque with a delay), its events and its state output ports."""
        if self._reads_inertia and self._inertia_table is None:
            # M₀(q_d,k) online: the nominal plant's own context, one per
            # system context (deep-copied on Clone), used at samples only.
            self._dynamics = declare_dynamics_scratch(
                self, nominal_plant,
                "the nominal plant's context (M₀ at samples)")
        # M₀'s eigen-decomposition on the sample grid t_k = k h, tabulated
        # when the table is known ((k_first, m, V)), else None.
        self._inertia_grid = inertia_grid
        self.DeclareDiscreteState(BasicVector(self.initial_state))
        self.DeclareDiscreteState(BasicVector(np.zeros(4 * n + 2)))
        if self._computation_delay:
            self.DeclareDiscreteState(BasicVector(np.zeros(n)))
        self.DeclarePeriodicDiscreteUpdateEvent(sample_period, 0.0,
                                                self._sample)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize_held)
        # The leakage factors e^{-λωh} of the exact discretization, and
        # (1 - e^{-λωh}) / ω, as Python floats (one sample's update is six
        # multiply-adds: cheaper in floats than in numpy).
        decay = np.exp(-self._gamma * self._omega * sample_period)
        self._decay = decay
        self._decay_list = decay.tolist()
        self._gain_list = ((1.0 - decay) / self._omega).tolist()
        self._omega_list = self._omega.tolist()
        # The held values leave through C++ state output ports (no Python
        # runs when the plant or a logger reads them); the Diagram splits
        # them with a Demultiplexer.
        self.DeclareStateOutputPort(HELD_SAMPLE, DiscreteStateIndex(1))
        self.DeclareStateOutputPort("adaptive_state", DiscreteStateIndex(0))
        if self._computation_delay:
            self.DeclareStateOutputPort(APPLIED_TORQUE, DiscreteStateIndex(2))

    def _law(self, context, discrete_state) -> tuple:
        """The sampled law at ``context``, a sample instant t_k: (held,
        drive, g), lists of floats: held = [T, T^n, T^r, e_s, φ̂_r, φ̂_u]
        (4n + 2: discrete group 1 from this sample on), drive = the R_k
        ‖e_s,k‖ that drives eqs. (7), (8) (m; with the dead zone
        R_k max(0, ‖e_s,k‖ − δ_k), :func:`~rsdac_drake.control.law.
        chatter_dead_zone`; with anti-windup 0 while some |T_k,i| exceeds
        its limit in force, :func:`~rsdac_drake.control.law.
        exceeds_limits`) and g = ĝ_k (m). With the boundary layer, or
        where the dead zone's safety net acts, T^r is
        :func:`~rsdac_drake.control.law.sampled_robust_torque` (eq. 9 with
        ξ raised along the light inertia directions of M₀(q_d,k)). Raises
        RuntimeError, naming the culprit, unless every input, ĝ, T and
        the drive are finite.

        ĝ_k and e_s,k−1 (the held sample's; at the initialization event,
        the held values before it) are read from ``discrete_state``, which
        Drake fills with the context's discrete state before it calls an
        update handler.

        This runs once per sample, so it does the least work it can: one
        evaluation of ``signals`` (and, online, of ``checked`` first), one
        conversion of each to Python floats, the norms (``math.hypot``),
        φ̂, eq. (9)'s gain and the dead zone in floats, one sum to check
        everything (a NaN anywhere upstream reaches T, the drive or φ̂).
        """
        n = self._n
        if self._needs_time:
            t = context.get_time()
            span = self._time_span
            if span is not None and not (span[0] <= t <= span[1]):
                self._check_time(t)
        if self._check_inputs_first:
            checked = self._checked.Eval(context)
            # Not finite for a NaN or inf, and for some |u| > 1.3e154, far
            # below what could overflow the model's inputs (inverse
            # dynamics abort the process on a non-finite state).
            if not _isfinite(checked.dot(checked)):
                self._fail_inputs(checked)
                self._fail_large_inputs(checked)
        signals = self._signals.Eval(context)
        values = signals.tolist()
        g = discrete_state.value(0).tolist()
        T_n, e_s = values[:n], values[n:2 * n]
        e_s_norm = _hypot(*e_s)
        x = _hypot(*values[2 * n:4 * n])  # ‖x_e‖
        # ‖e_s‖ ‖x_e‖^k for k = 0 .. max(2, p): the drive R ‖e_s‖ of (7), (8).
        powers = [e_s_norm]
        for _ in range(self._max_power):
            powers.append(powers[-1] * x)
        drive = powers[:3] + powers[:self._p + 1]
        # φ̂_r = R_r â and φ̂_u = R_u b̂ (Horner's rule in ‖x_e‖).
        phi_r = g[0] + x * (g[1] + x * g[2])
        phi_u = 0.0
        for b in g[:2:-1]:
            phi_u = phi_u * x + b
        if self._use_robust_term:
            xi = self._xi_alpha if self._xi_beta == 0.0 else self.xi(t)
            gain = robust_gain(phi_r, phi_u, e_s_norm, xi)
            T_r = [-gain * b for b in e_s]
            T = [a + r for a, r in zip(T_n, T_r)]  # T^n - gain e_s
        else:
            T_r, T = [0.0] * n, T_n
        # T carries T^n (all inputs) and e_s; the drive carries ‖x_e‖; φ̂
        # carries ĝ: a non-finite value anywhere makes this sum non-finite.
        if not _isfinite(sum(T) + sum(drive) + phi_r + phi_u):
            self._fail(context, signals)
        if self._sampling_remedy and self._use_robust_term:
            if self._dead_zone and e_s_norm > 0.0:
                previous = discrete_state.value(1)[3 * n:4 * n].tolist()
                delta = chatter_dead_zone(
                    e_s, previous, phi_r, phi_u,
                    [d / e_s_norm for d in drive], self._omega_list,
                    self._computation_delay)
                if delta > 0.0:  # else the factor below is exactly 1
                    # R max(0, ‖e_s‖ − δ) = (R ‖e_s‖) max(0, ‖e_s‖ − δ)
                    # / ‖e_s‖.
                    factor = dead_zone_drive(e_s_norm, delta) / e_s_norm
                    drive = [factor * d for d in drive]
            if self._reads_inertia:
                T_r_raised = self._raised_robust_torque(
                    context, e_s_norm, phi_r, phi_u, signals)
                if T_r_raised is not None:
                    T_r = T_r_raised.tolist()
                    T = (signals[:n] + T_r_raised).tolist()
                    if not _isfinite(sum(T)):
                        self._fail(context, signals)
        if self._anti_windup and exceeds_limits(
                T, context.get_numeric_parameter(0).value()):
            # Conditional integration: no drive while T exceeds a limit.
            drive = [0.0] * self._m
        return T + T_n + T_r + e_s + [phi_r, phi_u], drive, g

    def _raised_robust_torque(self, context, e_s_norm, phi_r, phi_u,
                              signals):
        """T^r with ξ raised along the light inertia directions of
        M₀(q_d,k) (:func:`~rsdac_drake.control.law.sampled_robust_torque`,
        an array): all of them with the boundary layer; with the dead
        zone, its safety net, only those where the PD part alone
        overshoots (h k_a > ρ m_i), and None where no direction does."""
        t = context.get_time()
        inertia = self._inertia(context, t)
        threshold = None
        if not self._boundary_layer:
            threshold = self._loop_gain
            if not (self._sample_period * self._k_a_max
                    > threshold * inertia.smallest):
                return None
        n = self._n
        return sampled_robust_torque(
            phi_r, phi_u, signals[n:2 * n], e_s_norm, self.xi(t),
            self._sample_period, self._k_a_max, inertia.known_matrix,
            self._loop_gain, eigen=inertia.eigen,
            pd_gain_threshold=threshold)

    def _inertia(self, context, t: float) -> "SampleInertia":
        """M₀(q_d,k) at the sample instant t, as far as the law asks for it
        (:class:`SampleInertia`): from the grid tabulated with the table
        when t = k h is on it, else from the table at t, else online from
        the nominal plant at q_d (``checked``, already evaluated and
        checked by then)."""
        grid = self._inertia_grid
        if grid is not None:
            h = self._sample_period
            k = round(t / h)
            i = k - grid[0]
            # Drake's periodic event times are exactly k h.
            if 0 <= i < grid[1].shape[0] and k * h == t:
                return SampleInertia(eigen=(grid[1][i], grid[2][i]),
                                     source=(self._inertia_table, t))
        if self._inertia_table is not None:
            return SampleInertia(self._inertia_table(t))
        n = self._n
        q_d = self._checked.Eval(context)[2 * n:3 * n]
        return SampleInertia(self._dynamics.Eval(context).mass_matrix(q_d))

    def _initialize_held(self, context, discrete_state):
        """At initialization, hold T(0) (and apply it, with a delay) so the
        robot never sees a zero torque the loop did not compute."""
        held = self._law(context, discrete_state)[0]
        discrete_state.set_value(1, _array(held))
        if self._computation_delay:
            discrete_state.set_value(2, _array(held[:self._n]))

    def _sample(self, context, discrete_state):
        """One sample: compute T_k, hold it, advance [â, b̂] by one period,
        ĝ_{k+1} = e^{-λωh} ĝ_k + (1 - e^{-λωh}) / ω · R_kᵀ ‖e_s,k‖ (in
        Python floats: m multiply-adds). Each group is written once, from
        an array (which nanobind, drake 1.58, takes 2 µs faster than a
        list)."""
        held, drive, g = self._law(context, discrete_state)
        discrete_state.set_value(0, _array([
            d * a + c * r for d, a, c, r in zip(
                self._decay_list, g, self._gain_list, drive)]))
        if self._computation_delay:
            discrete_state.set_value(
                2, context.get_discrete_state(1).value()[:self._n])
        discrete_state.set_value(1, _array(held))
