"""Mesh-free Gauss-point tests of the Hencky kernel."""

import numpy as np
import pytest
from scipy.linalg import logm

from gpfem_fenicsx.case.schema import Hencky
from gpfem_fenicsx.materials import bind

E, NU = 1.0e4, 0.3
G = E / (2 * (1 + NU))
LAM = E * NU / ((1 + NU) * (1 - 2 * NU))
MODEL = bind(Hencky(E=E, nu=NU))
PARAMS = MODEL.parameters


def _random_state(n, seed=0, scale=0.3):
    rng = np.random.default_rng(seed)
    f = np.tile([1.0, 0.0, 0.0, 1.0, 1.0], (n, 1)) + scale * rng.standard_normal((n, 5))
    a = np.eye(2) + 0.2 * rng.standard_normal((n, 2, 2))
    b2 = a @ np.transpose(a, (0, 2, 1))  # SPD converged b^e
    be = np.stack([b2[:, 0, 0], b2[:, 1, 1], b2[:, 0, 1], 1 + 0.3 * rng.random(n)], axis=1)
    return f, be


def _update(f, be):
    n = f.shape[0]
    s, t, h = np.zeros((n, 4)), np.zeros((n, 4, 5)), np.zeros((n, 4))
    bad = MODEL.kernel(f, be, PARAMS, s, t, h)
    return bad, s, t, h


def _full(f):
    return np.array([[f[0], f[1], 0], [f[2], f[3], 0], [0, 0, f[4]]])


def test_stress_against_matrix_logarithm():
    f, be = _random_state(20)
    bad, s, _, h = _update(f, be)
    assert bad == 0
    for i in range(20):
        bn = np.array([[be[i, 0], be[i, 2], 0], [be[i, 2], be[i, 1], 0], [0, 0, be[i, 3]]])
        b = _full(f[i]) @ bn @ _full(f[i]).T
        eps = 0.5 * logm(b).real
        tau = LAM * np.trace(eps) * np.eye(3) + 2 * G * eps
        assert np.allclose(s[i], tau[[0, 1, 0, 2], [0, 1, 1, 2]], rtol=1e-12, atol=1e-9)
        assert np.allclose(h[i], b[[0, 1, 0, 2], [0, 1, 1, 2]], rtol=1e-13)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_tangent_taylor_remainder_is_second_order(seed):
    """|tau(f + h df) - tau(f) - h A df| = O(h^2): fitted order in [1.9, 2.1]."""
    f, be = _random_state(50, seed)
    _, s0, A, _ = _update(f, be)
    df = np.random.default_rng(seed + 10).standard_normal(f.shape)
    hs = 1e-2 / 2.0 ** np.arange(6)
    r0, r1 = [], []
    for h in hs:
        _, s, _, _ = _update(f + h * df, be)
        r0.append(np.linalg.norm(s - s0))
        r1.append(np.linalg.norm(s - s0 - h * np.einsum("nik,nk->ni", A, df)))
    order0 = np.polyfit(np.log(hs), np.log(r0), 1)[0]
    order1 = np.polyfit(np.log(hs), np.log(r1), 1)[0]
    assert order0 == pytest.approx(1.0, abs=0.1)
    assert order1 == pytest.approx(2.0, abs=0.1)


def test_tangent_at_coincident_principal_stretches():
    """Isotropic b (x1 = x2): the spin term takes its limit G/x; compare with differences."""
    f = np.array([[1.1, 0.0, 0.0, 1.1, 0.9]])
    be = np.array([[1.0, 1.0, 0.0, 1.0]])
    _, _, A, _ = _update(f, be)
    h = 1e-6
    for k in range(5):
        fp, fm = f.copy(), f.copy()
        fp[0, k] += h
        fm[0, k] -= h
        fd = (_update(fp, be)[1] - _update(fm, be)[1]) / (2 * h)
        assert np.allclose(A[0, :, k], fd[0], rtol=1e-6, atol=1e-4)


def test_objectivity():
    """A superposed rotation Q rotates tau: tau(Q f) = Q tau(f) Q^T."""
    f, be = _random_state(10, 4)
    _, s, _, _ = _update(f, be)
    c, sn = np.cos(0.7), np.sin(0.7)
    Q = np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]])
    fr = np.array([(Q @ _full(fi))[[0, 0, 1, 1, 2], [0, 1, 0, 1, 2]] for fi in f])
    _, sr, _, _ = _update(fr, be)
    for i in range(10):
        t = np.array([[s[i, 0], s[i, 2], 0], [s[i, 2], s[i, 1], 0], [0, 0, s[i, 3]]])
        tr = Q @ t @ Q.T
        assert np.allclose(sr[i], tr[[0, 1, 0, 2], [0, 1, 1, 2]], rtol=1e-10, atol=1e-8)


def test_inverted_point_is_reported():
    f = np.array([[1.0, 0.0, 0.0, 1.0, 1.0], [1.0, 0.0, 0.0, -0.5, 1.0]])
    be = np.tile([1.0, 1.0, 0.0, 1.0], (2, 1))
    bad, s, _, _ = _update(f, be)
    assert bad == 1
    assert np.all(np.isfinite(s[0])) and np.all(np.isnan(s[1]))


def test_history_layout():
    assert MODEL.history_size == 4
    assert np.array_equal(MODEL.initial_history(3), np.tile([1.0, 1.0, 0.0, 1.0], (3, 1)))
