"""Properties of the sphere–facet contact on random bumpy facet meshes (hypothesis).

Broad phase equals brute force (exact point–triangle distance); Newton's third law and the
balance of moments between the sphere and the FE nodes; invariance under a rigid motion of
the whole scene and under a reordering of the spheres.
"""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from geosim.interface import Interface, build_facets, interface_forces
from geosim.interface._testing import two_materials
from geosim.interface.broadphase import build_candidates

MATS = two_materials(beta=0.5, eta=0.3, friction_deg=30.0)
SEEDS = st.integers(0, 2**32 - 1)


def _bumpy(rng, n=3, size=1.0, bump=0.06):
    """Quads (split in four) and a few triangles on a bumpy sheet z ≈ 0."""
    xs = np.linspace(0, size, n + 1)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    nodes = np.column_stack([X.ravel(), Y.ravel(), bump * rng.uniform(-1, 1, X.size)])
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    quads = np.column_stack([a, a + n + 1, a + n + 2, a + 1])
    k = rng.integers(0, len(quads))  # cut one quad into two triangles instead
    tris = np.array([[quads[k, 0], quads[k, 1], quads[k, 2]], [quads[k, 0], quads[k, 2],
                                                                quads[k, 3]]])
    quads = np.delete(quads, k, axis=0)
    return nodes, build_facets(quads, tris, material=1)


def _spheres(rng, n_s, size=1.0):
    # bottoms 0–0.07 below z = 0 on a sheet with bumps of ±0.06: most spheres touch
    r = rng.uniform(0.08, 0.15, n_s)
    pos = np.column_stack([rng.uniform(0, size, (n_s, 2)), r - rng.uniform(0.0, 0.07, n_s)])
    vel = rng.normal(0, 0.5, (n_s, 3))
    ang = rng.normal(0, 5.0, (n_s, 3))
    return pos, vel, ang, r


def _call(nodes, fac, pos, vel, ang, r, node_v=None, n_steps=3, dt=1e-5):
    """A few steps at fixed geometry so shear and rolling history build up."""
    itf = Interface(fac, skin=0.02, with_rolling=True)
    n_s = len(r)
    fv = np.zeros_like(nodes) if node_v is None else node_v
    for _ in range(n_steps):
        f = np.zeros((n_s, 3))
        t = np.zeros((n_s, 3))
        nf = np.zeros_like(nodes)
        interface_forces(itf, nodes, fv, pos, vel, ang, r, np.zeros(n_s, np.int32),
                         np.ones(n_s, bool), MATS, dt, f, t, nf)
    return f, t, nf, itf


def _point_triangle_distance(p, a, b, c):
    """Distance from p to triangle abc: the plane if p projects inside, else the nearest
    of the three edges (clamped segment projections). Independent of the kernels' code."""
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n)
    q = p - np.dot(p - a, n) * n
    inside = all(np.dot(np.cross(v1 - v0, q - v0), n) >= 0
                 for v0, v1 in ((a, b), (b, c), (c, a)))
    if inside:
        return abs(np.dot(p - a, n))
    d = []
    for v0, v1 in ((a, b), (b, c), (c, a)):
        e = v1 - v0
        u = np.clip(np.dot(p - v0, e) / np.dot(e, e), 0.0, 1.0)
        d.append(np.linalg.norm(p - (v0 + u * e)))
    return min(d)


@settings(max_examples=40, deadline=None)
@given(SEEDS, st.integers(1, 40), st.floats(0.0, 0.2))
def test_broad_phase_equals_brute_force(seed, n_s, skin):
    # a candidate is a facet whose nearest point is within r + skin of the centre
    rng = np.random.default_rng(seed)
    n_f = int(rng.integers(1, 30))
    x = rng.uniform(-1, 1, (3 * n_f, 3)) * rng.uniform(0.05, 1.0)
    tri = np.arange(3 * n_f).reshape(n_f, 3)
    f_act = rng.random(n_f) < 0.8
    pos = rng.uniform(-1.2, 1.2, (n_s, 3))
    r = rng.uniform(0.01, 0.3, n_s)
    s_act = rng.random(n_s) < 0.9
    seg, cand = build_candidates(tri, x, f_act, pos, r, s_act, skin)
    for s in range(n_s):
        got = set(cand[seg[s]:seg[s + 1]].tolist())
        assert list(cand[seg[s]:seg[s + 1]]) == sorted(got)
        d = np.array([_point_triangle_distance(pos[s], *x[t]) for t in tri])
        reach = r[s] + skin
        sure = set(np.flatnonzero((d <= reach * (1 - 1e-9)) & f_act & s_act[s]).tolist())
        maybe = set(np.flatnonzero((d <= reach * (1 + 1e-9)) & f_act & s_act[s]).tolist())
        assert sure <= got <= maybe


