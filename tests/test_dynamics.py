"""ManipulatorDynamics against closed-form models and independent methods.

Reference values come from
- Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*: the planar
  two-link elbow arm (M, the Christoffel C, G), written out below by hand;
- the structural properties of the manipulator equation (M = Mᵀ > 0,
  Ṁ - 2C skew, C(q, y) z = C(q, z) y), with Ṁ from central finite
  differences of M(q);
- the two independent ways of getting C (polarization, autodiff).
"""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import spong
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import SpatialInertia

import rsdac_drake
from rsdac_drake.control.dynamics import ManipulatorDynamics
from rsdac_drake.sim.robots import ROBOTS

MODELS = [(name, kind) for name in ROBOTS for kind in ("nominal", "true")]
SEEDS = [0, 1, 2]


# ---------------------------------------------------------------------------
# A crash guard: coriolis_matrix_autodiff must not take the interpreter down.
# (A segfault would kill the whole pytest run and hide every other result.)
# ---------------------------------------------------------------------------
_AUTODIFF_PROBE = textwrap.dedent("""
    import numpy as np
    from rsdac_drake.control.dynamics import ManipulatorDynamics
    from rsdac_drake.sim.robots import get_robot, load_plant
    d = ManipulatorDynamics(load_plant(get_robot("two_link").nominal_url))
    C = d.coriolis_matrix_autodiff(np.array([0.3, -0.4]), np.array([1.0, 2.0]))
    assert np.all(np.isfinite(C)) and C.shape == (2, 2), C
""")


@pytest.fixture(scope="session")
def autodiff_ok():
    # Import the same rsdac_drake as this process does.
    root = str(Path(rsdac_drake.__file__).resolve().parent.parent)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [root] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    result = subprocess.run([sys.executable, "-X", "faulthandler", "-c",
                             _AUTODIFF_PROBE], cwd=root, env=env,
                            capture_output=True, text=True, timeout=120)
    if result.returncode != 0:
        pytest.fail(
            "ManipulatorDynamics.coriolis_matrix_autodiff fails in a fresh "
            f"interpreter (return code {result.returncode}; a negative code "
            f"is a signal, -11 = segfault):\n{result.stderr[-2000:]}",
            pytrace=False)


def _random_state(rng, n, q_scale):
    q = rng.uniform(-q_scale, q_scale, n)
    v, y, z = (rng.normal(0.0, 1.5, n) for _ in range(3))
    return q, v, y, z


# ---------------------------------------------------------------------------
# Spong's two-link arm (nominal model)
# ---------------------------------------------------------------------------
spong_M = spong.mass_matrix
spong_C = spong.coriolis_matrix
spong_G = spong.gravity


@pytest.fixture(scope="module")
def two_link(plants):
    return ManipulatorDynamics(plants["two_link", "nominal"])


@pytest.fixture(scope="module")
def g(plants):
    gravity = plants["two_link", "nominal"].gravity_field().gravity_vector()
    # docs/models.md: gravity is -9.81 m/s² along z.
    np.testing.assert_allclose(gravity, [0.0, 0.0, -9.81], rtol=0, atol=1e-12)
    return float(np.linalg.norm(gravity))


