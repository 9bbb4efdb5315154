"""Mesh-free tests of the Tresca / von Mises kernels with Sloan explicit integration."""

import itertools
import math

import numpy as np
import pytest

from gpfem_fenicsx.case.schema import Tresca, VonMises
from gpfem_fenicsx.materials import bind

SU = 10.0
SPECS = {
    "von_mises": VonMises(E=1.0e4, nu=0.3, Su=SU),
    "tresca": Tresca(E=1.0e4, nu=0.3, Su=SU),
}


def _kernel(name, **changes):
    spec = SPECS[name]
    if changes:
        spec = type(spec)(**{**spec.__dict__, **changes})
    model = bind(spec)
    return model, model.parameters


def _update(model, params, f, h):
    n = f.shape[0]
    s, t, ht = np.zeros((n, 4)), np.zeros((n, 4, 5)), np.zeros_like(h)
    bad = model.kernel(f, h, params, s, t, ht)
    return bad, s, t, ht


def _principal(s):
    w = np.linalg.eigvalsh(np.array([[s[0], s[2]], [s[2], s[1]]]))
    return np.array([w[0], w[1], s[3]])


def _yield_measure(name, s):
    """sqrt(J2) (von Mises: sqrt(3 J2)/sqrt(3)) or (tau_max - tau_min)/2 (Tresca)."""
    tau = _principal(s)
    if name == "von_mises":
        dev = tau - tau.mean()
        return math.sqrt(0.5 * dev @ dev)
    return 0.5 * (tau.max() - tau.min())


def _shear_path(model, params, steps, dgamma):
    h = model.initial_history(1)
    out = []
    for _ in range(steps):
        f = np.array([[1.0, dgamma, 0.0, 1.0, 1.0]])
        bad, s, _, h = _update(model, params, f, h)
        assert bad == 0
        out.append((s[0].copy(), h[0].copy()))
    return out


@pytest.mark.parametrize("name", ["von_mises", "tresca"])
def test_simple_shear_reaches_yield_and_stays_on_it(name):
    """After yield every step is on the surface: |measure - Su| <= FTOL Su (drift control)."""
    model, params = _kernel(name)
    G = SPECS[name].shear_modulus
    path = _shear_path(model, params, steps=200, dgamma=2e-3)  # gamma = 0.4, ~150 x yield
    gamma_y = SU / G
    for k, (s, h) in enumerate(path, start=1):
        measure = _yield_measure(name, s)
        if k * 2e-3 < 0.9 * gamma_y:
            assert measure == pytest.approx(G * k * 2e-3, rel=2e-3)  # elastic, small strain
            assert h[4] == 0.0
        elif k * 2e-3 > 1.1 * gamma_y:
            assert abs(measure - SU) <= 1e-8 * SU
    assert path[-1][1][4] > 0.1  # accumulated plastic multiplier


def test_linear_hardening_raises_the_strength():
    model, params = _kernel("von_mises", H=100.0)
    s, h = _shear_path(model, params, steps=100, dgamma=2e-3)[-1]
    assert _yield_measure("von_mises", s) == pytest.approx(SU + 100.0 * h[4], rel=1e-8)


@pytest.mark.parametrize("name", ["von_mises", "tresca"])
def test_substep_error_decreases_with_tolerance(name):
    """A large increment turning the stress on the surface: error vs STOL = 1e-7 falls.

    Fixed principal axes (diagonal f): yielded in in-plane compression, then a large
    out-of-plane compression turns the deviatoric stress in principal space.  Loose
    tolerances give the same answer (the substep cap SUBSTEP_ROTATION then sets the size),
    so the error is non-increasing and falls by at least 2x over the range (the uniform
    plan the update runs is already finer than the adaptive one at loose tolerances).
    """
    model, params = _kernel(name, tolerance=1e-7)
    h0 = model.initial_history(1)
    for _ in range(30):
        h0 = _update(model, params, np.array([[1.0005, 0.0, 0.0, 0.9995, 1.0]]), h0)[3]
    f = np.array([[1.0, 0.0, 0.0, 1.0, 0.995]])
    _, ref, _, _ = _update(model, params, f, h0)
    errors = []
    for tol in (1e-3, 1e-4, 1e-5):
        _, p = _kernel(name, tolerance=tol)
        errors.append(np.linalg.norm(_update(model, p, f, h0)[1] - ref) / np.linalg.norm(ref))
    assert all(b <= a for a, b in itertools.pairwise(errors)), errors
    assert errors[-1] < errors[0] / 2 and errors[-1] < 1e-5, errors