@settings(max_examples=25, deadline=None)
@given(SEEDS, st.integers(1, 6))
def test_newton_third_law_and_moment_balance(seed, n_s):
    rng = np.random.default_rng(seed)
    nodes, fac = _bumpy(rng)
    pos, vel, ang, r = _spheres(rng, n_s)
    node_v = rng.normal(0, 0.3, nodes.shape)
    f, t, nf, itf = _call(nodes, fac, pos, vel, ang, r, node_v)
    # three random spheres can all miss the surface (seed 124193038): such a draw
    # shows nothing about the balance, so it is discarded, not passed
    assume(itf.n_contacts > 0)
    scale = max(1.0, np.abs(f).max())
    np.testing.assert_allclose(nf.sum(axis=0), -f.sum(axis=0), atol=1e-9 * scale)
    # moments about the origin: sphere forces at the centres plus torques, nodal forces
    m_s = np.cross(pos, f).sum(axis=0) + t.sum(axis=0)
    m_n = np.cross(nodes, nf).sum(axis=0)
    np.testing.assert_allclose(m_s + m_n, 0.0, atol=1e-9 * scale)


def _rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


@settings(max_examples=25, deadline=None)
@given(SEEDS, st.integers(1, 5))
def test_invariance_under_rigid_motion(seed, n_s):
    rng = np.random.default_rng(seed)
    nodes, fac = _bumpy(rng)
    pos, vel, ang, r = _spheres(rng, n_s)
    node_v = rng.normal(0, 0.3, nodes.shape)
    f, t, nf, _ = _call(nodes, fac, pos, vel, ang, r, node_v)
    Q = _rotation(rng)
    shift = rng.uniform(-100, 100, 3)
    nodes2 = nodes @ Q.T + shift
    # rebuild with the same connectivity (quads and triangles) in the moved frame
    fac2 = build_facets(fac.node_ids[fac.quads], _tri_faces(fac), material=1)
    f2, t2, nf2, _ = _call(nodes2, fac2, pos @ Q.T + shift, vel @ Q.T, ang @ Q.T, r,
                           node_v @ Q.T)
    scale = max(1.0, np.abs(f).max())
    np.testing.assert_allclose(f2, f @ Q.T, atol=1e-7 * scale)
    np.testing.assert_allclose(t2, t @ Q.T, atol=1e-7 * scale)
    np.testing.assert_allclose(nf2, nf @ Q.T, atol=1e-7 * scale)


def _tri_faces(fac):
    """The FE triangles of a facet set (those not cut from a quad)."""
    return fac.node_ids[fac.tri[fac.facet_quad < 0]]


@settings(max_examples=15, deadline=None)
@given(SEEDS, st.integers(2, 8))
def test_reordering_spheres_permutes_forces(seed, n_s):
    rng = np.random.default_rng(seed)
    nodes, fac = _bumpy(rng)
    pos, vel, ang, r = _spheres(rng, n_s)
    f, t, nf, _ = _call(nodes, fac, pos, vel, ang, r)
    p = rng.permutation(n_s)
    fac2 = build_facets(fac.node_ids[fac.quads], _tri_faces(fac), material=1)
    f2, t2, nf2, _ = _call(nodes, fac2, pos[p], vel[p], ang[p], r[p])
    np.testing.assert_array_equal(f2, f[p])
    np.testing.assert_array_equal(t2, t[p])
    np.testing.assert_allclose(nf2, nf, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(nf).max()))
