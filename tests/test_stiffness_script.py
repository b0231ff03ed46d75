"""scripts/stiffness.py's pieces (docs/notes/2026-12-18-performance-history.md,
"The steps: stiffness, measured"), checked against closed forms without running the
script: RK3's stability region and the finite-difference Jacobian."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LinearSystem

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "stiffness.py"


@pytest.fixture(scope="module")
def stiffness():
    spec = importlib.util.spec_from_file_location("rsdac_stiffness_script",
                                                  SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        del sys.modules[spec.name]


def test_rk3_stability_radius_on_the_axes(stiffness):
    # Real axis: the real root of 1 + z + z²/2 + z³/6 = -1, z ≈ -2.5127
    # (every explicit 3-stage third-order Runge-Kutta method).
    roots = np.roots([1.0 / 6.0, 0.5, 1.0, 2.0])
    real = min(r.real for r in roots if abs(r.imag) < 1e-12)
    assert real == pytest.approx(-2.5127453, abs=1e-6)
    for scale in (1.0, 400.0):
        assert stiffness.rk3_stability_radius(-scale) == pytest.approx(
            -real / scale, rel=1e-9)
    # Imaginary axis: |R(iy)|² = 1 - y⁴/12 + y⁶/36 ≤ 1 for y ≤ √3.
    assert stiffness.rk3_stability_radius(1j) == pytest.approx(
        math.sqrt(3.0), rel=1e-9)
    # A growing mode is never the step's stability limit.
    assert stiffness.rk3_stability_radius(3.0) == float("inf")


def test_jacobian_of_a_linear_diagram(stiffness):
    A = np.array([[-3.0, 1.0, 0.0], [0.5, -40.0, 2.0], [0.0, 7.0, -0.2]])
    builder = DiagramBuilder()
    builder.AddSystem(LinearSystem(A, np.zeros((3, 0)), np.zeros((0, 3)),
                                   np.zeros((0, 0))))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    J = stiffness.jacobian(diagram, context, 0.0, np.array([0.3, -2.0, 5.0]))
    np.testing.assert_allclose(J, A, rtol=1e-7, atol=1e-7)
