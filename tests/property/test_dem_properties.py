"""Properties of the DE neighbour search and force loop (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import geosim.dem as dem
from geosim.dem.state import DEState

MATS = dem.make_materials([1e7, 3e7], [0.3, 0.5], [25.0, 35.0], 2000.0,
                          rolling_stiffness=[0.5, 1.0], rolling_plastic=[0.2, 0.4])


def _random_state(seed, n, ratio, box=1.0):
    rng = np.random.default_rng(seed)
    r_min = 0.05
    radius = r_min * np.where(rng.random(n) < 0.2, ratio, 1.0) * (1 + 0.2 * rng.random(n))
    pos = rng.random((n, 3)) * box
    return dem.make_state(pos, radius, MATS, material=rng.integers(0, 2, n),
                          vel=rng.normal(size=(n, 3)), angvel=rng.normal(size=(n, 3)) * 10)


def _brute_pairs(state: DEState, skin: float) -> set:
    out = set()
    for i in range(state.n):
        for j in range(i + 1, state.n):
            if state.active[i] and state.active[j]:
                d = np.linalg.norm(state.pos[i] - state.pos[j])
                if d < state.radius[i] + state.radius[j] + skin:
                    out.add((state.ids[i], state.ids[j]) if state.ids[i] < state.ids[j]
                            else (state.ids[j], state.ids[i]))
    return out


def _list_pairs(state: DEState, nl) -> set:
    out = set()
    for i, j in zip(nl.pair_i, nl.pair_j, strict=True):
        a, b = state.ids[i], state.ids[j]
        out.add((min(a, b), max(a, b)))
    return out


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 80), ratio=st.sampled_from([1.0, 3.0, 10.0]),
       skin=st.floats(0.001, 0.05), n_off=st.integers(0, 5))
def test_cell_list_equals_brute_force(seed, n, ratio, skin, n_off):
    state = _random_state(seed, n, ratio)
    state.active[: min(n_off, n - 1)] = False
    nl = dem.NeighbourList(skin, sort_every=1)
    nl.build(state)
    assert nl.n_pairs == len(_list_pairs(state, nl))  # no duplicates
    assert _list_pairs(state, nl) == _brute_pairs(state, skin)


def _forces(state, nl=None, dt=1e-5, trapezoidal=False):
    nl = nl or dem.NeighbourList(0.01, with_rolling=True, sort_every=0)
    nl.build(state)
    state.force[:] = 0
    state.torque[:] = 0
    dem.add_sphere_forces(state, MATS, nl, dt, trapezoidal=trapezoidal)
    return state.force.copy(), state.torque.copy()


def _dense_state(seed, n=40):
    rng = np.random.default_rng(seed)
    pos = rng.random((n, 3)) * 0.25
    return dem.make_state(pos, 0.05 * (1 + 0.2 * rng.random(n)), MATS,
                          material=rng.integers(0, 2, n), vel=rng.normal(size=(n, 3)),
                          angvel=rng.normal(size=(n, 3)) * 10)


@pytest.mark.parametrize("trapezoidal", [False, True], ids=["default", "trapezoidal"])
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_newton_third_law_and_angular_momentum(trapezoidal, seed):
    """Σ f = 0 and Σ (x × f + M) = 0 to round-off (eq. 13 with the mid-overlap point)."""
    s = _dense_state(seed)
    f, t = _forces(s, trapezoidal=trapezoidal)
    scale = np.abs(f).max()
    assert scale > 0
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * scale * s.n
    ang = np.cross(s.pos, f).sum(axis=0) + t.sum(axis=0)
    assert np.abs(ang).max() < 1e-12 * scale * s.n


def _rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


@pytest.mark.parametrize("trapezoidal", [False, True], ids=["default", "trapezoidal"])
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_forces_invariant_under_translation_rotation_reordering(trapezoidal, seed):
    rng = np.random.default_rng(seed + 1)
    s = _dense_state(seed)
    f0, t0 = _forces(s, trapezoidal=trapezoidal)
    scale = np.abs(f0).max()
    tscale = np.abs(t0).max()
    # translation
    s1 = _dense_state(seed)
    s1.pos += rng.normal(size=3) * 10
    f1, t1 = _forces(s1, trapezoidal=trapezoidal)
    assert np.abs(f1 - f0).max() < 1e-9 * scale
    assert np.abs(t1 - t0).max() < 1e-9 * tscale
    # rotation: forces, torques and velocities are vectors (angular velocity a pseudovector)
    q = _rotation(rng)
    s2 = _dense_state(seed)
    s2.pos[:] = s2.pos @ q.T
    s2.vel[:] = s2.vel @ q.T
    s2.angvel[:] = s2.angvel @ q.T
    f2, t2 = _forces(s2, trapezoidal=trapezoidal)
    assert np.abs(f2 - f0 @ q.T).max() < 1e-9 * scale
    assert np.abs(t2 - t0 @ q.T).max() < 1e-9 * tscale
    # reordering
    perm = rng.permutation(s.n)
    s3 = _dense_state(seed)
    s3.permute(perm)
    f3, t3 = _forces(s3, trapezoidal=trapezoidal)
    assert np.abs(f3 - f0[perm]).max() < 1e-9 * scale
    assert np.abs(t3 - t0[perm]).max() < 1e-9 * tscale


def _moving_box_with_list():
    """3000 spheres in a 2 × 0.6 × 0.6 m box, moving and spinning at random, and their
    neighbour list (rolling history on), built: several chunks of pairs."""
    rng = np.random.default_rng(3)
    n = 3000
    pos = rng.random((n, 3)) * np.array([2.0, 0.6, 0.6])
    s = dem.make_state(pos, 0.03 * (1 + 0.2 * rng.random(n)), MATS,
                       vel=rng.normal(size=(n, 3)), angvel=rng.normal(size=(n, 3)))
    nl = dem.NeighbourList(0.005, with_rolling=True)
    nl.build(s)
    return s, nl


@pytest.mark.parametrize("trapezoidal", [False, True], ids=["default", "trapezoidal"])
def test_serial_and_parallel_kernels_agree_bitwise(trapezoidal):
    s, nl = _moving_box_with_list()
    assert nl.n_chunks >= 6
    hs, hr = nl.hist_s.copy(), nl.hist_r.copy()
    dem.add_sphere_forces(s, MATS, nl, 1e-5, parallel=False, trapezoidal=trapezoidal)
    f_ser, t_ser = s.force.copy(), s.torque.copy()
    s.force[:] = 0
    s.torque[:] = 0
    nl.hist_s[:] = hs
    nl.hist_r[:] = hr
    dem.add_sphere_forces(s, MATS, nl, 1e-5, parallel=True, trapezoidal=trapezoidal)
    assert np.array_equal(f_ser, s.force)
    assert np.array_equal(t_ser, s.torque)


def _walled_run(parallel, fused, steps=40, trapezoidal=False):
    """A settling box of 3000 spheres (two materials, rolling), stepped by the fused loop
    (``DESolver.step``) or by its pieces one step at a time; returns the solver and (for
    the pieces) the most leftover pairs of a build, 0 for the fused loop."""
    rng = np.random.default_rng(5)
    n = 3000
    box = np.array([2.0, 0.5, 0.5])
    pos = 0.04 + rng.random((n, 3)) * (box - 0.08)
    s = dem.make_state(pos, 0.03 * (1 + 0.2 * rng.random(n)), MATS,
                       material=rng.integers(0, 2, n), vel=rng.normal(size=(n, 3)) * 0.1,
                       angvel=rng.normal(size=(n, 3)))
    walls = dem.box_walls([0, 0, 0], box, top=False)
    sol = dem.DESolver(s, MATS, walls, dt=2e-5, skin=0.003, parallel=parallel,
                       trapezoidal=trapezoidal)
    n_left = 0
    if fused:
        sol.step(steps)
    else:
        for _ in range(steps):
            sol.update_neighbours()
            n_left = max(n_left, int(sol.nl.chunk_pair_start[1]))
            sol.compute_forces()
            sol.advance()
    return sol, n_left


@pytest.mark.parametrize("trapezoidal", [False, True], ids=["default", "trapezoidal"])
def test_fused_loop_equals_its_pieces_bitwise(trapezoidal):
    """``DESolver.step`` integrates each chunk inside the force loop, once the pairs that
    write to it are done; every sum must still run in the order of ``compute_forces`` +
    ``advance``, serial or parallel, walls included."""
    ref, n_left = _walled_run(parallel=False, fused=False, trapezoidal=trapezoidal)
    nl = ref.nl
    assert nl.n_chunks >= 6 and n_left > 0 and nl.n_wc > 0 and nl.n_builds > 1
    for parallel in (False, True):
        sol, _ = _walled_run(parallel=parallel, fused=True, trapezoidal=trapezoidal)
        assert sol.nl.n_builds == nl.n_builds
        for name in ("pos", "vel", "angvel"):
            assert np.array_equal(getattr(sol.state, name), getattr(ref.state, name)), name
        assert np.array_equal(sol.nl.hist_s, nl.hist_s)
        assert np.array_equal(sol.nl.hist_r, nl.hist_r)
        assert np.array_equal(sol.nl.wall_hist_s, nl.wall_hist_s)
        assert np.array_equal(sol.walls.out_force, ref.walls.out_force)


def test_history_survives_rebuild_and_spatial_sort():
    """Shear forces of persisting pairs are carried across a rebuild that reorders spheres."""
    s = _dense_state(7, n=60)
    nl = dem.NeighbourList(0.01, with_rolling=True, sort_every=0)  # first build: no sort
    nl.build(s)
    dem.add_sphere_forces(s, MATS, nl, 1e-4)
    before = {}
    for p in range(nl.n_pairs):
        before[(s.ids[nl.pair_i[p]], s.ids[nl.pair_j[p]])] = (nl.hist_s[p].copy(),
                                                              nl.hist_r[p].copy())
    nl.sort_every = 1
    nl.invalidate()
    nl.build(s)  # sorts spatially: a real permutation
    assert nl.last_perm is not None
    assert not np.array_equal(nl.last_perm, np.arange(s.n))
    n_checked = 0
    for p in range(nl.n_pairs):
        a, b = s.ids[nl.pair_i[p]], s.ids[nl.pair_j[p]]
        if (a, b) in before:
            hs, hr = before[(a, b)]
        else:
            hs, hr = (-x for x in before[(b, a)])
        assert np.array_equal(nl.hist_s[p], hs)
        assert np.array_equal(nl.hist_r[p], hr)
        n_checked += bool(np.any(hs != 0))
    assert n_checked > 10


def test_list_pickled_in_canonical_order_still_steps_and_keeps_its_history():
    """A neighbour list pickled before pairs were stored in force-loop order (pairs sorted
    by owner and partner, no ``pair_slot``, a ``leftover`` index) is read as one chunk of
    leftover pairs: its forces are those of the current layout up to round-off, and its
    next update rebuilds it with the history carried over."""
    import pickle

    s, nl = _moving_box_with_list()
    dem.add_sphere_forces(s, MATS, nl, 1e-5)  # some history
    assert nl.n_chunks >= 6 and np.abs(nl.hist_s).max() > 0
    old = pickle.loads(pickle.dumps(nl))
    canon = nl.pair_slot.astype(np.int64)  # old layout: canonical order
    st = dict(old.__dict__)
    for k in ("pair_i", "pair_j", "hist_s", "hist_r"):
        st[k] = st[k][canon].copy()
    for k in ("pair_slot", "chunk_sphere_start", "chunk_wall_start"):
        del st[k]
    st["chunk_pair_start"] = np.zeros(nl.n_chunks + 1, np.int64)
    st["leftover"] = np.zeros(0, np.int64)
    legacy = dem.NeighbourList.__new__(dem.NeighbourList)
    legacy.__setstate__(st)
    s.force[:] = 0
    s.torque[:] = 0
    hs, hr = nl.hist_s.copy(), nl.hist_r.copy()
    dem.add_sphere_forces(s, MATS, nl, 1e-5, parallel=True)
    f_new = s.force.copy()
    s.force[:] = 0
    s.torque[:] = 0
    dem.add_sphere_forces(s, MATS, legacy, 1e-5, parallel=True)
    scale = np.abs(f_new).max()
    assert np.abs(s.force - f_new).max() < 1e-12 * scale
    assert np.allclose(legacy.hist_s, nl.hist_s[canon], rtol=1e-12, atol=1e-12 * scale)
    # the next update rebuilds it in force-loop order with the history carried over
    nl.hist_s[:] = hs
    nl.hist_r[:] = hr
    legacy.hist_s[:] = hs[canon]
    legacy.hist_r[:] = hr[canon]
    assert legacy.update(s) and legacy.n_chunks == nl.n_chunks
    nl.invalidate()
    nl.update(s)
    for k in ("pair_i", "pair_j", "pair_slot", "chunk_pair_start", "hist_s", "hist_r"):
        assert np.array_equal(getattr(legacy, k), getattr(nl, k)), k
