"""M₀(q_d,k) at the sampled law's samples, as far as the law asks for it.

The sampled law's remedies (docs/sampled.md) read the nominal inertia at
each sample t_k: the boundary layer its eigen-decomposition, the dead
zone's safety net its λ_min. This module holds what gives it to them:

- :class:`SampleInertia`: one sample's M₀, decomposed only as far as the
  law asks (by :func:`symmetric_eigen`, LAPACK's ``dsyev`` called
  directly);
- :func:`inertia_on_grid`: with a feedforward table, the decomposition at
  every sample instant t_k = k h, once, when the controller is built;
- :func:`table_inertia_floor` and :func:`reads_sample_inertia`: a lower
  bound of λ_min(M₀) over the run, and whether, with it, the law reads M₀
  at all (the dead zone does not where the floor rules its safety net
  out).
"""

from __future__ import annotations

import math

import numpy as np

from .law import safety_net_can_act, sampled_loop_gain


class SampleInertia:
    """M₀(q_d,k) at one sample of the sampled law, computed only as far as
    the law asks for it: ``eigen`` (m, V) = ``np.linalg.eigh(M₀)``,
    ``eigenvalues`` (ascending), ``smallest`` (λ_min) and ``matrix``.
    Built from the matrix, or from a tabulated decomposition with
    ``source`` = (a function t ↦ M₀, t) for the matrix if it is needed."""

    __slots__ = ("_matrix", "_eigen", "_eigenvalues", "_source")

    def __init__(self, matrix=None, eigen=None, source=None):
        self._matrix = matrix
        self._eigen = eigen
        self._eigenvalues = None if eigen is None else eigen[0]
        self._source = source

    @property
    def matrix(self) -> np.ndarray:
        if self._matrix is None:
            function, t = self._source
            self._matrix = function(t)
        return self._matrix

    @property
    def known_matrix(self) -> np.ndarray | None:
        """The matrix if it was given or computed, else None (with
        ``eigen`` tabulated, a law that has the decomposition needs no
        matrix)."""
        return self._matrix

    @property
    def eigen(self) -> tuple:
        """(m, V): M₀ = V diag(m) Vᵀ, m ascending."""
        if self._eigen is None:
            self._eigen = symmetric_eigen(self.matrix)
            self._eigenvalues = self._eigen[0]
        return self._eigen

    @property
    def eigenvalues(self) -> np.ndarray:
        if self._eigenvalues is None:
            self._eigenvalues = symmetric_eigen(self.matrix, False)[0]
        return self._eigenvalues

    @property
    def smallest(self) -> float:
        """λ_min(M₀)."""
        return float(self.eigenvalues[0])


_dsyev = None


def symmetric_eigen(M: np.ndarray, vectors: bool = True) -> tuple:
    """(m, V) of a symmetric matrix, m ascending, as ``np.linalg.eigh``
    (V None without ``vectors``), by LAPACK's ``dsyev`` called directly:
    for the 7 × 7 inertia of one sample that costs about half of numpy's
    wrapper (docs/notes/2026-12-18-performance-history.md,
    "Sampled controller"). Falls back to
    numpy if LAPACK reports a failure."""
    global _dsyev
    if _dsyev is None:  # scipy.linalg takes 0.3 s to import: on first use
        from scipy.linalg.lapack import dsyev as _dsyev
    m, V, info = _dsyev(M, compute_v=int(vectors))
    if info != 0:
        return np.linalg.eigh(M) if vectors else (np.linalg.eigvalsh(M),
                                                  None)
    return m, (V if vectors else None)


def reads_sample_inertia(remedy: str | None, sample_period: float | None,
                         k_a_max: float, inertia_floor: float,
                         computation_delay: bool = False) -> bool:
    """Whether the sampled law with ``remedy`` (a name of
    :data:`~rsdac_drake.control.law.SAMPLING_REMEDIES`, or None) reads
    M₀(q_d,k) at its samples: the boundary layer always; the dead zone
    unless ``inertia_floor`` (a lower bound of λ_min(M₀) at every sample)
    rules its safety net out (:func:`~rsdac_drake.control.law.
    safety_net_can_act`); the paper's law and the continuous law never."""
    if remedy is None or sample_period is None:
        return False
    if remedy == "boundary_layer":
        return True
    return safety_net_can_act(sample_period, k_a_max, inertia_floor,
                              sampled_loop_gain(computation_delay))


def table_inertia_floor(table) -> float:
    """A lower bound of λ_min(M₀(t)) at every t in a feedforward table's
    span: the smallest over its knots. Between two knots the table's M₀ is
    (1 − w) M₀,k + w M₀,k+1 (:meth:`NominalFeedforwardTable.eval`), and
    λ_min is concave on symmetric matrices, so λ_min there is at least the
    smaller of the two knots' values."""
    return float(np.min(np.linalg.eigvalsh(table.M0)[:, 0]))


def inertia_on_grid(table, sample_period: float):
    """The eigen-decomposition of a feedforward table's M₀ at every sample
    instant t_k = k h inside its span: (k_first, m (K, n), V (K, n, n)),
    M₀(t_k) = V_k diag(m_k) V_kᵀ with m_k ascending (``np.linalg.eigh``).

    M₀(t_k) is interpolated as :meth:`NominalFeedforwardTable.eval` does
    it (the same floating-point operations, so the same matrices), and
    decomposed once, here, for the whole run. 8 n (n + 1) bytes per
    sample: 448 kB per simulated second for 7 joints at 1 kHz (4.5 MB
    for a 10 s table)."""
    h = float(sample_period)
    times = table.times
    first, last = table.time_span
    k_first = math.ceil(first / h)
    while k_first * h < first:
        k_first += 1
    k_last = math.floor(last / h)
    while k_last * h > last:
        k_last -= 1
    if k_last < k_first:
        n = table.num_joints
        return k_first, np.zeros((0, n)), np.zeros((0, n, n))
    t = np.arange(k_first, k_last + 1) * h
    j = np.minimum(np.searchsorted(times, t, side="right") - 1,
                   times.size - 2)
    w = ((t - times[j]) / (times[j + 1] - times[j]))[:, None, None]
    M0 = (1.0 - w) * table.M0[j] + w * table.M0[j + 1]
    m, V = np.linalg.eigh(M0)
    return k_first, m, V
