"""The finite-element model (geometry, materials, activation) and its state.

A :class:`FEModel` is built once from a :class:`~geosim.mesh.arrays.Mesh`, per-element
material ids and a :class:`~geosim.fem.materials.MaterialTable`; excavation and lining
installation switch elements off and on through masks (:func:`set_active`), never by a
rebuild. A :class:`FEState` holds what changes in time: displacements, velocities,
rotations of shell nodes (in their own arrays), element stresses and strains.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from geosim.errors import ConfigError, MeshError
from geosim.fem import _hex_kernels as hk
from geosim.fem import _shell_kernels as sk
from geosim.fem._dr_kernels import assemble_nodal, gather, gather_forces, incidence
from geosim.fem.materials import ELASTIC, Material, MaterialTable
from geosim.mesh.arrays import Mesh

INTEGRATIONS = ("one_point", "full", "incompatible")
# Below this many elements the kernels run on one thread: waking the thread pool costs more
# than the work, and on a loaded machine a descheduled worker stalls every step.
PARALLEL_MIN_ELEMENTS = 4000


@dataclass
class HexData:
    """Per-element reference data of the hex8 elements (see :func:`hex_geometry`)."""

    conn: np.ndarray  # (e, 8) int64
    mat: np.ndarray  # (e,) int64
    bgrad: np.ndarray  # (e, 8, 3)
    vol: np.ndarray  # (e,)
    gamma: np.ndarray  # (e, 4, 8)
    frame: np.ndarray  # (e, 3, 3)
    half: np.ndarray  # (e, 3)
    dn: np.ndarray  # (e, 8, 8, 3) (empty for one-point)
    wj: np.ndarray  # (e, 8)
    lumped: np.ndarray  # (e, 8) int N_a dV
    rows: np.ndarray  # (e, 8, 3) sum_j |K_ij|
    diag: np.ndarray  # (e, 8, 3) K_ii
    ptr: np.ndarray
    slots: np.ndarray
    ke: np.ndarray = field(default_factory=lambda: np.zeros((0, 24, 24)))  # (e, 24, 24) incompatible

    @property
    def n(self) -> int:
        return len(self.conn)


@dataclass
class ShellData:
    """Per-element reference data of the Belytschko-Tsay shells."""

    conn: np.ndarray  # (s, 4) int64 node ids
    rconn: np.ndarray  # (s, 4) int64 rows of the rotation arrays
    mat: np.ndarray
    thick: np.ndarray  # (s,) m
    frame: np.ndarray  # (s, 3, 3)
    xl: np.ndarray  # (s, 4, 3)
    b: np.ndarray  # (s, 2, 4)
    area: np.ndarray  # (s,)
    gam: np.ndarray  # (s, 4)
    half: np.ndarray  # (s, 2)
    zg: np.ndarray  # (n_ip,) Gauss abscissae in [-1, 1]
    wg: np.ndarray  # (n_ip,)
    rows: np.ndarray  # (s, 4, 6)
    diag: np.ndarray  # (s, 4, 6)
    ptr: np.ndarray
    slots: np.ndarray
    rptr: np.ndarray
    rslots: np.ndarray

    @property
    def n(self) -> int:
        return len(self.conn)


@dataclass
class FEModel:
    """Everything about the FE domain that does not change during a stage.

    Attributes
    ----------
    mesh : Mesh
    materials : MaterialTable
    integration : {"one_point", "full", "incompatible"}
        Hex8 one-point with hourglass control, 2x2x2 with B-bar, or incompatible modes
        (linear elastic only, condensed per element into ``hex.ke``).
    hourglass : float
        Scale of the physical hourglass stiffness (1 = exact pure bending of a
        rectangular element); used by one-point hexes and shells.
    drilling : float
        Drilling-spring coefficient of the shells (times G t A).
    hex, shell : HexData, ShellData
    hex_active : (n_hex,) bool
    shell_active : (n_shell,) bool
    rot_nodes : (n_rot,) int64
        Nodes that carry rotations (the shell nodes); rotation arrays have n_rot rows.
    rot_index : (n_nodes,) int64
        Row of each node in the rotation arrays, -1 for nodes without rotations.
    """

    mesh: Mesh
    materials: MaterialTable
    integration: str
    hourglass: float
    drilling: float
    hex: HexData
    shell: ShellData
    hex_active: np.ndarray
    shell_active: np.ndarray
    rot_nodes: np.ndarray
    rot_index: np.ndarray

    @property
    def n_nodes(self) -> int:
        return self.mesh.n_nodes

    @property
    def n_rot(self) -> int:
        return len(self.rot_nodes)

    @property
    def n_ip_hex(self) -> int:
        return 8 if self.integration == "full" else 1

    @property
    def n_dof(self) -> int:
        return 3 * self.n_nodes + 3 * self.n_rot


@dataclass
class FEState:
    """Time-dependent FE state; arrays are C-contiguous float64 (SI units).

    u, v : (n_nodes, 3) m, m/s (v at the half step n-1/2)
    rot, omega : (n_rot, 3) rad, rad/s (shell nodes only, rows per ``model.rot_nodes``)
    hex_stress, hex_strain : (n_hex, n_ip, 6) Pa, - (Voigt xx yy zz xy yz zx, engineering shears)
    hex_epv : (n_hex, n_ip) accumulated plastic volumetric strain
    hex_hq, hex_hg : (n_hex, 12) hourglass generalised displacements and forces (one-point)
    shell_stress, shell_strain : (n_shell, n_ip, 5) (xx, yy, xy, xz, yz) local frame
    shell_res : (n_shell, 8) N_xx, N_yy, N_xy [N/m], M_xx, M_yy, M_xy [N m/m], Q_x, Q_y [N/m]
    shell_ref : (n_shell, 4, 6) m, rad: the global displacements and rotations of each
        shell's nodes when it was switched on (:func:`set_shell_reference`); zero by default
    """

    u: np.ndarray
    v: np.ndarray
    rot: np.ndarray
    omega: np.ndarray
    hex_stress: np.ndarray
    hex_strain: np.ndarray
    hex_epv: np.ndarray
    hex_hq: np.ndarray
    hex_hg: np.ndarray
    shell_stress: np.ndarray
    shell_strain: np.ndarray
    shell_res: np.ndarray
    shell_ref: np.ndarray
    scratch: dict = field(default_factory=dict, repr=False)


def _ids(value, n: int, name: str, n_mat: int) -> np.ndarray:
    ids = np.full(n, value, dtype=np.int64) if np.isscalar(value) else np.asarray(value, np.int64)
    if ids.shape != (n,):
        raise ConfigError(f"expected {n} material ids", name, ids.shape)
    if n and (ids.min() < 0 or ids.max() >= n_mat):
        raise ConfigError(f"material id out of range [0, {n_mat})", name, int(ids.max()))
    return np.ascontiguousarray(ids)


def build_model(
    mesh: Mesh,
    materials: MaterialTable | list[Material],
    hex_material: int | np.ndarray = 0,
    shell_material: int | np.ndarray = 0,
    shell_thickness: float | np.ndarray | None = None,
    integration: str = "one_point",
    hourglass: float = 1.0,
    drilling: float = 1e-2,
    shell_ip: int = 5,
) -> FEModel:
    """Build the FE model of a mesh: reference geometry, stiffness bounds, incidences.

    Parameters
    ----------
    mesh : Mesh
        ``hex8`` solids and ``quad4`` shells (either may be empty).
    materials : MaterialTable or list of Material
    hex_material, shell_material : int or (n,) int
        Material id per element.
    shell_thickness : float or (n_shell,) float, m
        Required when the mesh has shells; each must be > 0.
    integration : {"one_point", "full", "incompatible"}
        ``"incompatible"``: Wilson's incompatible modes with the Taylor-Beresford-Wilson
        correction, statically condensed once per element; linear elastic materials only.
    hourglass : float
        Scale of the physical hourglass stiffness, >= 0.
    drilling : float
        Drilling stiffness coefficient of the shells, >= 0.
    shell_ip : int
        Gauss points through the shell thickness (1..10).

    Raises
    ------
    MeshError
        An element with a non-positive Jacobian (named by index), or a degenerate shell.
    ConfigError
        Invalid material, id, thickness or option; a Mohr-Coulomb hex material with
        ``integration="incompatible"``.
    """
    mats = materials if isinstance(materials, MaterialTable) else MaterialTable.from_materials(materials)
    if integration not in INTEGRATIONS:
        raise ConfigError(f"must be one of {INTEGRATIONS}", "integration", integration)
    if not hourglass >= 0:
        raise ConfigError("must be >= 0", "hourglass", hourglass)
    if not drilling >= 0:
        raise ConfigError("must be >= 0", "drilling", drilling)
    x = mesh.nodes
    nn = mesh.n_nodes
    ne = len(mesh.hex8)
    ns = len(mesh.quad4)
    if ne == 0 and ns == 0:
        raise MeshError("mesh has neither hex8 nor quad4 elements")
    hmat = _ids(hex_material, ne, "hex_material", mats.n)
    if integration == "incompatible" and ne:
        plastic = np.flatnonzero(mats.kind[np.unique(hmat)] != ELASTIC)
        if plastic.size:
            mid = int(np.unique(hmat)[plastic[0]])
            raise ConfigError(
                f"the incompatible-modes hex8 is linear elastic only (its internal modes are "
                f"condensed once, at build time), but hex material {mid} is Mohr-Coulomb; "
                f"use 'one_point' or 'full'", "integration", integration)
    smat = _ids(shell_material, ns, "shell_material", mats.n)
    # --- hexes
    conn = mesh.hex8
    bgrad = np.zeros((ne, 8, 3))
    vol = np.zeros(ne)
    gamma = np.zeros((ne, 4, 8))
    frame = np.zeros((ne, 3, 3))
    half = np.zeros((ne, 3))
    dn = np.zeros((ne, 8, 8, 3))
    wj = np.zeros((ne, 8))
    mind = np.zeros(ne)
    lumped = np.zeros((ne, 8))
    if ne:
        hk.hex_geometry(x, conn, bgrad, vol, gamma, frame, half, dn, wj, mind, lumped)
        bad = np.flatnonzero(~(mind > 0))
        if bad.size:
            e = int(bad[0])
            raise MeshError(
                f"hex8 element {e} has a non-positive Jacobian (min det J = {mind[e]:.3g}) "
                f"at nodes {conn[e].tolist()}; {bad.size} such element(s) in all"
            )
    full = integration == "full"
    rows = np.zeros((ne, 8, 3))
    diag = np.zeros((ne, 8, 3))
    ke = np.zeros((0, 24, 24))
    if ne and integration == "incompatible":
        ke = np.zeros((ne, 24, 24))
        ok = np.zeros(ne, bool)
        hk.hexim_stiffness(x, conn, hmat, mats.K, mats.G, dn, wj, ke, ok)
        if not ok.all():
            e = int(np.flatnonzero(~ok)[0])
            raise MeshError(f"hex8 element {e}: the incompatible modes' stiffness is singular "
                            f"at nodes {conn[e].tolist()}")
        rows[:] = np.abs(ke).sum(axis=2).reshape(ne, 8, 3)
        diag[:] = np.diagonal(ke, axis1=1, axis2=2).reshape(ne, 8, 3)
    elif ne:
        hk.hex_stiffness_rows(conn, hmat, mats.K, mats.G, mats.E, mats.nu, full, bgrad, vol, gamma,
                              frame, half, float(hourglass), dn, wj, rows, diag)
    if not full:
        dn = np.zeros((0, 8, 8, 3))
        wj = np.zeros((0, 8))
    ptr, slots = incidence(conn, nn)
    hexd = HexData(conn, hmat, bgrad, vol, gamma, frame, half, dn, wj, lumped, rows, diag, ptr, slots,
                   ke)
    # --- shells
    sconn = mesh.quad4
    if ns:
        if shell_thickness is None:
            raise ConfigError("required when the mesh has quad4 shells", "shell_thickness", None)
        thick = np.ascontiguousarray(np.broadcast_to(np.asarray(shell_thickness, float), (ns,)).copy())
        badt = np.flatnonzero(~(thick > 0))
        if badt.size:
            raise ConfigError(
                f"shell thickness must be > 0 (shell {int(badt[0])})",
                "shell_thickness", float(thick[badt[0]]),
            )
    else:
        thick = np.zeros(0)
    if not 1 <= shell_ip <= 10:
        raise ConfigError("must be in 1..10", "shell_ip", shell_ip)
    zg, wg = np.polynomial.legendre.leggauss(shell_ip)
    rot_nodes = np.unique(sconn).astype(np.int64) if ns else np.zeros(0, np.int64)
    rot_index = np.full(nn, -1, dtype=np.int64)
    rot_index[rot_nodes] = np.arange(len(rot_nodes))
    rconn = np.ascontiguousarray(rot_index[sconn]) if ns else np.zeros((0, 4), np.int64)
    sframe = np.zeros((ns, 3, 3))
    xl = np.zeros((ns, 4, 3))
    sb = np.zeros((ns, 2, 4))
    area = np.zeros(ns)
    gam = np.zeros((ns, 4))
    shalf = np.zeros((ns, 2))
    srows = np.zeros((ns, 4, 6))
    sdiag = np.zeros((ns, 4, 6))
    if ns:
        sk.shell_geometry(x, sconn, sframe, xl, sb, area, gam, shalf)
        bad = np.flatnonzero(~(area > 0))
        if bad.size:
            s = int(bad[0])
            raise MeshError(f"quad4 shell {s} is degenerate or inverted (area {area[s]:.3g}) "
                            f"at nodes {sconn[s].tolist()}")
        sk.shell_stiffness_rows(sconn, smat, mats.E, mats.nu, thick, sframe, xl, sb, area, gam,
                                shalf, zg, wg, float(hourglass), float(drilling), srows, sdiag)
    sptr, sslots = incidence(sconn, nn)
    rptr, rslots = incidence(rconn, len(rot_nodes))
    shelld = ShellData(sconn, rconn, smat, thick, sframe, xl, sb, area, gam, shalf, zg, wg,
                       srows, sdiag, sptr, sslots, rptr, rslots)
    return FEModel(mesh, mats, integration, float(hourglass), float(drilling), hexd, shelld,
                   np.ones(ne, bool), np.ones(ns, bool), rot_nodes, rot_index)


def set_active(model: FEModel, hex_active: np.ndarray | None = None,
               shell_active: np.ndarray | None = None) -> None:
    """Switch elements on or off (excavation, lining installation) without a rebuild.

    An inactive element contributes no force, stiffness or mass and keeps its stress;
    nodes left without active elements are frozen by the relaxation. Rebuild the
    :class:`~geosim.fem.relaxation.Relaxation` (masses, time step) after a change.
    """
    if hex_active is not None:
        m = np.asarray(hex_active, bool)
        if m.shape != model.hex_active.shape:
            raise ConfigError("mask shape mismatch", "hex_active", m.shape)
        model.hex_active[:] = m
    if shell_active is not None:
        m = np.asarray(shell_active, bool)
        if m.shape != model.shell_active.shape:
            raise ConfigError("mask shape mismatch", "shell_active", m.shape)
        model.shell_active[:] = m


def new_state(model: FEModel) -> FEState:
    """A zero state (undeformed, unstressed, at rest) with the force scratch buffers."""
    nn, nr = model.n_nodes, model.n_rot
    ne, ns, nq = model.hex.n, model.shell.n, model.n_ip_hex
    nip = len(model.shell.zg)
    z = np.zeros
    st = FEState(
        u=z((nn, 3)), v=z((nn, 3)), rot=z((nr, 3)), omega=z((nr, 3)),
        hex_stress=z((ne, nq, 6)), hex_strain=z((ne, nq, 6)), hex_epv=z((ne, nq)),
        hex_hq=z((ne, 12)), hex_hg=z((ne, 12)),
        shell_stress=z((ns, nip, 5)), shell_strain=z((ns, nip, 5)), shell_res=z((ns, 8)),
        shell_ref=z((ns, 4, 6)),
    )
    st.scratch = {
        "fe": z((ne, 8, 3)), "work": z((ne, hk.WORK)),
        "sf": z((ns, 4, 3)), "sm": z((ns, 4, 3)), "su": z((ns, 4, 6)), "sw": z((ns, 4, 6)),
    }
    return st


def set_initial_stress(model: FEModel, state: FEState, sigma: np.ndarray) -> None:
    """Set element initial stresses (e.g. geostatic), Pa, Voigt xx yy zz xy yz zx.

    ``sigma`` is (6,), (n_hex, 6) or (n_hex, n_ip, 6). The stored strains are left alone,
    so the stress is carried as a stress (not produced by a displacement) and later
    increments continue from the current displacement; see :func:`reset_displacements`.
    """
    s = np.asarray(sigma, float)
    ne, nq = model.hex.n, model.n_ip_hex
    if s.shape == (6,):
        s = np.broadcast_to(s, (ne, nq, 6))
    elif s.shape == (ne, 6):
        s = np.broadcast_to(s[:, None, :], (ne, nq, 6))
    elif s.shape != (ne, nq, 6):
        raise ConfigError(f"expected (6,), ({ne}, 6) or ({ne}, {nq}, 6)", "sigma", s.shape)
    if not np.all(np.isfinite(s)):
        raise ConfigError("initial stress must be finite", "sigma", "non-finite")
    state.hex_stress[:] = s


def reset_displacements(model: FEModel, state: FEState) -> None:
    """Zero displacements, rotations and velocities, keeping the stresses.

    What a stage does after the initial (geostatic) stage, so that reported displacements
    are those caused by the construction. Stored strains and hourglass displacements are
    zeroed with them so the next increment is measured from the new origin.
    """
    for a in (state.u, state.v, state.rot, state.omega, state.hex_strain, state.hex_hq,
              state.shell_strain, state.shell_ref):
        a[:] = 0.0


def set_shell_reference(model: FEModel, state: FEState, mask: np.ndarray) -> None:
    """Make the shells in ``mask`` stress-free at the current displacements and rotations.

    Their nodes' present displacements and rotations become the shells' reference
    (``state.shell_ref``), and their stresses and stored strains are zeroed: from here on
    they deform by the motion since this call, in every part of their response. Storing only
    the present strain as a reference would leave the hourglass and drilling resistances,
    which act on the total nodal motion, loaded at activation: on a wall that has already
    deformed unevenly (the DE section's, which followed its neighbours during excavation)
    they then push the new lining into large self-equilibrated membrane forces.
    """
    s = model.shell
    idx = np.flatnonzero(np.asarray(mask, bool))
    if len(idx) == 0:
        return
    state.shell_ref[idx, :, :3] = state.u[s.conn[idx]]
    state.shell_ref[idx, :, 3:] = state.rot[s.rconn[idx]]
    state.shell_stress[idx] = 0.0
    state.shell_strain[idx] = 0.0
    state.shell_res[idx] = 0.0


def geostatic_stress(model: FEModel, K0: float, g: float = 9.81, z_top: float = 0.0) -> np.ndarray:
    """Geostatic element stresses sigma_zz = -rho g (z_top - z_c), sigma_xx = sigma_yy = K0 sigma_zz.

    Uses each element's own density and centroid depth (uniform density above it); for
    layered ground build the array yourself. Returns (n_hex, 6) float64, Pa.
    """
    x = model.mesh.nodes
    zc = x[model.hex.conn, 2].mean(axis=1)
    rho = model.materials.rho[model.hex.mat]
    szz = -rho * g * np.maximum(z_top - zc, 0.0)
    out = np.zeros((model.hex.n, 6))
    out[:, 0] = out[:, 1] = K0 * szz
    out[:, 2] = szz
    return out


def internal_forces(model: FEModel, state: FEState, out_f: np.ndarray,
                    out_m: np.ndarray | None = None) -> None:
    """Internal nodal forces F = sum_e int B^T sigma dV (+ hourglass), into caller buffers.

    Advances the element stresses from the strain increment since the previous call
    (incremental small strain), so call it once per time step.

    Parameters
    ----------
    out_f : (n_nodes, 3) float64, N, overwritten
    out_m : (n_rot, 3) float64, N m, overwritten (required when the model has shells)
    """
    n_threads = numba.get_num_threads()
    small = model.hex.n + model.shell.n < PARALLEL_MIN_ELEMENTS
    if small and n_threads > 1:
        numba.set_num_threads(1)
    try:
        _internal_forces(model, state, out_f, out_m)
    finally:
        if small and n_threads > 1:
            numba.set_num_threads(n_threads)


def _internal_forces(model: FEModel, state: FEState, out_f: np.ndarray,
                     out_m: np.ndarray | None) -> None:
    h, s, mats, sc = model.hex, model.shell, model.materials, state.scratch
    if h.n:
        if model.integration == "one_point":
            hk.hex1_forces(state.u, h.conn, model.hex_active, h.mat, mats.kind, mats.K, mats.G,
                           mats.E, mats.nu, mats.c, mats.sin_phi, mats.cos_phi, mats.sin_psi,
                           mats.tension, h.bgrad, h.vol, h.gamma, h.frame, h.half, model.hourglass,
                           state.hex_stress[:, 0, :], state.hex_strain[:, 0, :],
                           state.hex_epv[:, 0], state.hex_hq, state.hex_hg, sc["work"], sc["fe"])
        elif model.integration == "incompatible":
            hk.hexim_forces(state.u, h.conn, model.hex_active, h.mat, mats.K, mats.G, h.ke,
                            h.bgrad, h.vol, state.hex_stress[:, 0, :], state.hex_strain[:, 0, :],
                            sc["work"], sc["fe"])
        else:
            hk.hex8_forces(state.u, h.conn, model.hex_active, h.mat, mats.kind, mats.K, mats.G,
                           mats.c, mats.sin_phi, mats.cos_phi, mats.sin_psi, mats.tension,
                           h.dn, h.wj, h.bgrad, state.hex_stress, state.hex_strain,
                           state.hex_epv, sc["work"], sc["fe"])
    if s.n:
        sk.shell_forces(state.u, state.rot, s.conn, s.rconn, model.shell_active, s.mat, mats.E,
                        mats.nu, s.thick, s.frame, s.xl, s.b, s.area, s.gam, s.half, s.zg, s.wg,
                        model.hourglass, model.drilling, state.shell_ref, state.shell_stress,
                        state.shell_strain,
                        state.shell_res, sc["su"], sc["sw"], sc["sf"], sc["sm"])
    if h.n and s.n:
        gather_forces(sc["fe"], h.ptr, h.slots, sc["sf"], s.ptr, s.slots, sc["sm"], s.rptr,
                      s.rslots, out_f, out_m)
    elif h.n:
        gather(sc["fe"], h.ptr, h.slots, out_f, False)
    else:
        out_f[:] = 0.0
        gather(sc["sf"], s.ptr, s.slots, out_f, True)
        gather(sc["sm"], s.rptr, s.rslots, out_m, False)


def stiffness_bounds(model: FEModel) -> tuple[np.ndarray, np.ndarray]:
    """Assembled Gerschgorin row sums sum_e sum_j |K^e_ij| over active elements.

    Returns (n_nodes, 3) and (n_rot, 3) float64 (N/m and N m/rad).
    """
    rt = np.zeros((model.n_nodes, 3))
    rr = np.zeros((model.n_rot, 3))
    if model.hex.n:
        assemble_nodal(model.hex.rows, model.hex.conn, model.hex_active, rt)
    if model.shell.n:
        assemble_nodal(np.ascontiguousarray(model.shell.rows[:, :, :3]), model.shell.conn,
                       model.shell_active, rt)
        assemble_nodal(np.ascontiguousarray(model.shell.rows[:, :, 3:]), model.shell.rconn,
                       model.shell_active, rr)
    return rt, rr


def physical_mass(model: FEModel) -> tuple[np.ndarray, np.ndarray]:
    """Lumped (row-sum) mass per DOF from the densities: (n_nodes, 3) kg, (n_rot, 3) kg m^2.

    Hex: m_a = rho int N_a dV. Shell: rho t A/4 per node, rotary inertia
    rho (A/4) t max(t^2, A)/12 (the in-plane term scales rotary inertia up, as explicit
    shell codes do, so rotations do not govern the time step).
    """
    mt = np.zeros((model.n_nodes, 3))
    mr = np.zeros((model.n_rot, 3))
    rho = model.materials.rho
    if model.hex.n:
        vals = np.repeat((rho[model.hex.mat][:, None] * model.hex.lumped)[:, :, None], 3, axis=2)
        assemble_nodal(np.ascontiguousarray(vals), model.hex.conn, model.hex_active, mt)
    if model.shell.n:
        s = model.shell
        m = rho[s.mat] * s.thick * s.area / 4.0
        inert = m * np.maximum(s.thick**2, s.area) / 12.0
        assemble_nodal(np.ascontiguousarray(np.repeat(np.repeat(m[:, None, None], 4, 1), 3, 2)),
                       s.conn, model.shell_active, mt)
        assemble_nodal(np.ascontiguousarray(np.repeat(np.repeat(inert[:, None, None], 4, 1), 3, 2)),
                       s.rconn, model.shell_active, mr)
    return mt, mr


def hex_stress(model: FEModel, state: FEState) -> np.ndarray:
    """Element-mean stress (n_hex, 6), Pa (mean over integration points)."""
    return state.hex_stress.mean(axis=1)


def shell_resultants(model: FEModel, state: FEState) -> dict[str, np.ndarray]:
    """Shell stress resultants per element in the element's local frame.

    Returns ``N`` (s, 3) N/m (xx, yy, xy), ``M`` (s, 3) N m/m with M = int z sigma dz,
    ``Q`` (s, 2) N/m (xz, yz), and ``frame`` (s, 3, 3) whose rows are the local axes
    e1, e2, e3 (e3 the normal).
    """
    r = state.shell_res
    return {"N": r[:, 0:3].copy(), "M": r[:, 3:6].copy(), "Q": r[:, 6:8].copy(),
            "frame": model.shell.frame.copy()}
