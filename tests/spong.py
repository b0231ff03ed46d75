"""The textbook two-link planar elbow arm in a vertical plane, in closed form
(Spong, Hutchinson & Vidyasagar, "Robot Modeling and Control", the two-link
planar elbow manipulator; q measured from the horizontal). The independent
reference the tests check Drake's models and the controller against.

Defaults are the shipped nominal model (docs/models.md): uniform 1 kg rods of
1 m, centres of mass at 0.5 m, I = m l² / 12 about the centre of mass.
"""

import math

import numpy as np

NOMINAL = dict(m1=1.0, m2=1.0, l1=1.0, lc1=0.5, lc2=0.5,
               I1=1.0 / 12.0, I2=1.0 / 12.0)


def mass_matrix(q, m1=1.0, m2=1.0, l1=1.0, lc1=0.5, lc2=0.5,
                I1=1.0 / 12.0, I2=1.0 / 12.0):
    """M(q)."""
    c2 = math.cos(q[1])
    m11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2
    m12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    m22 = m2 * lc2**2 + I2
    return np.array([[m11, m12], [m12, m22]])


def coriolis_matrix(q, v, m2=1.0, l1=1.0, lc2=0.5, **unused):
    """The Christoffel-symbol C(q, v)."""
    h = -m2 * l1 * lc2 * math.sin(q[1])
    return np.array([[h * v[1], h * (v[0] + v[1])], [-h * v[0], 0.0]])


def gravity(q, g, m1=1.0, m2=1.0, l1=1.0, lc1=0.5, lc2=0.5, **unused):
    """G(q) (the left side of the equation of motion)."""
    c1, c12 = math.cos(q[0]), math.cos(q[0] + q[1])
    return np.array([(m1 * lc1 + m2 * l1) * g * c1 + m2 * lc2 * g * c12,
                     m2 * lc2 * g * c12])
