"""The paper's design parameters, :class:`RdacParams`, and their validation.

Every field is one symbol of the paper (see ``docs/theory.md``):

=================  =========  ==================================================
field              symbol     meaning
=================  =========  ==================================================
``mu``             μ          slope of the sliding surface, A = μ I (eq. before
                              Lemma 1): e_s = ė + μ e
``k_a``            k_a        PD gain on e_s in T^n (eq. 2)
``lambda_r``       λ_r        adaptation gain, Γ_r = λ_r I (eq. 7)
``lambda_u``       λ_u        adaptation gain, Γ_u = λ_u I (eq. 8)
``omega_r``        ω_r        σ-leakage of the â law (eq. 7)
``omega_u``        ω_u        σ-leakage of the b̂ law (eq. 8)
``p``              p          degree of the T_u bound polynomial (Assumption 6)
``xi_alpha``       α          amplitude of ξ(t) = α exp(-β t) (eq. 9)
``xi_beta``        β          decay rate of ξ(t)
``a_hat0``         â(0)       initial bound gains of ΔR_r (3 values)
``b_hat0``         b̂(0)       initial bound gains of T_u (p + 1 values)
``anti_windup``    (none)     not in the paper: conditional integration of
                              (7), (8) while |T_i| exceeds the limit in force
                              (docs/theory.md); None: on where the controller
                              is given effort limits
=================  =========  ==================================================

``mu`` and ``k_a`` may be given per joint (a sequence of n values) and
``lambda_r`` / ``lambda_u`` per component (3 and p + 1 values: a diagonal
Γ); a scalar always works. The length of a per-joint value is checked against
the robot when a controller is built (:meth:`RdacParams.per_joint`).
"""

from __future__ import annotations

import dataclasses
import numbers
from typing import Sequence, Union

import numpy as np

Gain = Union[float, Sequence[float]]

_MEANING = {
    "mu": "μ, the slope of the sliding surface e_s = ė + μ e",
    "k_a": "k_a, the gain on e_s in T^n",
    "lambda_r": "λ_r, the adaptation gain of â (Γ_r = λ_r I)",
    "lambda_u": "λ_u, the adaptation gain of b̂ (Γ_u = λ_u I)",
    "omega_r": "ω_r, the σ-leakage of the â law",
    "omega_u": "ω_u, the σ-leakage of the b̂ law",
    "xi_alpha": "α, the amplitude of ξ(t) = α exp(-β t)",
    "xi_beta": "β, the decay rate of ξ(t) = α exp(-β t)",
}


def _fail(name: str, value, rule: str) -> None:
    meaning = _MEANING.get(name)
    suffix = f" ({meaning})" if meaning else ""
    raise ValueError(f"RdacParams.{name}{suffix} {rule}; got {value!r}")


def _as_float_array(name: str, value) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        _fail(name, value, "must be a real number or a sequence of real numbers")
    if array.ndim > 1:
        _fail(name, value, "must be a scalar or a flat sequence")
    return array


def _check_positive(name: str, value, *, allow_vector: bool) -> np.ndarray:
    array = _as_float_array(name, value)
    if array.ndim == 1 and not allow_vector:
        _fail(name, value, "must be a scalar")
    if array.size == 0:
        _fail(name, value, "must not be empty")
    if not np.all(np.isfinite(array)) or not np.all(array > 0.0):
        _fail(name, value, "must be finite and > 0")
    return array


