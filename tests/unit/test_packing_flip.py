"""Flipping: the 2L block is mirror-symmetric, tiled copies match at every seam, trimming
keeps only whole spheres in the zone, and the flipped packing keeps the sample's porosity,
coordination and overlaps."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from geosim.packing.flip import OVERLAP_TOL, block_box, flip_box, mirror_block, tile, trim_box
from geosim.packing.relax import (
    box_porosity,
    coordination,
    max_overlap,
    relax,
    slab_profile,
)
from geosim.packing.sample import SampleSpec, make_sample
from geosim.packing.zones import TunnelBoxRegion

SPEC = SampleSpec(n_spheres=1000, radius_mean=0.05, radius_spread=0.2, porosity=0.43, seed=5)


@pytest.fixture(scope="module")
def sample():
    return make_sample(SPEC)


@pytest.fixture(scope="module")
def tiled(sample):
    """Four blocks along x, one along y and z: seams at x = L, 2L, ..., 7L."""
    L = sample.edge
    return flip_box(sample, np.zeros(3), np.array([8 * L, 2 * L, 2 * L])), L


def _same_set(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    d, _ = cKDTree(b).query(a)
    return a.shape == b.shape and float(d.max()) < tol


def test_block_is_mirror_symmetric_about_its_mid_planes(sample):
    p, r, octant = mirror_block(sample.position, sample.radius, sample.edge)
    L = sample.edge
    assert p.shape == (8 * sample.n, 3) and np.all((octant >= 0) & (octant < 8))
    for ax in range(3):
        q = p.copy()
        q[:, ax] = 2 * L - q[:, ax]
        assert _same_set(q, p, 1e-9 * L)
    # a reflected octant is a true reflection of the sample, not a translated copy
    q = p[octant == 4]
    np.testing.assert_allclose(q[:, 0], 2 * L - sample.position[:, 0])
    assert not _same_set(sample.position + [L, 0, 0], q, 1e-3 * L)


def test_tiled_packing_is_symmetric_about_every_seam(tiled):
    pk, L = tiled
    for m in range(1, 8):
        x = pk.position[:, 0]
        # spheres whose mirror image is also in the box; seam spheres centred on the next
        # seams (exactly L away, where rounding would decide) are left out
        near = np.abs(x - m * L) < 0.999 * L
        q = pk.position[near].copy()
        q[:, 0] = 2 * m * L - q[:, 0]
        assert _same_set(q, pk.position[near], 1e-9 * L), f"seam x = {m}L"


def test_seams_match_without_overlap_and_keep_the_coordination(sample, tiled):
    pk, L = tiled
    # every sphere of every copy is kept, and the seam spheres come on top
    walled = flip_box(sample, np.zeros(3), np.array([8 * L, 2 * L, 2 * L]), seams=False)
    assert walled.n == 32 * sample.n
    assert pk.n > walled.n
    assert _same_set(walled.position, pk.position[cKDTree(pk.position).query(
        walled.position)[1]], 1e-9 * L)
    assert max_overlap(pk.position, pk.radius) <= max(sample.max_overlap, 1e-12) * 1.0001
    assert max_overlap(pk.position, pk.radius) < 0.005
    # inside the tiled box a wall contact of the sample is a contact with the image
    z_in = coordination(pk, region=(np.array([L, 0.5 * L, 0.5 * L]),
                                    np.array([7 * L, 1.5 * L, 1.5 * L])))
    assert abs(z_in - sample.coordination) <= 0.05 * sample.coordination


def _profiles(sample, tiled):
    pk, L = tiled
    lo, hi = np.zeros(3), np.array([8 * L, 2 * L, 2 * L])
    bulk = box_porosity(pk, lo, hi)
    # slabs two mean diameters thick, centred on the seams and mid-way between them
    w = 4 * SPEC.radius_mean
    seams = slab_profile(pk, 0, np.arange(1, 8) * L, w, lo, hi)
    between = slab_profile(pk, 0, (np.arange(1, 7) + 0.5) * L, w, lo, hi)
    return bulk, seams, between


def test_porosity_and_seam_profile(sample, tiled):
    bulk, seams, between = _profiles(sample, tiled)
    # the sample as flipped: its spheres and its seam spheres; the box's faces are block
    # faces, where the seam spheres straddle and are trimmed, so the box is a little looser
    assert 0 <= bulk - sample.flip_porosity <= 0.01
    assert sample.flip_porosity < sample.porosity  # the seam spheres fill the wall layers
    assert np.all(np.abs(between - bulk) <= 0.03), between
    # the walled sample alone: a seam is a mirror plane, like a wall no sphere centre lies
    # within a radius of it, and the 2-diameter slab on it is looser (+0.031..+0.032 here)
    walled = flip_box(sample, np.zeros(3), np.array([8 * tiled[1], 2 * tiled[1],
                                                     2 * tiled[1]]), seams=False)
    bulk0, seams0, _ = _profiles(sample, (walled, tiled[1]))
    assert bulk0 == pytest.approx(sample.porosity, abs=1e-9)
    assert np.all(seams0 - bulk0 > 0.02), seams0


def test_seam_profile_within_issue_target(sample, tiled):
    # with the seam spheres (measured +0.013..+0.018 on this sample)
    bulk, seams, _ = _profiles(sample, tiled)
    assert np.all(np.abs(seams - bulk) <= 0.02), seams


def test_seam_spheres_fit_their_holes(sample):
    from geosim.packing.seams import mirror_images, seam_spheres

    L = sample.edge
    p, r = sample.seam_set()
    assert r.size > 0.05 * sample.n
    lo, hi = SPEC.radius_mean * (1 - SPEC.radius_spread), SPEC.radius_mean * (
        1 + SPEC.radius_spread)
    assert np.all((r >= lo) & (r <= hi))
    on = (p == 0.0) | (p == L)
    assert np.all(on.any(axis=1))
    # off its face planes a centre is at least its radius from every other face plane
    gap = np.where(on, np.inf, np.minimum(p, L - p)).min(axis=1)
    assert np.all(gap >= r * (1 - 1e-9))
    # no overlap with the sample, its images or one another (they stop 1e-9 r short)
    allp = mirror_images(np.concatenate([sample.position, p]), L).reshape(-1, 3)
    allr = np.tile(np.concatenate([sample.radius, r]), 27)
    allp, idx = np.unique(np.round(allp / L, 12), axis=0, return_index=True)
    pk_p, pk_r = allp * L, allr[idx]
    near = np.all((pk_p > -0.5 * L) & (pk_p < 1.5 * L), axis=1)
    assert max_overlap(pk_p[near], pk_r[near]) <= sample.max_overlap * 1.0001
    # deterministic
    q, s = seam_spheres(sample.position, sample.radius, L, lo, hi)
    np.testing.assert_array_equal(q, p)
    np.testing.assert_array_equal(s, r)


def test_block_with_seam_spheres_is_mirror_symmetric(sample):
    p, r = sample.flip_set()
    bp, br, _ = mirror_block(p, r, sample.edge)
    L = sample.edge
    n_seam = r.size - sample.n
    assert sample.n * 8 < bp.shape[0] < 8 * (sample.n + n_seam)  # one copy per image
    # the block's lower faces carry the seam spheres that its upper faces share with the
    # next block: symmetric about the mid-planes once those are taken on both sides
    shifts = [np.array(s, bool) for s in np.ndindex(2, 2, 2)]
    full = np.concatenate([bp[np.all(bp[:, s] == 0.0, axis=1)] + 2 * L * s
                           for s in shifts])
    for ax in range(3):
        q = full.copy()
        q[:, ax] = 2 * L - q[:, ax]
        assert _same_set(q, full, 1e-9 * L)
    assert max_overlap(bp, br) <= sample.max_overlap * 1.0001


def test_tiling_of_whole_blocks_keeps_every_centre_in_its_box(sample):
    # tunnel_quick's coarse class: one block per axis, whose hi face y = 9 + 2L rounds to
    # a hair past the block (found as 1058 extra spheres, pushed in by the relaxation's
    # walls to 19 % overlap)
    edge = 3.00533989178054
    position = sample.position * (edge / sample.edge)
    radius = sample.radius * (edge / sample.edge)
    origin = np.array([-3.0, 9.0, -4.0])
    lo, hi = block_box(edge, origin, origin + np.array([6.0, 2.0, 4.0]), origin)
    np.testing.assert_allclose(hi - lo, np.full(3, 2 * edge))
    p, r = tile(position, radius, edge, lo, hi, origin)
    assert p.shape[0] == 8 * sample.n
    assert np.all((p >= lo) & (p <= hi))


def test_trim_keeps_no_sphere_outside_the_zone(sample):
    L = sample.edge
    lo = np.array([0.3 * L, -0.7 * L, 0.1 * L])
    hi = lo + np.array([3.3 * L, 2.45 * L, 1.9 * L])
    p, r = tile(*sample.flip_set(), L, lo, hi, origin=np.zeros(3))
    keep = trim_box(p, r, lo, hi)
    inside = p[keep]
    rk = r[keep][:, None]
    assert np.all(inside - (1 - OVERLAP_TOL) * rk >= lo - 1e-12)
    assert np.all(inside + (1 - OVERLAP_TOL) * rk <= hi + 1e-12)
    # and it drops only spheres that do cross the boundary
    dropped = p[~keep]
    rd = r[~keep][:, None]
    crosses = np.any((dropped - (1 - OVERLAP_TOL) * rd < lo) | (dropped + (1 - OVERLAP_TOL) * rd > hi),
                     axis=1)
    assert np.all(crosses)
    # trimming removes nothing from the interior: there the porosity is the tiling's
    from geosim.packing.flip import Packing

    m = 6 * SPEC.radius_mean
    core = (lo + m, hi - m)
    trimmed = box_porosity(Packing(inside, r[keep], 0), *core)
    untrimmed = box_porosity(Packing(p, r, 0), *core)
    assert trimmed == pytest.approx(untrimmed, abs=1e-12)
    assert abs(untrimmed - sample.flip_porosity) <= 0.02


def test_tunnel_core_trim(sample):
    L = sample.edge
    reg = TunnelBoxRegion((-1.5 * L, 0.0, -3 * L), (1.5 * L, L, 0.0), tunnel_radius=L,
                          axis_z=-2 * L)
    lo, hi = reg.bounds()
    p, r = tile(sample.position, sample.radius, L, lo, hi)
    keep = reg.contains(p, r)
    rho = np.hypot(p[keep, 0], p[keep, 2] + 2 * L)
    assert np.all(rho - (1 - OVERLAP_TOL) * r[keep] >= L - 1e-12)
    assert np.count_nonzero(keep) > 0


def test_relaxation_keeps_overlaps_small_and_structure(sample):
    L = sample.edge
    lo = np.zeros(3)
    hi = np.array([3.4 * L, 1.5 * L, 2 * L])  # not a whole number of blocks
    blo, bhi = block_box(L, lo, hi)
    np.testing.assert_allclose(bhi - blo, [4 * L, 2 * L, 2 * L])
    pk = flip_box(sample, blo, bhi)
    out, rep = relax(pk, SPEC.kn, SPEC.ks_kn, SPEC.friction, SPEC.density, max_steps=300,
                     box=(blo, bhi))
    assert rep.max_overlap_after < 0.005
    moved = np.linalg.norm(out.position - pk.position, axis=1)
    assert np.quantile(moved, 0.99) < 0.01 * SPEC.radius_mean  # seams were in equilibrium
    z = coordination(out, region=(blo + 0.5 * L, bhi - 0.5 * L))
    assert abs(z - sample.coordination) <= 0.05 * sample.coordination
    trimmed = out.select(trim_box(out.position, out.radius, lo, hi))
    assert 0 < trimmed.n < out.n
    core = (lo + 0.5 * L, hi - 0.5 * L)
    assert abs(coordination(trimmed, region=core) - sample.coordination) \
        <= 0.05 * sample.coordination


def test_relaxation_sorted_in_space_gives_the_same_packing_back(sample, monkeypatch):
    """The spatial sort of large tilings is only an order of work: the same spheres in the
    same order, the same positions to rounding, and the overlaps of the report are those
    measured independently on the packing before and after."""
    import importlib

    relax_module = importlib.import_module("geosim.packing.relax")  # the package exports relax()
    L = sample.edge
    blo, bhi = block_box(L, np.zeros(3), np.array([4 * L, 2 * L, 2 * L]))
    pk = flip_box(sample, blo, bhi)
    args = (SPEC.kn, SPEC.ks_kn, SPEC.friction, SPEC.density)
    plain, rep = relax(pk, *args, max_steps=100, box=(blo, bhi))
    monkeypatch.setattr(relax_module, "SORT_FROM", 0)
    sorted_, rep_sorted = relax(pk, *args, max_steps=100, box=(blo, bhi))
    np.testing.assert_array_equal(sorted_.radius, plain.radius)
    moved = np.linalg.norm(plain.position - pk.position, axis=1).max()
    assert moved > 0.0
    assert np.abs(sorted_.position - plain.position).max() < 1e-9 * L
    assert rep.max_overlap_before == max_overlap(pk.position, pk.radius)
    assert rep.max_overlap_after == max_overlap(plain.position, plain.radius)
    assert rep_sorted.max_overlap_after == pytest.approx(rep.max_overlap_after, rel=1e-6)
