"""The continuous law of :class:`~rsdac_drake.control.robust_term.RobustTerm`:
its ports and its one Python callback per evaluation.

[â, b̂] lives in a C++ ``LinearSystem`` next to the RobustTerm,
dĝ/dt = -Γω ĝ + Γ (R ‖e_s‖) for ĝ = [â, b̂] (eqs. 7, 8 exactly), fed by
its ``torque_and_drive`` output and read back at the end of its
``signals`` input. So one evaluation of the controller runs one Python
callback (the torque and the drive together) and no Python derivative
callback (which costs 2 to 4 µs more per evaluation on pydrake 1.51,
about as much as the whole law's numpy work). That callback reads one
input port with the table, two online (``guard``, then ``signals``), and
computes in Python floats (:meth:`ContinuousRobustTerm._continuous_law`;
docs/notes/2026-12-18-performance-history.md, "The controller alone and
the continuous loop", measures why).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, ValueProducer

from .law import exceeds_limits, robust_gain

_hypot, _isfinite, _array = math.hypot, math.isfinite, np.array

TORQUE_AND_DRIVE = "torque_and_drive"
"""Name of the continuous law's main output: [T (n), R ‖e_s‖ (m)]."""

GUARD = "guard"
"""Name of the continuous law's optional input port with every value the
Diagram hands to a C++ block that aborts the process on a non-finite value
(the nominal plant's state in Drake's ``InverseDynamics``, which a
``DRAKE_DEMAND`` checks). Read and checked before ``signals``; exact (a
finite sum of the controller's inputs would not exclude an overflow in
the error signals)."""

DIAGNOSTICS = ("sliding_variable", "nominal_torque", "robust_torque",
               "bound_estimates")