@pytest.mark.parametrize("name", ["von_mises", "tresca"])
def test_objectivity(name):
    """A superposed rotation rotates tau and leaves the invariants and history unchanged."""
    model, params = _kernel(name)
    f = np.array([[1.01, 0.02, -0.015, 0.985, 1.0]])
    h0 = model.initial_history(1)
    _, s, _, h = _update(model, params, f, h0)
    c, sn = math.cos(0.9), math.sin(0.9)
    Q = np.array([[c, -sn], [sn, c]])
    F = Q @ np.array([[f[0, 0], f[0, 1]], [f[0, 2], f[0, 3]]])
    fr = np.array([[F[0, 0], F[0, 1], F[1, 0], F[1, 1], f[0, 4]]])
    _, sr, _, hr = _update(model, params, fr, h0)
    T = np.array([[s[0, 0], s[0, 2]], [s[0, 2], s[0, 1]]])
    Tr = Q @ T @ Q.T
    assert np.allclose([Tr[0, 0], Tr[1, 1], Tr[0, 1], s[0, 3]], sr[0], atol=1e-9 * SU)
    assert hr[0, 4] == pytest.approx(h[0, 4], rel=1e-10)


@pytest.mark.parametrize("name", ["von_mises", "tresca"])
def test_tangent_taylor_remainder_is_second_order(name):
    """Taylor test on a yielded state under a non-proportional step (fitted order ~ 2)."""
    model, params = _kernel(name)
    h = model.initial_history(1)
    for _ in range(30):
        h = _update(model, params, np.array([[1.0, 5e-4, 0.0, 1.0, 1.0]]), h)[3]
    f = np.array([[1.001, 0.001, -0.0007, 0.9985, 1.0]])
    _, s0, A, _ = _update(model, params, f, h)
    rng = np.random.default_rng(3)
    for _ in range(3):
        df = rng.standard_normal((1, 5))
        df[0, 4] = 0.0
        hs = 1e-4 / 2.0 ** np.arange(5)
        rem = [np.linalg.norm(_update(model, params, f + e * df, h)[1] - s0 - e * A[0] @ df[0])
               for e in hs]  # fmt: skip
        assert np.polyfit(np.log(hs), np.log(rem), 1)[0] == pytest.approx(2.0, abs=0.15)


def test_elastic_unloading_is_elastic():
    """Reversing the shear after yield unloads with the elastic shear modulus."""
    model, params = _kernel("von_mises")
    path = _shear_path(model, params, steps=60, dgamma=2e-3)
    s_n, h_n = path[-1]
    _, s, _, h = _update(model, params, np.array([[1.0, -1e-4, 0.0, 1.0, 1.0]]), h_n[None])
    assert h[0, 4] == h_n[4]  # no plastic flow
    G = SPECS["von_mises"].shear_modulus
    assert (s[0, 2] - s_n[2]) / -1e-4 == pytest.approx(G, rel=2e-2)


def test_unloading_then_reloading_within_one_step():
    """A step that reverses the shear by more than twice the elastic range yields again."""
    model, params = _kernel("tresca")
    _, h_n = _shear_path(model, params, steps=60, dgamma=2e-3)[-1]
    G = SPECS["tresca"].shear_modulus
    _, s, _, h = _update(model, params, np.array([[1.0, -4 * SU / G, 0.0, 1.0, 1.0]]), h_n[None])
    assert h[0, 4] > h_n[4]
    assert _yield_measure("tresca", s[0]) == pytest.approx(SU, rel=1e-8)
    assert s[0, 2] < 0  # now yielding in reverse shear
