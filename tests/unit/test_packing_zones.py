"""The DE zone of a tunnel scene: box minus the tunnel core, graded sub-zones, the
``geosim pack`` function, and the packing file with its cache."""

from __future__ import annotations

import numpy as np
import pytest

from geosim.errors import ConfigError
from geosim.packing.commands import pack_command
from geosim.packing.flip import OVERLAP_TOL
from geosim.packing.io import read_packing
from geosim.packing.zones import ShellRegion, check_thickness, region_of
from geosim.scene.load import load_scene

# tunnel_quick's porosity 0.40 is below what a 300-sphere walled sample can reach (its
# wall layers alone add ~0.06); 0.45 keeps the test small. Its fine class's radius spread
# 0.3 in so small a sample leaves the zone at 0.562 (wall layers of spheres up to 1.3 r̄),
# 0.2 at 0.517: the test keeps 0.2, the case its bound below was set for.
QUICK = ("de_zone.porosity=0.45", "de_zone.subzones[0].radius_spread=0.2")
GRADED = ("de_zone.porosity=0.47",
    "de_zone.z=[-10.0,-6.0]",
    'de_zone.subzones=[{name="fine",z=[-10.0,-8.0],radius_mean=0.1,radius_spread=0.2},'
    '{name="coarse",z=[-8.0,-6.0],radius_mean=0.2,radius_spread=0.2}]',
)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("pack") / "packing.nc"
    summary = pack_command("workflows/tunnel_quick.toml", out, QUICK, sample_spheres=300,
                           cache_dir=out.parent / ".packing-cache",
                           relax_steps=200)
    return summary, out


def test_pack_quick_zone(quick):
    summary, out = quick
    scene = load_scene("workflows/tunnel_quick.toml", QUICK)
    pk = read_packing(out)
    assert summary["n_spheres"] == pk.n
    assert 1000 < pk.n < 4000  # ~2k spheres of r = 0.15 m in the 6 x 2 x 5 m box
    # every sphere wholly in the box and outside the tunnel core
    reg = region_of(scene)
    assert np.all(reg.contains(pk.position, pk.radius))
    rho = np.hypot(pk.position[:, 0], pk.position[:, 2] + scene.tunnel.axis_depth)
    assert np.all(rho - (1 - OVERLAP_TOL) * pk.radius >= scene.tunnel.diameter / 2)
    assert pk.attrs["max_overlap"] < 0.005
    # trimming loosens the zone only through its boundary layer
    assert abs(summary["porosity"] - 0.45) < 0.08
    assert summary["coordination"] > 3.0
    for key in ("porosity", "coordination", "time_s", "n_spheres"):
        assert np.isfinite(summary[key])


def test_pack_is_cached(quick, tmp_path):
    summary, out = quick
    again = pack_command("workflows/tunnel_quick.toml", tmp_path / "p.nc", QUICK,
                         cache_dir=out.parent / ".packing-cache", sample_spheres=300,
                         relax_steps=200)
    assert again["cache_hit"] and not summary["cache_hit"]
    assert again["n_spheres"] == summary["n_spheres"]
    np.testing.assert_array_equal(read_packing(tmp_path / "p.nc").position,
                                  read_packing(out).position)


def test_graded_zone_has_a_clean_transition(tmp_path):
    summary = pack_command("workflows/tunnel_quick.toml", tmp_path / "g.nc", GRADED,
                           sample_spheres=200, relax_steps=0)
    pk = read_packing(tmp_path / "g.nc")
    fine, coarse = pk.subzone == 0, pk.subzone == 1
    assert fine.any() and coarse.any()
    f = 1 - OVERLAP_TOL
    assert np.all(pk.position[fine, 2] + f * pk.radius[fine] <= -8.0)
    assert np.all(pk.position[coarse, 2] - f * pk.radius[coarse] >= -8.0)
    assert np.all(np.abs(pk.radius[fine] / 0.1 - 1) <= 0.2 + 1e-12)
    assert np.all(np.abs(pk.radius[coarse] / 0.2 - 1) <= 0.2 + 1e-12)
    # both classes touch the transition plane (their blocks are aligned on it)
    gap_f = -8.0 - (pk.position[fine, 2] + pk.radius[fine])
    gap_c = pk.position[coarse, 2] - pk.radius[coarse] + 8.0
    assert gap_f.min() < 0.01 * 0.1 and gap_c.min() < 0.01 * 0.2
    assert [c["name"] for c in summary["per_class"]] == ["fine", "coarse"]