class ContinuousRobustTerm:
    """The continuous law's part of
    :class:`~rsdac_drake.control.robust_term.RobustTerm` (a mixin: it
    uses the attributes and the checks RobustTerm sets up): the ports
    ``guard``, ``torque_and_drive`` and the four diagnostics, and the
    callback that computes T = T^n + T^r and the drive R ‖e_s‖ of (7), (8)
    at one context."""

    def _declare_continuous_law(self, n: int, m: int, guard_size: int):
        """The continuous law's ports: ``guard`` (when ``guard_size``),
        ``torque_and_drive`` (the hot path) and the four diagnostics, from
        one cache entry."""
        # [T^n, e_s, (e, ė), ĝ] in ``signals``.
        self._layout = (slice(0, n), slice(n, 2 * n),
                        slice(2 * n, 4 * n), slice(4 * n, 4 * n + m))
        self._guard = None
        if guard_size:
            self._guard = self.DeclareVectorInputPort(
                GUARD, BasicVector(guard_size))
            self._guard_ones = np.ones(guard_size)
        tickets = {self.all_input_ports_ticket(), self.time_ticket()}
        if self._anti_windup:
            tickets.add(self.all_parameters_ticket())
        self.DeclareVectorOutputPort(
            TORQUE_AND_DRIVE, BasicVector(n + m),
            self._calc_torque_and_drive,
            prerequisites_of_calc=tickets)
        # The diagnostics, computed only when one is evaluated (by a
        # logger, at its period), once per context for all four.
        solution = self.DeclareCacheEntry(
            description="T, T^n, T^r, e_s, φ̂ for the diagnostics",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(()),
                calc=lambda context, value: value.set_value(
                    self._continuous_diagnostics(context))),
            prerequisites_of_calc=tickets)
        fields = {"sliding_variable": 3, "nominal_torque": 1,
                  "robust_torque": 2, "bound_estimates": 4}

        def declare(name, size):
            field = fields[name]

            def calc(context, output):
                output.SetFromVector(solution.Eval(context)[field])
            self.DeclareVectorOutputPort(
                name, BasicVector(size), calc,
                prerequisites_of_calc={solution.ticket()})

        for name in DIAGNOSTICS:
            declare(name, 2 if name == "bound_estimates" else n)

    def _continuous_law(self, context) -> tuple:
        """The continuous law at ``context``: (y, gain, values, φ̂_r, φ̂_u)
        with y = [T, R ‖e_s‖] (a list of n + m floats), T = T^n - gain e_s
        (T^r = -gain e_s, the two terms of eq. 9 at once) and values =
        ``signals`` as a list [T^n, e_s, e, ė, ĝ]. Raises RuntimeError,
        naming the culprit, unless ``guard``, every input, ĝ, T and the
        drive are finite.

        It runs once per evaluation of the controller (one Python
        callback), so it does the least work it can: at most two port
        evaluations (``guard`` only online, where Drake's inverse dynamics
        would abort on a non-finite state), one ``tolist`` and Python
        floats for everything else (numpy's per-call cost is larger than
        the arithmetic on 7 joints), one sum to check all of y.
        """
        if self._needs_time:
            t = context.get_time()
            if self._time_span is not None:
                self._check_time(t)
        if self._guard is not None:
            guard = self._guard.Eval(context)
            if not _isfinite(guard.dot(self._guard_ones)):
                self._fail_guard(context, guard)
        values = self._signals.Eval(context).tolist()
        rows = self._layout
        T_n, e_s, x_e, g = (values[rows[0]], values[rows[1]],
                            values[rows[2]], values[rows[3]])
        e_s_norm = _hypot(*e_s)
        x = _hypot(*x_e)  # ‖x_e‖
        # The drive R ‖e_s‖ of (7), (8): ‖e_s‖ ‖x_e‖^k, k = 0, 1, 2 for
        # R_r and k = 0 .. p for R_u; φ̂_r = R_r â and φ̂_u = R_u b̂
        # (Horner's rule in ‖x_e‖).
        e_x = e_s_norm * x
        drive = [e_s_norm, e_x, e_x * x]
        phi_r = g[0] + x * (g[1] + x * g[2])
        phi_u = 0.0
        for b in g[:2:-1]:
            phi_u = phi_u * x + b
        if self._p <= 2:
            drive += drive[:self._p + 1]
        else:
            drive += drive
            for _ in range(self._p - 2):
                drive.append(drive[-1] * x)
        gain = 0.0
        if self._use_robust_term:
            xi = (self._xi_alpha if self._xi_beta == 0.0
                  else self._xi_alpha * math.exp(-self._xi_beta * t))
            gain = robust_gain(phi_r, phi_u, e_s_norm, xi)
            y = [a - gain * b for a, b in zip(T_n, e_s)]
        else:
            y = T_n
        if self._anti_windup and exceeds_limits(
                y, context.get_numeric_parameter(0).value()):
            drive = [0.0] * len(drive)  # conditional integration
        y += drive
        # T carries T^n (all inputs) and e_s; the drive carries ‖x_e‖; φ̂
        # carries ĝ: a non-finite value anywhere makes this sum non-finite.
        if not _isfinite(sum(y) + phi_r + phi_u):
            self._fail(context, np.array(values))
        return y, gain, values, phi_r, phi_u

    def _calc_torque_and_drive(self, context, output):
        # An array, not the list: nanobind (drake 1.58) converts a list to
        # a vector about 3 µs slower than pybind11 (drake 1.51) does.
        output.SetFromVector(_array(self._continuous_law(context)[0]))

    def _continuous_diagnostics(self, context) -> tuple:
        """(T, T^n, T^r, e_s, [φ̂_r, φ̂_u]) of the continuous law."""
        y, gain, values, phi_r, phi_u = self._continuous_law(context)
        n = self._n
        e_s = np.array(values[n:2 * n])
        T_r = -gain * e_s if self._use_robust_term else np.zeros(n)
        return (np.array(y[:n]), np.array(values[:n]), T_r, e_s,
                np.array([phi_r, phi_u]))
