"""Properties every elastoplastic kernel must have: objectivity and a consistent tangent.

Run for von Mises, Tresca and Cam clay, explicit, IMPLEX and implicit, from a yielded state
whose b^e is not isotropic (so that a superposed rotation is a real test).
"""

import math

import numpy as np
import pytest

from gpfem_fenicsx.case.schema import CamClay, Tresca, VonMises
from gpfem_fenicsx.materials import bind

CLAY = dict(kappa_star=0.016, lambda_star=0.1, alpha=23.5, G0=4e5, p0=1e4, sigma_v0=5e4, pc0=6e4)
SPECS = {
    "von_mises": VonMises(E=1.0e4, nu=0.3, Su=10.0),
    "tresca": Tresca(E=1.0e4, nu=0.3, Su=10.0),
    "cam_clay": CamClay(**CLAY, sigma_h0=5e4),
    "cam_clay_sheng": CamClay(**CLAY, sigma_h0=4e4, lode="sheng"),
}
CASES = (
    [(name, "explicit") for name in SPECS]
    + [("tresca", "implex"), ("cam_clay", "implex")]
    + [(name, "implicit") for name in SPECS]
)


def _material(name, integration, **changes):
    spec = SPECS[name]
    spec = type(spec)(**{**spec.__dict__, "integration": integration, **changes})
    spec.validate()
    return bind(spec)


def _update(m, f, h):
    n = f.shape[0]
    s, t, ht = np.zeros((n, 4)), np.zeros((n, 4, 5)), np.zeros_like(h)
    assert m.kernel(f, h, m.parameters, s, t, ht) == 0
    return s, t, ht


def _yielded(m):
    """Shear then compress: a plastic state with rotated, anisotropic b^e."""
    h = m.initial_history(1)
    for _ in range(12):
        h = _update(m, np.array([[1.0, 4e-3, 0.0, 0.998, 1.0]]), h)[2]
    assert h[0, 4] != 0.0  # yielded
    return h


def _rotate(f, angle):
    c, s = math.cos(angle), math.sin(angle)
    Q = np.array([[c, -s], [s, c]])
    F = Q @ np.array([[f[0, 0], f[0, 1]], [f[0, 2], f[0, 3]]])
    return np.array([[F[0, 0], F[0, 1], F[1, 0], F[1, 1], f[0, 4]]]), Q


def _sym(v):
    return np.array([[v[0], v[2]], [v[2], v[1]]])


@pytest.mark.parametrize("name, integration", CASES)
def test_superposed_rotation(name, integration):
    """f -> Q f rotates tau and b^e by Q and leaves the internal variables unchanged."""
    m = _material(name, integration)
    h = _yielded(m)
    f = np.array([[1.002, 0.003, -0.001, 0.997, 1.0]])
    s, _, ht = _update(m, f, h)
    fr, Q = _rotate(f, 0.9)
    sr, _, htr = _update(m, fr, h)
    scale = np.abs(s).max()
    assert np.allclose(_sym(sr[0]), Q @ _sym(s[0]) @ Q.T, atol=1e-9 * scale, rtol=0)
    assert sr[0, 3] == pytest.approx(s[0, 3], rel=1e-10)
    assert np.allclose(_sym(htr[0]), Q @ _sym(ht[0]) @ Q.T, atol=1e-12, rtol=0)
    assert np.allclose(htr[0, 4:], ht[0, 4:], rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("name, integration", CASES)
def test_tangent_taylor_remainder_is_second_order(name, integration):
    """|tau(f + e df) - tau(f) - e A df| = O(e^2) on a yielded state, non-proportional step.

    The adaptive substepping makes the explicit map smooth only up to a noise of about
    STOL |tau| (each input picks its own substep sizes; the tangent differentiates the
    replayed sequence): with STOL = 1e-10 that floor is below e^2 for e in [1.25e-6, 2e-5]
    (a tenth of the step or less, so the perturbed steps stay plastic).
    """
    h = _yielded(_material(name, integration))
    m = _material(name, integration, tolerance=1e-10)
    f = np.array([[1.0002, 0.0003, -0.00015, 0.9997, 1.00005]])
    s0, A, ht = _update(m, f, h)
    assert ht[0, 4] != h[0, 4]  # the step is plastic
    rng = np.random.default_rng(5)
    for _ in range(3):
        df = rng.standard_normal((1, 5))
        es = 2e-5 / 2.0 ** np.arange(5)
        rem = [np.linalg.norm(_update(m, f + e * df, h)[0] - s0 - e * A[0] @ df[0]) for e in es]
        assert np.polyfit(np.log(es), np.log(rem), 1)[0] == pytest.approx(2.0, abs=0.15)


@pytest.mark.parametrize("name", ["cam_clay", "cam_clay_sheng"])
def test_houlsby_elastic_tangent(name):
    """Elastic step of the coupled Houlsby law: analytic tangent, Taylor order 2."""
    m = _material(name, "explicit")
    h = m.initial_history(1)
    f = np.array([[1.0004, 0.0003, -0.0002, 0.9995, 1.0001]])
    s0, A, ht = _update(m, f, h)
    assert ht[0, 4] == 0.0  # elastic
    df = np.random.default_rng(1).standard_normal((1, 5))
    es = 1e-3 / 2.0 ** np.arange(5)
    rem = [np.linalg.norm(_update(m, f + e * df, h)[0] - s0 - e * A[0] @ df[0]) for e in es]
    assert np.polyfit(np.log(es), np.log(rem), 1)[0] == pytest.approx(2.0, abs=0.1)
