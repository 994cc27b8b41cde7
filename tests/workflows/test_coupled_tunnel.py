"""The coupled tunnel (the paper's section 5) to equilibrium: every stage converges.

tunnel_quick with one void radius: the spheres settle and carry the ground above the
tunnel as the K0 field does, the staged release reaches the 1 % volume loss, the lining is
installed, and a void above the crown is removed; each stage must reach equilibrium (FE
out-of-balance 1e-4, DE unbalanced force 1e-2, kinetic energy 1e-6 of its peak).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from geosim.scene.load import load_scene
from geosim.stages.run import run_scene


@pytest.fixture(scope="module")
def coupled(tmp_path_factory):
    out = tmp_path_factory.mktemp("coupled")
    scene = load_scene("tunnel_quick", ["stages[3].radii=[1.5]"])
    summary = run_scene(scene, out, say=lambda *_: None)
    return summary, xr.open_dataset(out / "results.nc"), out


def test_every_coupled_stage_reaches_equilibrium(coupled):
    summary, ds, out = coupled
    assert list(ds.stage.values) == ["initial", "excavate", "line", "void_1.5"]
    assert ds.stage_converged.values.all(), summary["stages_run"]
    assert (ds.stage_unbalanced_force.values < 1e-4).all()
    assert not summary["stopped"]
    assert json.loads((out / "summary.json").read_text())["stages_run"][3]["spheres_removed"] > 100


def test_de_zone_continues_the_k0_field(coupled):
    summary, _, _ = coupled
    init = summary["stages_run"][0]
    # horizontal stress as the field's (measured 30.0 against 28.1 kPa); the vertical one
    # lower (49.9 against 72.1 kPa: the zone is lighter, its layers along the facets loose,
    # docs/validation.md)
    assert abs(init["de_sigma_h_Pa"] / init["k0_sigma_h_Pa"] - 1) < 0.25
    assert 0.4 < init["de_sigma_v_over_k0_field"] < 1.1
    # the column on the crown carries more than its overburden, the zone having settled onto
    # a still FE core (measured 114 % here and 121 % at paper scale, 96.6 % with a core of
    # spheres, docs/validation.md "Above the crown"); past 130 % the physics has changed
    assert 0.9 < init["de_sigma_v_crown_over_overburden"] < 1.3


def test_relaxation_reaches_the_volume_loss(coupled):
    summary, _, _ = coupled
    exc = summary["stages_run"][1]
    assert 0.97 * 0.01 <= exc["volume_loss_reached"] < 1.1 * 0.01


def test_void_removes_the_spheres_and_keeps_the_lining_loaded(coupled):
    _, ds, _ = coupled
    active = ds.particle_active.sum("particle").values
    assert active[-1] < active[2]
    for var in ("lining_thrust", "lining_moment", "lining_shear"):
        v = ds[var].sel(stage=["line", "void_1.5"])
        assert np.isfinite(v).all()
    assert float(ds.lining_thrust.sel(stage="line").mean()) > 0  # compression


def test_lining_forces_are_smooth_round_the_de_section(coupled):
    # a lining switched on late once pushed itself into self-equilibrated membrane forces
    # alternating -450..+450 kN/m from element to element in the DE section (its hourglass
    # and drilling resistances were loaded by the wall's motion before it was installed)
    _, ds, _ = coupled
    t = ds.lining_thrust.sel(stage="line").sel(section=10.0, method="nearest").values
    m = ds.lining_moment.sel(stage="line").sel(section=10.0, method="nearest").values
    assert (t > 0).all(), t  # compression all round (measured 44-103 kN/m)
    assert np.abs(np.diff(np.append(t, t[0]))).max() < 0.25 * t.mean()
    assert np.abs(m).max() < 20e3  # N m/m; measured 3.6 at the crown, -4.8 at the springs


def test_sphere_contact_forces_carry_the_zone_stress(coupled):
    # Love-Weber: tr(sigma) V = sum_c f_c . l_c, and sum_i F_i r_i counts every contact's
    # |f_c| (r_i + r_j) = |f_c| |l_c|, so over the spheres of a box the two agree up to the
    # shear share of |f_c| and the contacts cut by the box's faces
    summary, ds, _ = coupled
    init = summary["stages_run"][0]
    lo, hi = (np.array(v) for v in init["de_stress_box_m"])
    pos = ds.particle_position.sel(stage="initial").values
    r = ds.particle_radius.values
    f = ds.particle_contact_force.sel(stage="initial").values
    inside = np.all((pos >= lo) & (pos <= hi), axis=1)
    lhs = float(np.sum(f[inside] * r[inside]))
    trace = init["de_sigma_v_Pa"] + 2 * init["de_sigma_h_Pa"]
    assert 0.85 < lhs / (trace * np.prod(hi - lo)) < 1.25
    gone = ~ds.particle_active.sel(stage="void_1.5").values.astype(bool)
    assert gone.any() and (ds.particle_contact_force.sel(stage="void_1.5").values[gone] == 0).all()


@pytest.fixture(scope="module")
def fe_only(tmp_path_factory):
    import tomllib
    from pathlib import Path

    from geosim.scene.load import validate_scene

    raw = tomllib.loads((Path(__file__).resolve().parents[2] / "workflows" /
                         "tunnel_quick.toml").read_text())
    raw["de_zone"]["enabled"] = False
    raw["stages"] = raw["stages"][:3]
    out = tmp_path_factory.mktemp("fe_only")
    run_scene(validate_scene(raw), out, say=lambda *_: None)
    return xr.open_dataset(out / "results.nc")


def test_fe_sections_far_from_the_zone_match_the_fe_only_run(coupled, fe_only):
    """The volume loss is measured on the rings two diameters or more from the DE zone, so
    the DE section (a weaker window: 1.9 % there against 1.0 %) does not set how far the
    whole tunnel is released; the end sections then carry the FE-only run's lining forces
    (measured +4 % on moments and thrusts at y = 1.1 m and 18.9 m; with the volume loss
    averaged over every ring, as before, +16..+24 %: the release stopped at 78 % against
    82.9 %)."""
    summary, ds, _ = coupled
    exc = summary["stages_run"][1]
    assert exc["volume_loss_de_section"] > 1.3 * exc["volume_loss_reached"]
    for y in (ds.section.values[0], ds.section.values[-1]):
        for var in ("lining_moment", "lining_thrust"):
            a = ds[var].sel(stage="line", section=y)
            b = fe_only[var].sel(stage="line", section=y)
            for angle in (0.0, 90.0):
                ratio = float(a.interp(angle=angle) / b.interp(angle=angle))
                assert abs(ratio - 1) < 0.05, (var, y, angle, ratio)