@dataclasses.dataclass
class RdacParams:
    """Design parameters of the robust decentralized adaptive controller.

    The defaults are a boundary-layer law (α > 0, β = 0) that tracks the
    shipped two-link arm well and simulates quickly; see ``docs/theory.md``
    for how each parameter enters the law. Construction validates every field
    and raises ``ValueError`` naming the field, the value and the rule.
    """

    mu: Gain = 10.0
    k_a: Gain = 20.0
    lambda_r: Gain = 100.0
    lambda_u: Gain = 100.0
    omega_r: float = 0.005
    omega_u: float = 0.005
    p: int = 2
    xi_alpha: float = 0.1
    xi_beta: float = 0.0
    a_hat0: Sequence[float] = (0.0, 0.0, 0.0)
    b_hat0: Sequence[float] | None = None
    anti_windup: bool | None = None

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raises ValueError on the first field that breaks its rule."""
        for name in ("mu", "k_a"):
            _check_positive(name, getattr(self, name), allow_vector=True)
        for name in ("omega_r", "omega_u"):
            _check_positive(name, getattr(self, name), allow_vector=False)
        p = self.p
        if (isinstance(p, bool) or not isinstance(p, numbers.Integral)
                or p < 0):
            _fail("p", p, "(the degree of the T_u bound R_u b) must be an "
                  "integer >= 0")
        for name, size in (("lambda_r", 3), ("lambda_u", p + 1)):
            array = _check_positive(name, getattr(self, name),
                                    allow_vector=True)
            if array.ndim == 1 and array.size != size:
                _fail(name, getattr(self, name),
                      f"must be a scalar or have {size} values (one per "
                      "bound gain)")
        for name in ("xi_alpha", "xi_beta"):
            value = getattr(self, name)
            array = _as_float_array(name, value)
            if array.ndim != 0:
                _fail(name, value, "must be a scalar")
            if not np.isfinite(array) or array < 0.0:
                _fail(name, value, "must be finite and >= 0")
        if self.anti_windup is not None and not isinstance(
                self.anti_windup, (bool, np.bool_)):
            _fail("anti_windup", self.anti_windup, "(conditional "
                  "integration of the bounds while the torque saturates) "
                  "must be true, false or null (on where the controller "
                  "knows effort limits)")
        for name, size in (("a_hat0", 3), ("b_hat0", p + 1)):
            value = getattr(self, name)
            if value is None and name == "b_hat0":
                continue
            array = _as_float_array(name, value)
            if array.ndim != 1 or array.size != size:
                _fail(name, value, f"must have exactly {size} values")
            if not np.all(np.isfinite(array)) or np.any(array < 0.0):
                _fail(name, value, "must be finite and >= 0 (the adaptive "
                      "laws keep bound gains non-negative only if they "
                      "start so)")

    # ----- derived quantities --------------------------------------------
    @property
    def a_hat_initial(self) -> np.ndarray:
        """â(0) as an array of 3."""
        return np.asarray(self.a_hat0, dtype=float).copy()

    @property
    def b_hat_initial(self) -> np.ndarray:
        """b̂(0) as an array of p + 1 (zeros when ``b_hat0`` is None)."""
        if self.b_hat0 is None:
            return np.zeros(self.p + 1)
        return np.asarray(self.b_hat0, dtype=float).copy()

    def per_joint(self, name: str, n: int) -> np.ndarray:
        """The per-joint gain ``name`` ("mu" or "k_a") broadcast to n values.

        Raises ValueError if a sequence was given whose length is not n.
        """
        value = getattr(self, name)
        array = np.asarray(value, dtype=float)
        if array.ndim == 1 and array.size != n:
            _fail(name, value, f"must be a scalar or have one value per joint "
                  f"({n} for this robot)")
        return np.broadcast_to(array, (n,)).astype(float)

    def gamma_r(self) -> np.ndarray:
        """The diagonal of Γ_r (3 values)."""
        return np.broadcast_to(np.asarray(self.lambda_r, float), (3,)).copy()

    def gamma_u(self) -> np.ndarray:
        """The diagonal of Γ_u (p + 1 values)."""
        return np.broadcast_to(np.asarray(self.lambda_u, float),
                               (self.p + 1,)).copy()

    def xi(self, t: float) -> float:
        """ξ(t) = α exp(-β t)."""
        return float(self.xi_alpha) * float(np.exp(-float(self.xi_beta) * t))

    def anti_windup_on(self, has_limits: bool) -> bool:
        """Whether a controller runs anti-windup: ``anti_windup`` if set,
        else where it is given effort limits (``has_limits``)."""
        if self.anti_windup is None:
            return bool(has_limits)
        return bool(self.anti_windup)

    @property
    def xi_mode(self) -> str:
        """"discontinuous" (α = 0), "boundary_layer" (α > 0, β = 0) or
        "continuous" (α > 0, β > 0)."""
        if self.xi_alpha == 0.0:
            return "discontinuous"
        return "boundary_layer" if self.xi_beta == 0.0 else "continuous"