SPONG_TOL = dict(rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("seed", range(5))
class TestSpongTwoLink:
    def test_mass_matrix(self, two_link, seed):
        q, *_ = _random_state(np.random.default_rng(seed), 2, np.pi)
        np.testing.assert_allclose(two_link.mass_matrix(q), spong_M(q),
                                   **SPONG_TOL)

    def test_gravity(self, two_link, g, seed):
        q, *_ = _random_state(np.random.default_rng(seed), 2, np.pi)
        np.testing.assert_allclose(two_link.gravity(q), spong_G(q, g),
                                   **SPONG_TOL)

    def test_coriolis_matrix(self, two_link, seed):
        q, v, _, _ = _random_state(np.random.default_rng(seed), 2, np.pi)
        np.testing.assert_allclose(two_link.coriolis_matrix(q, v),
                                   spong_C(q, v), **SPONG_TOL)

    def test_coriolis_matrix_autodiff(self, two_link, autodiff_ok, seed):
        q, v, _, _ = _random_state(np.random.default_rng(seed), 2, np.pi)
        np.testing.assert_allclose(two_link.coriolis_matrix_autodiff(q, v),
                                   spong_C(q, v), **SPONG_TOL)

    def test_coriolis_product(self, two_link, seed):
        q, _, y, z = _random_state(np.random.default_rng(seed), 2, np.pi)
        np.testing.assert_allclose(two_link.coriolis_product(q, y, z),
                                   spong_C(q, y) @ z, **SPONG_TOL)

    def test_bias(self, two_link, seed):
        q, v, _, _ = _random_state(np.random.default_rng(seed), 2, np.pi)
        np.testing.assert_allclose(two_link.bias(q, v), spong_C(q, v) @ v,
                                   **SPONG_TOL)

    def test_manipulator_torque(self, two_link, g, seed):
        q, v, y, a = _random_state(np.random.default_rng(seed), 2, np.pi)
        np.testing.assert_allclose(
            two_link.manipulator_torque(q, v, y, a),
            spong_M(q) @ a + spong_C(q, v) @ y + spong_G(q, g), **SPONG_TOL)


def test_spong_reference_is_itself_consistent():
    """Guards the hand-written reference: its Ṁ - 2C is skew (Property 2)."""
    rng = np.random.default_rng(7)
    q, v = rng.normal(size=2), rng.normal(size=2)
    h = 1e-6
    Mdot = (spong_M(q + h * v) - spong_M(q - h * v)) / (2 * h)
    N = Mdot - 2 * spong_C(q, v)
    np.testing.assert_allclose(N + N.T, 0.0, atol=1e-8)


# ---------------------------------------------------------------------------
# Properties 1-3 on every shipped model
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def dynamics(plants):
    return {key: ManipulatorDynamics(plant) for key, plant in plants.items()}


def _state(key, seed):
    n = 2 if key[0] == "two_link" else 7
    # iiwa: stay inside the tightest position limit (±2.094 rad).
    return _random_state(np.random.default_rng(100 + seed), n,
                         np.pi if n == 2 else 2.0)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("key", MODELS, ids=lambda k: f"{k[0]}-{k[1]}")
class TestProperties:
    def test_mass_matrix_symmetric_positive_definite(self, dynamics, key,
                                                     seed):
        q, *_ = _state(key, seed)
        M = dynamics[key].mass_matrix(q)
        n = 2 if key[0] == "two_link" else 7
        assert M.shape == (n, n)
        np.testing.assert_allclose(M, M.T, rtol=0,
                                   atol=1e-12 * np.linalg.norm(M))
        assert np.all(np.linalg.eigvalsh(0.5 * (M + M.T)) > 0.0)

    def test_mdot_minus_2c_is_skew(self, dynamics, key, seed):
        d = dynamics[key]
        q, v, _, _ = _state(key, seed)
        h = 1e-6
        Mdot = (d.mass_matrix(q + h * v) - d.mass_matrix(q - h * v)) / (2 * h)
        C = d.coriolis_matrix(q, v)
        N = Mdot - 2.0 * C
        scale = np.linalg.norm(Mdot) + 2.0 * np.linalg.norm(C)
        assert scale > 1e-3  # the check is not vacuous
        assert np.linalg.norm(N + N.T) <= 1e-6 * scale
        # The energy form of the same property: vᵀ (Ṁ - 2C) v = 0.
        assert abs(v @ N @ v) <= 1e-6 * scale * (v @ v)

    def test_coriolis_bilinear_symmetry(self, dynamics, key, seed, autodiff_ok):
        d = dynamics[key]
        q, _, y, z = _state(key, seed)
        Cy_z = d.coriolis_matrix_autodiff(q, y) @ z
        Cz_y = d.coriolis_matrix_autodiff(q, z) @ y
        scale = np.linalg.norm(Cy_z) + 1e-12
        np.testing.assert_allclose(Cy_z, Cz_y, rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(d.coriolis_matrix(q, y) @ z, Cz_y,
                                   rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(d.coriolis_product(q, y, z), Cy_z,
                                   rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(d.coriolis_product(q, z, y), Cy_z,
                                   rtol=0, atol=1e-10 * scale)

    def test_polarization_matches_autodiff(self, dynamics, key, seed,
                                           autodiff_ok):
        d = dynamics[key]
        q, v, _, _ = _state(key, seed)
        C_pol = d.coriolis_matrix(q, v)
        C_ad = d.coriolis_matrix_autodiff(q, v)
        assert np.linalg.norm(C_ad) > 1e-6
        assert np.linalg.norm(C_pol - C_ad) <= 1e-10 * np.linalg.norm(C_ad)

    def test_matrix_times_v_is_bias(self, dynamics, key, seed, autodiff_ok):
        d = dynamics[key]
        q, v, _, _ = _state(key, seed)
        b = d.bias(q, v)
        scale = np.linalg.norm(b)
        assert scale > 1e-6
        np.testing.assert_allclose(d.coriolis_matrix(q, v) @ v, b, rtol=0,
                                   atol=1e-10 * scale)
        np.testing.assert_allclose(d.coriolis_matrix_autodiff(q, v) @ v, b,
                                   rtol=0, atol=1e-10 * scale)

    def test_manipulator_torque_matches_the_separate_terms(self, dynamics,
                                                           key, seed):
        # Inverse-dynamics polarization against M a + C(q, v) y + G, each
        # term computed by its own Drake call (the true models' damping
        # must not enter: it is not part of M, C, G).
        d = dynamics[key]
        q, v, y, a = _state(key, seed)
        expected = (d.mass_matrix(q) @ a + d.coriolis_product(q, v, y)
                    + d.gravity(q))
        np.testing.assert_allclose(d.manipulator_torque(q, v, y, a),
                                   expected, rtol=1e-10, atol=1e-9)

    def test_bias_is_quadratic_in_v(self, dynamics, key, seed):
        """No velocity-linear terms (e.g. joint damping) leak into C q̇."""
        d = dynamics[key]
        q, v, _, _ = _state(key, seed)
        b = d.bias(q, v)
        np.testing.assert_allclose(d.bias(q, np.zeros_like(v)), 0.0,
                                   atol=1e-12)
        np.testing.assert_allclose(d.bias(q, -v), b, rtol=0,
                                   atol=1e-10 * np.linalg.norm(b))
        np.testing.assert_allclose(d.bias(q, 3.0 * v), 9.0 * b, rtol=0,
                                   atol=1e-10 * np.linalg.norm(b))


# ---------------------------------------------------------------------------
# Construction
# ---------------------------------------------------------------------------
def test_num_joints_and_context(plants):
    plant = plants["iiwa14", "nominal"]
    context = plant.CreateDefaultContext()
    d = ManipulatorDynamics(plant, context)
    assert d.num_joints == 7
    assert d.plant is plant
    assert d.context is context
    q = np.linspace(-0.5, 0.5, 7)
    d.mass_matrix(q)
    np.testing.assert_array_equal(plant.GetPositions(context), q)


def test_unfinalized_plant_raises():
    plant = MultibodyPlant(0.0)
    with pytest.raises(ValueError, match="[Ff]inalize"):
        ManipulatorDynamics(plant)


def test_floating_body_raises():
    plant = MultibodyPlant(0.0)
    plant.AddRigidBody("b", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    plant.Finalize()
    assert (plant.num_positions(), plant.num_velocities()) == (7, 6)
    with pytest.raises(ValueError, match=r"nq = 7.*nv = 6"):
        ManipulatorDynamics(plant)



@pytest.mark.parametrize("method, args", [
    ("mass_matrix", ([0.0] * 3,)),
    ("gravity", ([0.0],)),
    ("bias", ([0.0, 0.0], [0.0] * 3)),
    ("coriolis_product", ([0.0, 0.0], [0.0, 0.0], [0.0])),
    ("coriolis_matrix", ([0.0, 0.0], [[0.0, 0.0]])),
    ("coriolis_matrix_autodiff", ([0.0, 0.0, 0.0], [0.0, 0.0])),
    ("manipulator_torque", ([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0])),
])
def test_wrong_sizes_raise_before_reaching_drake(two_link, method, args):
    # A wrong-size q or v aborts the process inside Drake: the helper must
    # refuse it first, naming the argument.
    with pytest.raises(ValueError, match=rf"{method}: \w+ must have 2 values"):
        getattr(two_link, method)(*args)
