"""Bad input is refused with a clear error before any step is taken."""

import numpy as np
import pytest

from geosim.errors import ConfigError, MeshError, SolverError
from geosim.fem import BoundaryConditions, Material, Relaxation, build_model, new_state
from geosim.mesh.arrays import Mesh
from geosim.mesh.structured import box_hex8, rect_quad4


def test_inverted_hex_is_named():
    mesh = box_hex8((2, 1, 1), (2.0, 1.0, 1.0))
    h = mesh.hex8.copy()
    h[1] = h[1][[4, 5, 6, 7, 0, 1, 2, 3]]  # element 1 turned inside out
    bad = Mesh(nodes=mesh.nodes, hex8=h)
    with pytest.raises(MeshError, match="hex8 element 1 has a non-positive Jacobian"):
        build_model(bad, [Material(E=1e6, nu=0.3)])


@pytest.mark.parametrize(
    "kw, field",
    [({"E": 0.0, "nu": 0.3}, "E"), ({"E": -1.0, "nu": 0.3}, "E"),
     ({"E": 1e6, "nu": 0.5}, "nu"), ({"E": 1e6, "nu": 0.7}, "nu"),
     ({"E": 1e6, "nu": 0.3, "kind": "mohr_coulomb", "c": 0.0, "phi": 30.0, "psi": 40.0}, "psi"),
     ({"E": 1e6, "nu": 0.3, "kind": "plastic"}, "kind")],
)
def test_bad_material_names_the_parameter(kw, field):
    with pytest.raises(ConfigError, match=rf"materials\[0\]\.{field}"):
        build_model(box_hex8((1, 1, 1), (1, 1, 1)), [Material(**kw)])


def test_zero_thickness_shell():
    mesh = rect_quad4((2, 2), (1.0, 1.0))
    with pytest.raises(ConfigError, match="shell thickness must be > 0"):
        build_model(mesh, [Material(E=1e6, nu=0.3)], shell_thickness=np.array([0.1, 0.0, 0.1, 0.1]))
    with pytest.raises(ConfigError, match="shell_thickness"):
        build_model(mesh, [Material(E=1e6, nu=0.3)])


def test_boundary_set_without_nodes_or_unknown():
    mesh = box_hex8((1, 1, 1), (1, 1, 1))
    mesh.node_sets["empty"] = np.zeros(0, np.int64)
    model = build_model(mesh, [Material(E=1e6, nu=0.3)])
    bc = BoundaryConditions.empty(model)
    with pytest.raises(MeshError, match="names no nodes"):
        bc.fix("empty")
    with pytest.raises(MeshError, match="no node set 'bottom'"):
        bc.fix("bottom")
    with pytest.raises(MeshError, match="names no nodes"):
        bc.fix(np.zeros(0, np.int64))


def test_time_step_above_bound_is_refused():
    mesh = box_hex8((2, 2, 2), (1, 1, 1))
    model = build_model(mesh, [Material(E=1e6, nu=0.3, rho=2000.0)])
    st = new_state(model)
    rel = Relaxation(model, st, mass="physical")
    assert rel.dt < rel.dt_crit
    with pytest.raises(SolverError, match="exceeds the stable bound"):
        Relaxation(model, st, mass="physical", dt=1.01 * rel.dt_crit)
    with pytest.raises(SolverError, match="density"):
        Relaxation(build_model(mesh, [Material(E=1e6, nu=0.3)]), st, mass="physical")


def test_mohr_coulomb_with_incompatible_modes_is_refused():
    # the internal modes are condensed once with the elastic moduli: plasticity cannot act
    mesh = box_hex8((2, 1, 1), (2.0, 1.0, 1.0))
    mats = [Material(E=1e6, nu=0.3),
            Material(E=1e6, nu=0.3, kind="mohr_coulomb", c=1e3, phi=30.0, psi=0.0)]
    with pytest.raises(ConfigError) as exc:
        build_model(mesh, mats, hex_material=np.array([0, 1]), integration="incompatible")
    assert str(exc.value) == (
        "integration: the incompatible-modes hex8 is linear elastic only (its internal modes "
        "are condensed once, at build time), but hex material 1 is Mohr-Coulomb; use "
        "'one_point' or 'full', got 'incompatible'")
    # elastic elements with a Mohr-Coulomb material in the table but unused: accepted
    build_model(mesh, mats, hex_material=0, integration="incompatible")


def test_unknown_integration_lists_the_valid_ones():
    with pytest.raises(ConfigError, match=r"integration: must be one of \('one_point', 'full', "
                       r"'incompatible'\), got 'reduced'"):
        build_model(box_hex8((1, 1, 1), (1, 1, 1)), [Material(E=1e6, nu=0.3)], integration="reduced")