def test_zone_thinner_than_its_spheres_is_refused():
    with pytest.raises(ConfigError, match=r"subzones\[0\]\.z.*thinner|thinner.*subzones"):
        load_scene("workflows/tunnel_quick.toml",
                   ('de_zone.subzones=[{name="c",z=[-10.0,-9.9],radius_mean=0.15},'
                    '{name="d",z=[-9.9,-5.0],radius_mean=0.15}]',))
    shell = ShellRegion(2.0, 0.25, (-60.0, 60.0), (9.0, 11.0), -10.0)
    with pytest.raises(ConfigError, match="thickness.*thinner|thinner.*thickness"):
        check_thickness(shell, 0.15)
    check_thickness(shell, 0.12)  # 0.24 m spheres fit in 0.25 m


def _deficit(pk, axis, a, b, bulk, lo, hi, dz=0.01):
    """Missing solid per unit area over ``a < x_axis < b``: ``∫ (n(x) − n_bulk(x)) dx``, m."""
    from geosim.packing.relax import slab_profile

    x = np.arange(a, b - 0.5 * dz, dz) + 0.5 * dz
    return float(np.sum((slab_profile(pk, axis, x, dz, lo, hi) - bulk(x)) * dz))


def test_graded_transition_is_no_looser_than_a_cut_face():
    # Fine (r = 0.1 m) below z = 0, coarse (0.2 m) above, 500-sphere samples at n = 0.44
    # (0.43 no longer compacts on the current machine: seed 1 jams at 0.4341), 20 kPa,
    # relaxed 200 steps. The class boundary is a block face of both tilings: each class
    # meets it as its sample met a wall. docs/packing.md, "Graded transition".
    from geosim.packing.relax import box_porosity
    from geosim.packing.sample import SampleSpec, make_sample
    from geosim.packing.zones import BoxRegion, ZoneClass, fill_region

    fine = make_sample(SampleSpec(500, 0.1, 0.2, 0.44, stress=20e3, seed=1))
    coarse = make_sample(SampleSpec(500, 0.2, 0.2, 0.44, stress=20e3, seed=2))
    X = 4.0
    classes = [ZoneClass("fine", 0.1, 0.2, (-2.0, 0.0), 0.0),
               ZoneClass("coarse", 0.2, 0.2, (0.0, 2.0), 0.0)]
    relax_with = dict(kn=0.75e9, ks_kn=0.02, friction=35.0, density=3070.0, max_steps=200)
    region = BoxRegion((0.0, 0.0, -2.0), (X, X, 2.0))
    # away from the zone's x, y faces; bulk of each class away from the transition
    lo, hi = np.array([0.6, 0.6, -2.0]), np.array([X - 0.6, X - 0.6, 2.0])
    # layers of the fine class at its cut face x = X and its aligned face x = 0
    flo, fhi = np.array([0.0, 0.6, -1.6]), np.array([X, X - 0.6, -0.4])

    def solid(pk, axis, a, b, lo, hi):
        """Solid volume per unit area over a < x_axis < b (m)."""
        lo, hi = lo.copy(), hi.copy()
        lo[axis], hi[axis] = a, b
        return (1 - box_porosity(pk, lo, hi)) * (b - a)

    layers = {}
    for seams in (False, True):
        pk = fill_region(region, classes, [fine, coarse], relax_with, seams=seams)
        layers[seams] = (solid(pk, 2, -0.8, 0.8, lo, hi), solid(pk, 0, X - 0.8, X, flo, fhi),
                         solid(pk, 0, 0.0, 0.8, flo, fhi))
    n_fine = box_porosity(pk, np.array([0.6, 0.6, -1.4]), np.array([X - 0.6, X - 0.6, -0.6]))
    n_coarse = box_porosity(pk, np.array([0.6, 0.6, 0.6]), np.array([X - 0.6, X - 0.6, 1.4]))
    transition = _deficit(pk, 2, -0.8, 0.8, lambda z: np.where(z < 0, n_fine, n_coarse),
                          lo, hi)
    # a cut face of the fine class (x = X is not a block face), for scale
    cut = _deficit(pk, 0, X - 0.8, X, lambda x: n_fine, flo, fhi)
    print(f"bulk fine {n_fine:.4f} coarse {n_coarse:.4f}; deficit (fine diameters): "
          f"transition {transition / 0.2:.3f}, cut face {cut / 0.2:.3f}; solid (m) across "
          f"the transition, the cut face, the aligned face: without seam spheres "
          f"{layers[False]}, with {layers[True]}")
    # measured: transition 0.20 fine diameters, a cut face 0.20 (seed pair 2/3: 0.19,
    # 0.25); without the seam spheres 0.145, 0.22 against a looser bulk. A sample with
    # spheres centred on its faces, trimmed off at the transition: 0.56..0.60.
    assert transition <= 0.3 * 0.2
    assert transition <= 1.2 * cut
    # the seam spheres add solid to every layer: at the class boundary and the aligned
    # face they straddle the plane and are trimmed, the walled layer stays as it was
    assert all(a >= b for a, b in zip(layers[True], layers[False], strict=True)), layers
