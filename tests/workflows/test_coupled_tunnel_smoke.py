"""The coupled tunnel pipeline end to end, a few steps per stage: plumbing, not equilibrium.

Equilibrium of the coupled stages takes far more steps than a test can afford (see the
issue notes); this checks that every stage runs on the FE-DE system without a non-finite
value, that facets follow the stages, and that the void stages remove exactly the spheres
inside each radius.
"""

from __future__ import annotations

import numpy as np

from geosim.scene.load import load_scene
from geosim.stages.tunnel import run_stages


def test_all_stages_run_on_the_coupled_system(tmp_path):
    scene = load_scene("tunnel_quick", [
        "de_zone.subzones[0].radius_mean=0.25", "de_zone.porosity=0.45",
        "solver.max_steps=120", "stages[3].radii=[0.5, 1.0]",
    ])
    seen = []

    def on_stage(tm, rec):
        st = tm.de.solver.state
        fac = tm.de.facets
        seen.append({
            "name": rec.name, "active": int(st.n_active),
            "finite": bool(np.isfinite(tm.fe.state.u).all() and np.isfinite(st.pos).all()),
            "core_facets_on": bool(fac.active[tm.de.core_facets].any()),
            "shell_facets_on": bool(fac.active[fac.facet_owner_kind == 2].any()),
            "removed": rec.notes.get("spheres_removed"),
            "converged": rec.result.converged, "steps": rec.result.steps,
        })

    tm = run_stages(scene, on_stage=on_stage, cache_dir=tmp_path / "cache")
    names = [s["name"] for s in seen]
    assert names == ["initial", "excavate", "line", "void_0.5", "void_1"]
    assert all(s["finite"] for s in seen)
    # Each run is capped by max_steps; the initial stage runs twice (the spheres settle
    # alone, then with the ground); excavation stops at its first unconverged release.
    assert all(s["steps"] <= (240 if s["name"] == "initial" else 120) for s in seen)
    by = {s["name"]: s for s in seen}
    # The DE-section wall stays on while the core goes, and hands over to the lining.
    assert by["initial"]["core_facets_on"] and not by["initial"]["shell_facets_on"]
    assert by["excavate"]["core_facets_on"] and not by["excavate"]["shell_facets_on"]
    assert not by["line"]["core_facets_on"] and by["line"]["shell_facets_on"]
    # Void stages: the spheres removed are those inside each radius at that moment.
    assert by["void_0.5"]["removed"] >= 0 and by["void_1"]["removed"] > 0
    assert by["void_1"]["active"] == by["void_0.5"]["active"] - by["void_1"]["removed"]
    st = tm.de.solver.state
    centre = np.array(scene.stages[3].centre)
    assert not (st.active & (np.linalg.norm(st.pos - centre, axis=1) < 1.0 - 0.3)).any()


def test_run_coupled_writes_particles_and_void_stages(tmp_path):
    import xarray as xr

    from geosim.stages.run import run_scene

    scene = load_scene("tunnel_quick", [
        "de_zone.subzones[0].radius_mean=0.25", "de_zone.porosity=0.45",
        "solver.max_steps=60", "stages[3].radii=[0.75, 1.25]",
    ])
    summary = run_scene(scene, tmp_path, say=lambda *_: None, coupled=True, keep_going=True)
    assert [s["name"] for s in summary["stages_run"]] == ["initial", "excavate", "line",
                                                          "void_0.75", "void_1.25"]
    ds = xr.open_dataset(tmp_path / "results.nc")
    n = ds.sizes["particle"]
    assert ds.particle_position.dims == ("stage", "particle", "component")
    assert (ds.particle_radius > 0).all() and n > 100
    active = ds.particle_active.sum("particle").values
    assert active[0] == n and active[-1] < active[2]  # the voids took spheres away
    assert not ds.stage_converged.values.any()  # 60 steps: honestly not in equilibrium
    assert np.isfinite(ds.lining_moment.sel(stage="void_1.25")).all()


def test_a_coupled_run_resumed_after_its_initial_stage_writes_the_same_results(
        tmp_path, monkeypatch):
    """The initial stage of a coupled run moves the mesh's reference by the settlement; a
    run resumed after it must still lay its results out on the mesh as it was before (the
    settlement trough's nodes were once picked on the moved mesh, and the results file
    could not be written)."""
    import importlib.util
    from pathlib import Path

    import geosim.stages.tunnel as tunnel
    from geosim.stages.run import run_scene

    data = Path(__file__).resolve().parent / "data_resume" / "same_results.py"
    spec = importlib.util.spec_from_file_location("same_results", data)
    same = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(same)
    sets = ["de_zone.subzones[0].radius_mean=0.25", "de_zone.porosity=0.45",
            "solver.max_steps=60", "stages[3].radii=[0.75]"]

    def run(out, resume=False):
        return run_scene(load_scene("tunnel_quick", sets), out, say=lambda *_: None,
                         coupled=True, keep_going=True, resume=resume)

    run(tmp_path / "whole")
    real = tunnel.stage_excavate

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(tunnel, "stage_excavate", interrupted)
    try:
        run(tmp_path / "parts")
    except KeyboardInterrupt:
        pass
    monkeypatch.setattr(tunnel, "stage_excavate", real)
    # the stages done before the interruption are in the results file already
    assert list(same.load(tmp_path / "parts" / "results.nc").stage.values) == ["initial"]
    run(tmp_path / "parts", resume=True)
    same.assert_same_results(tmp_path / "whole" / "results.nc",
                             tmp_path / "parts" / "results.nc")
