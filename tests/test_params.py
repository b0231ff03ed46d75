"""RdacParams: validation of every field, and the derived quantities."""

import dataclasses
import math
import re

import numpy as np
import pytest

from rsdac_drake.control.params import RdacParams

NAN, INF = float("nan"), float("inf")
FIELDS = [f.name for f in dataclasses.fields(RdacParams)]


def _raises_naming(field, value, **kwargs):
    """RdacParams(**kwargs) raises ValueError naming field and value."""
    with pytest.raises(ValueError) as info:
        RdacParams(**kwargs)
    message = str(info.value)
    # The first field the message names is the offending one.
    hits = [(m.start(), name) for name in FIELDS
            for m in re.finditer(rf"\b{re.escape(name)}\b", message)]
    assert hits and min(hits)[1] == field, message
    assert repr(value) in message, message
    return message


# ---- bad inputs ------------------------------------------------------------
POSITIVE_FIELDS = ["mu", "k_a", "lambda_r", "lambda_u", "omega_r", "omega_u"]
NOT_POSITIVE = [0.0, -1.0, NAN, INF, -INF]


@pytest.mark.parametrize("value", NOT_POSITIVE, ids=repr)
@pytest.mark.parametrize("field", POSITIVE_FIELDS)
def test_positive_fields_reject(field, value):
    _raises_naming(field, value, **{field: value})


@pytest.mark.parametrize("field,value", [
    ("mu", [1.0, -1.0]), ("mu", [1.0, NAN]), ("mu", []), ("mu", "abc"),
    ("mu", [[1.0, 2.0]]), ("k_a", [2.0, 0.0]), ("k_a", [INF, 1.0]),
    ("lambda_r", [1.0, 0.0, 1.0]), ("lambda_u", [1.0, 1.0, NAN]),
    ("omega_r", [0.1, 0.1]), ("omega_u", [0.1]),
], ids=repr)
def test_positive_fields_reject_sequences(field, value):
    _raises_naming(field, value, **{field: value})


@pytest.mark.parametrize("value", [-1e-9, -1.0, NAN, INF, -INF, [0.1, 0.2]],
                         ids=repr)
@pytest.mark.parametrize("field", ["xi_alpha", "xi_beta"])
def test_xi_fields_reject(field, value):
    _raises_naming(field, value, **{field: value})


@pytest.mark.parametrize("value", [-1, 2.5, True, False, "2", None, 2.0],
                         ids=repr)
def test_p_rejects(value):
    _raises_naming("p", value, p=value)


@pytest.mark.parametrize("value", [(0.0, 0.0), (0.0, 0.0, 0.0, 0.0), (),
                                   (0.0, -1.0, 0.0), (0.0, NAN, 0.0),
                                   (INF, 0.0, 0.0), 0.0],
                         ids=repr)
def test_a_hat0_rejects(value):
    _raises_naming("a_hat0", value, a_hat0=value)


@pytest.mark.parametrize("p,value", [
    (2, (0.0, 0.0)), (2, (0.0, 0.0, 0.0, 0.0)), (0, (0.0, 0.0)),
    (3, (0.0, 0.0, 0.0)), (2, (0.0, -0.1, 0.0)), (2, (0.0, NAN, 0.0)),
    (2, (0.0, 0.0, INF)), (1, 0.5),
], ids=repr)
def test_b_hat0_rejects(p, value):
    _raises_naming("b_hat0", value, p=p, b_hat0=value)


def test_lambda_u_length_follows_p():
    RdacParams(p=3, lambda_u=[1.0, 2.0, 3.0, 4.0])
    _raises_naming("lambda_u", [1.0, 2.0, 3.0], p=3,
                   lambda_u=[1.0, 2.0, 3.0])


def test_lambda_r_length():
    params = RdacParams(lambda_r=[1.0, 2.0, 3.0])
    np.testing.assert_array_equal(params.gamma_r(), [1.0, 2.0, 3.0])
    _raises_naming("lambda_r", [1.0, 2.0], lambda_r=[1.0, 2.0])
    _raises_naming("lambda_r", [1.0, 2.0, 3.0, 4.0],
                   lambda_r=[1.0, 2.0, 3.0, 4.0])


# ---- good inputs -----------------------------------------------------------
def test_defaults_construct():
    params = RdacParams()
    assert params.p == 2
    assert params.b_hat_initial.shape == (3,)
    np.testing.assert_array_equal(params.a_hat_initial, [0.0, 0.0, 0.0])


def test_zero_xi_and_zero_initial_gains_allowed():
    params = RdacParams(xi_alpha=0.0, xi_beta=0.0, a_hat0=[0, 0, 0],
                        b_hat0=[0, 0, 0])
    assert params.xi(1.0) == 0.0


def test_numpy_integer_p_allowed():
    assert RdacParams(p=np.int64(1)).b_hat_initial.shape == (2,)


@pytest.mark.parametrize("p", [0, 1, 2, 5])
def test_b_hat0_none_gives_zeros(p):
    params = RdacParams(p=p, b_hat0=None)
    np.testing.assert_array_equal(params.b_hat_initial, np.zeros(p + 1))
    np.testing.assert_array_equal(params.gamma_u(),
                                  np.full(p + 1, params.lambda_u))


def test_initial_gains_are_copies():
    a0 = [0.1, 0.2, 0.3]
    params = RdacParams(a_hat0=a0, b_hat0=[1.0, 2.0, 3.0])
    a = params.a_hat_initial
    a[0] = 99.0
    np.testing.assert_array_equal(params.a_hat_initial, a0)
    np.testing.assert_array_equal(params.b_hat_initial, [1.0, 2.0, 3.0])


def test_per_joint_gains():
    params = RdacParams(mu=[1.0, 2.0, 3.0], k_a=[4.0, 5.0, 6.0])
    np.testing.assert_array_equal(params.per_joint("mu", 3), [1, 2, 3])
    np.testing.assert_array_equal(params.per_joint("k_a", 3), [4, 5, 6])
    with pytest.raises(ValueError, match=r"\bmu\b") as info:
        params.per_joint("mu", 7)
    assert "7" in str(info.value)
    with pytest.raises(ValueError, match=r"\bk_a\b"):
        params.per_joint("k_a", 2)


def test_per_joint_broadcasts_scalar():
    params = RdacParams(mu=3.5, k_a=7)
    np.testing.assert_array_equal(params.per_joint("mu", 4), [3.5] * 4)
    np.testing.assert_array_equal(params.per_joint("k_a", 2), [7.0, 7.0])
    out = params.per_joint("mu", 4)
    out[0] = 0.0  # a writable copy, not a read-only broadcast view
    assert params.mu == 3.5


def test_gamma_diagonals():
    params = RdacParams(lambda_r=2.0, lambda_u=[1.0, 2.0], p=1)
    np.testing.assert_array_equal(params.gamma_r(), [2.0, 2.0, 2.0])
    np.testing.assert_array_equal(params.gamma_u(), [1.0, 2.0])


@pytest.mark.parametrize("alpha,beta", [(0.05, 0.0), (0.2, 0.7), (1.5, 3.0),
                                        (0.0, 2.0)])
def test_xi(alpha, beta):
    params = RdacParams(xi_alpha=alpha, xi_beta=beta)
    for t in (0.0, 0.1, 1.0, 2.5, 10.0):
        assert params.xi(t) == pytest.approx(alpha * math.exp(-beta * t),
                                             rel=1e-14, abs=0.0)


@pytest.mark.parametrize("alpha,beta,mode", [
    (0.0, 0.0, "discontinuous"), (0.0, 1.0, "discontinuous"),
    (0.05, 0.0, "boundary_layer"), (0.05, 0.5, "continuous"),
])
def test_xi_mode(alpha, beta, mode):
    assert RdacParams(xi_alpha=alpha, xi_beta=beta).xi_mode == mode
