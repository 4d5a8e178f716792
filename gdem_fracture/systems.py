"""The two mechanical systems the integrator can advance.

* :class:`ParticleSystem` -- the Galerkin-DEM assembly: split tets glued by face
  bonds with a traction-separation law, optionally composed with a failure criterion
  (bonds that fail are deleted; their faces then meet in compression-only contact).
* :class:`ContinuumSystem` -- the same mesh with shared nodes and no bonds: the
  continuous linear-tet FEM (the K -> infinity limit, the thesis's Abaqus C3D4 run).

Both expose the same small interface: ``n_nodes``, ``mass`` (n,), ``reference`` (3, n),
``forces(u, f, with_energy) -> Energies | None`` (internal forces into f, overwriting it),
``fail_bonds(u, time) -> list of deletion rows`` (empty when nothing can fail),
``mesh_node`` (n,) mapping each node to a mesh point, ``surface_faces`` (ns, 3) of mesh
points with ``surface_nodes`` (ns, 3) of system nodes and ``surface_area`` /
``surface_normal``, and ``cells`` (T, 4) of system nodes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from constitutive.law import TractionSeparationLaw
from gdem_fracture.kernels import continuum as ck
from gdem_fracture.kernels import kernel_index
from gdem_fracture.kernels.codegen import KernelSpec, bond_kernel_module
from gdem_fracture.kernels.tet_element import NO_STRESS, element_forces, lame
from gdem_fracture.materials import tet_forces
from gdem_fracture.mesh.tet_mesh import TetMesh
from gdem_fracture.particles import ParticleAssembly, TetGeometry, split_mesh
from gdem_fracture.scene import MaterialSpec


@dataclass
class Energies:
    """Internal energies of the current state (J)."""

    tet_strain: float = 0.0
    bond_recoverable: float = 0.0
    bond_dissipated: float = 0.0  # by the bonds still in place
    contact: float = 0.0


@dataclass
class Failure:
    """A failure criterion composed with the bond law (see ``constitutive.failure``)."""

    criterion: object
    parameters: dict
    contact: bool = True  # compression-only contact between the faces of deleted bonds
    contact_stiffness: float | None = None  # N/m^3; default the law's normal elastic stiffness


DELETION_FIELDS = ("time", "bond", "x", "y", "z", "tet_a", "tet_b", "normal_opening", "shear_opening",
                   "mode_mixity", "dissipated", "released")


def elastic_body(system, mesh: TetMesh, material: MaterialSpec, corotational: bool, bodies=()) -> None:
    """What every system holds of its body: the mesh, the material and its Lame constants, the
    material of every tet (``[[bodies]]``, or a ``TetMaterials`` of this mesh's tets:
    gdem_fracture.materials), and whether the tets are
    co-rotated (else small strain)."""
    from gdem_fracture.materials import tet_materials

    system.mesh = mesh
    system.material = material
    system.corotational = bool(corotational)
    system.lam, system.mu = lame(material.young_modulus, material.poisson_ratio)
    from gdem_fracture.materials import TetMaterials

    # ``bodies``: the [[bodies]] specs, or a material field already resolved (a rank's piece)
    system.tet_material = bodies if isinstance(bodies, TetMaterials) else tet_materials(mesh, material, bodies)


class ParticleSystem:
    kind = "particles"

    def __init__(self, mesh: TetMesh, material: MaterialSpec, law: TractionSeparationLaw,
                 law_parameters: dict, corotational: bool = True, failure: Failure | None = None,
                 unbonded: np.ndarray | None = None, bodies=()):
        """``law_parameters``: name -> value, or -> array (n_bonds,) for a per-bond field.
        ``unbonded``: (n_bonds,) bool, interior faces left without a bond (a pre-crack; their
        faces meet in compression-only contact when the failure stage has contact on)."""
        elastic_body(self, mesh, material, corotational, bodies)
        self.assembly: ParticleAssembly = split_mesh(mesh, self.tet_material.density)
        a = self.assembly
        self.law = law
        self.law_parameters = dict(law_parameters)
        self.n_nodes = a.n_nodes
        self.n_tets = a.n_tets
        self.n_bonds = a.bonds.n
        self.mass = a.mass
        self.reference = a.reference
        self.mesh_node = a.mesh_node

        self.surface_faces = a.surface.mesh_nodes
        self.surface_nodes = a.surface.nodes
        self.surface_area = a.surface.area
        self.surface_normal = a.surface.normal
        self.geometry = a.geometry

        # parameters: scalars in `params`, per-bond fields in `pfield`
        fields = [p.name for p in law.parameters if np.ndim(law_parameters[p.name]) > 0]
        self._params = np.array([0.0 if p.name in fields else float(law_parameters[p.name])
                                 for p in law.parameters], dtype=np.float64)
        self._pfield = (np.stack([np.asarray(law_parameters[n], dtype=np.float64) for n in fields])
                        if fields else np.zeros((0, 1)))
        ns = len(law.state)
        shape = (ns, 3, max(self.n_bonds, 1)) if ns else (0, 3, 1)
        self.state_old = np.zeros(shape)
        for j, s in enumerate(law.state):
            self.state_old[j] = s.initial
        self.state_new = self.state_old.copy()

        self.failure = failure
        with_contact = failure is not None and failure.contact
        spec = KernelSpec(law=law, field_parameters=tuple(fields),
                          criterion=failure.criterion if failure else None,
                          fail_when_any=bool(failure and failure.criterion.fail_when_any),
                          contact=with_contact)
        self.kernel_spec = spec  # what the bond kernels are generated for (stages.py reads it)
        self._module = bond_kernel_module(spec)
        self._kernel = self._module.bond_forces
        self.contact = np.zeros((4, self.n_tets)) if with_contact else np.zeros((4, 0))
        kn, _ = law.elastic_stiffness(self._scalar_parameters())
        self.contact_stiffness = float(failure.contact_stiffness or kn) if with_contact else 0.0
        self.active = np.ones(self.n_bonds, dtype=np.int8)
        if failure is not None:
            self._crit_params = np.array([failure.parameters[p.name] for p in failure.criterion.parameters],
                                         dtype=np.float64)
            self._failed = np.zeros(self.n_bonds, dtype=np.int8)
            self._info = np.zeros((self.n_bonds, 4))
        self._no_energy = np.zeros((4, 0))  # energies: a (4, T) array made when asked for
        self.n_unbonded = 0
        if unbonded is not None and np.any(unbonded):
            idx = np.nonzero(unbonded)[0]
            self.n_unbonded = int(idx.size)
            self.active[idx] = 0
            ft = a.face_table
            for side in (0, 1):
                t, fa = a.bonds.tets[idx, side], a.bonds.faces[idx, side]
                if self.contact.shape[1]:
                    self.contact[fa, t] = ft.coef[fa, t]
                ft.coef[fa, t] = 0.0

        # the vectorised bond kernel of history-free, frame-free laws (the thesis bond)
        self._fast = getattr(self._module, "bond_forces_fast", None)
        if self._fast is not None:
            self._pfix, self._cabs = self._fixed_slot_table()
        else:  # every other law: each bond once, failure check fused (see codegen.bond_forces_fused)
            self._fused = self._module.bond_forces_fused
            bonds = a.bonds
            self._btet = kernel_index(np.ascontiguousarray(bonds.tets[:, 0]))
            self._bface = np.ascontiguousarray(bonds.faces[:, 0])
            self._bnodes = kernel_index(np.ascontiguousarray(bonds.nodes))
            self._partner = kernel_index(self.assembly.face_table.partner)
            self._tb = np.zeros((max(self.n_bonds, 1), 9))  # a bond's tractions in one cache line or two
            self._eb = np.zeros((max(self.n_bonds, 1), 2))
            if failure is None:
                self._failed = np.zeros(1, dtype=np.int8)
                self._info = np.zeros((1, 4))
                self._crit_params = np.zeros(0)
        self._n_failed = 0
        self._checked_u = None  # the u array the fused kernel last checked (None: no fresh check)
        # (T,) bool of the tets whose energies are counted (None: all; a rank of a distributed run
        # counts its own tets, gdem_fracture.parallel)
        self.counted_tets = None

    def _fixed_slot_table(self):
        """Partners in each tet's own FACE_NODES order (the fast kernel's layout): (12, T), (4, T)."""
        from gdem_fracture.mesh.checks import FACE_NODES

        ft = self.assembly.face_table
        T = self.n_tets
        t = np.arange(T)
        pfix = np.empty((12, T), dtype=kernel_index(ft.partner).dtype)
        for fa in range(4):
            for j in range(3):
                pfix[3 * fa + j] = FACE_NODES[fa][j] * T + t  # no bond: the node itself (zero opening)
            for i in range(3):
                a = ft.own[3 * fa + i]
                for j in range(3):
                    m = (a == FACE_NODES[fa][j]) & (ft.coef[fa] != 0.0)
                    pfix[3 * fa + j, m] = ft.partner[3 * fa + i, m]
        return pfix, np.abs(ft.coef)

    def bond_faces_mesh_nodes(self) -> np.ndarray:
        """(n_bonds, 3) mesh points of each bond's face (owner order)."""
        return self.mesh_node[self.assembly.bonds.nodes[:, 0, :]]

    @property
    def cells(self) -> np.ndarray:
        """(T, 4) system nodes of each tet (node a*T + t), built on demand."""
        return np.arange(self.n_nodes, dtype=np.int64).reshape(4, -1).T

    def _scalar_parameters(self) -> dict:
        """Parameters with per-bond fields replaced by their maximum (for stiffness bounds)."""
        return {k: float(np.max(v)) for k, v in self.law_parameters.items()}

    def elastic_bond_stiffness(self) -> float:
        kn, kt = self.law.elastic_stiffness(self._scalar_parameters())
        return max(kn, kt, self.contact_stiffness)

    def forces(self, u: np.ndarray, f: np.ndarray, with_energy: bool = False) -> Energies | None:
        g = self.geometry
        energy = np.zeros((4, self.n_tets)) if with_energy else self._no_energy
        if self.tet_material.uniform:
            element_forces(u, f, g.grad, g.volume, self.lam, self.mu, self.corotational, energy[0], NO_STRESS)
        else:
            tet_forces(self, u, f, self.corotational, energy[0])
        self._bond_stage(u, f, energy)
        if self.state_old.shape[0]:
            self.state_old, self.state_new = self.state_new, self.state_old
        if with_energy:
            e = energy.sum(axis=1) if self.counted_tets is None else energy[:, self.counted_tets].sum(axis=1)
            return Energies(float(e[0]), float(e[1]), float(e[2]), float(e[3]))
        return None

    def _bond_stage(self, u, f, energy):
        """Bond forces (and contacts) into f; with a criterion, also the failure check of the new state."""
        if self._fast is not None:
            self._fast(u, f, self._pfix, self._cabs, self._params, energy)
            return
        ft = self.assembly.face_table
        self._n_failed = self._fused(
            self.reference, u, f, ft.coef, ft.own, self._partner, ft.bond, self._btet, self._bface, self._bnodes,
            self.active, self.contact, self.contact_stiffness, self._params, self._pfield, self.state_old,
            self.state_new, self._tb, self._eb, energy, self._crit_params, self._failed, self._info)
        self._checked_u = u if self.failure is not None else None

    def fail_bonds(self, u: np.ndarray, time: float) -> list[tuple]:
        """Check the failure criterion on all active bonds at once, delete those that fail.

        Deleted bonds never come back; with contact on, their faces then push apart in
        compression only. Returns one row per deleted bond (see ``DELETION_FIELDS``).
        """
        if self.failure is None:
            return []
        b = self.assembly.bonds
        if self._checked_u is u:  # the check ran with the forces on this u and the state they left
            self._checked_u = None
            if self._n_failed == 0:
                return []
        else:
            self._module.check_failure(self.reference, u, self._bnodes, self.active, self._params, self._pfield,
                                       self.state_old, self._crit_params, self._failed, self._info)
        idx = np.nonzero(self._failed)[0]
        if idx.size == 0:
            return []
        self._failed[idx] = 0
        self.active[idx] = 0
        ft = self.assembly.face_table
        for side in (0, 1):
            t, fa = b.tets[idx, side], b.faces[idx, side]
            if self.contact.shape[1]:
                self.contact[fa, t] = ft.coef[fa, t]
            ft.coef[fa, t] = 0.0
        w = b.area[idx] / 3.0
        info = self._info[idx]
        if self.contact.shape[1]:  # the part of the bond's elastic energy its faces' contact holds on to
            info = info.copy()
            info[:, 1] -= self.contact_held(u, idx)
        centroid = b.centroids(self.reference.T)[idx]
        dn, ds = info[:, 2], info[:, 3]
        total = np.hypot(np.maximum(dn, 0.0), ds)
        mix = np.where(total > 0, ds / np.where(total > 0, total, 1.0), 0.0)
        return [
            (time, int(idx[j]), *centroid[j], int(b.tets[idx[j], 0]), int(b.tets[idx[j], 1]), float(dn[j]),
             float(ds[j]), float(mix[j]), float(w[j] * info[j, 0]), float(w[j] * info[j, 1]))
            for j in range(idx.size)
        ]

    def contact_held(self, u, idx) -> np.ndarray:
        """(k,) the compression-only contact energy the faces of bonds ``idx`` hold at u once
        deleted, as the deletion rows count a bond's energies (J/m^2 summed over its three node
        pairs, times area / 3): sum over the pairs of 1/2 k_c <-dn>^2 (the kernels' contact). A bond
        deleted in compression passes this to the contact: it is not released."""
        from gdem_fracture.law_faults import bond_openings

        dn = np.minimum(bond_openings(self, u, idx, in_frame=True)[:, :, 0], 0.0)  # (k, 3)
        return 0.5 * self.contact_stiffness * (dn * dn).sum(axis=1)

    # state beyond u, v, f that a checkpoint must carry
    def history(self) -> dict[str, np.ndarray]:
        return {"law_state": self.state_old, "bond_coef": self.assembly.face_table.coef,
                "contact": self.contact, "active": self.active}

    def restore_history(self, data: dict[str, np.ndarray]) -> None:
        self.state_old[...] = data["law_state"]
        self.assembly.face_table.coef[...] = data["bond_coef"]
        self.contact[...] = data["contact"]
        self.active[...] = data["active"]
        self._checked_u = None


def shared_node_surface(mesh: TetMesh):
    """The boundary faces of a shared-node mesh (for loads): (ns, 3) mesh nodes ordered so the
    normal points out of the body, their areas (ns,) and outward unit normals (ns, 3)."""
    from gdem_fracture.mesh.checks import FACE_NODES, boundary_faces

    _, sf_tet, sf_local = boundary_faces(mesh.tets)
    faces = mesh.tets[sf_tet[:, None], FACE_NODES[sf_local]]
    p = mesh.points[faces]
    c = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    nrm = np.linalg.norm(c, axis=1)
    return faces, 0.5 * nrm, c / nrm[:, None]


class ContinuumSystem:
    """Continuous linear-tet FEM on the same mesh: shared nodes, no bonds."""

    kind = "continuum"

    def __init__(self, mesh: TetMesh, material: MaterialSpec, corotational: bool = True, bodies=()):
        elastic_body(self, mesh, material, corotational, bodies)
        self.geometry = TetGeometry.from_mesh(mesh)
        self.n_nodes = mesh.n_points
        self.n_tets = mesh.n_tets
        self.n_bonds = 0
        self.failure = None
        self.node_of = np.ascontiguousarray(mesh.tets.T.reshape(-1), dtype=np.int64)  # exploded a*T+t -> node
        order = np.argsort(self.node_of, kind="stable")
        counts = np.bincount(self.node_of, minlength=self.n_nodes)
        self.indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.members = order.astype(np.int64)
        if self.tet_material.uniform:
            vol4 = np.tile(self.geometry.volume / 4.0, 4)
            self.mass = material.density * np.bincount(self.node_of, weights=vol4, minlength=self.n_nodes)
        else:
            m4 = np.tile(self.tet_material.density * self.geometry.volume / 4.0, 4)
            self.mass = np.bincount(self.node_of, weights=m4, minlength=self.n_nodes)
        self.reference = np.ascontiguousarray(mesh.points.T)
        self.mesh_node = np.arange(self.n_nodes, dtype=np.int64)
        self.cells = mesh.tets.astype(np.int64)
        self.surface_faces, self.surface_area, self.surface_normal = shared_node_surface(mesh)
        self.surface_nodes = self.surface_faces
        n_exp = self.node_of.shape[0]
        self._energy = np.zeros(self.n_tets)
        self._no_energy = np.zeros(0)
        self._bsr = None
        self._n_exp = n_exp
        self._u_exp = self._f_exp = None  # the element path's exploded copies, made when first used
        # what the energies count (None: everything); a rank of a distributed run counts its own
        # tets (the element path) or its own nodes (the small-strain product), gdem_fracture.parallel
        self.counted_tets = self.counted_nodes = None
        if not self.corotational:
            # small strain: f = -K u with the assembled stiffness in 3x3 node blocks (our own
            # compiled product; no exploded copies, no gather or scatter)
            indptr, indices, slot = ck.bsr_structure(mesh.tets, self.n_nodes)
            vals = np.zeros((9, indices.shape[0]))
            for volume, lam, mu in self.tet_material.passes(self.geometry.volume):
                ck.assemble_bsr(slot, self.geometry.grad, volume, lam, mu, vals)
            self._bsr = (indptr, indices, vals)

    def forces(self, u: np.ndarray, f: np.ndarray, with_energy: bool = False) -> Energies | None:
        if self._bsr is not None and not self.corotational:
            ck.bsr_forces(*self._bsr, u, f)
            if not with_energy:
                return None
            if self.counted_nodes is not None:  # -1/2 u.f over the counted nodes: their share of 1/2 u.K.u
                m = self.counted_nodes
                return Energies(tet_strain=float(-0.5 * np.sum(u[:, m] * f[:, m])))
            return Energies(tet_strain=float(ck.half_dot(u, f)))
        if self._u_exp is None:
            self._u_exp = np.zeros((3, self._n_exp))
            self._f_exp = np.zeros((3, self._n_exp))
        ck.gather(u, self.node_of, self._u_exp)
        g = self.geometry
        energy = self._energy if with_energy else self._no_energy
        if self.tet_material.uniform:
            element_forces(self._u_exp, self._f_exp, g.grad, g.volume, self.lam, self.mu, self.corotational, energy,
                           NO_STRESS)
        else:
            tet_forces(self, self._u_exp, self._f_exp, self.corotational, energy)
        ck.scatter_sum(self._f_exp, self.indptr, self.members, f)
        if not with_energy:
            return None
        return Energies(tet_strain=float(energy.sum() if self.counted_tets is None else energy[self.counted_tets].sum()))

    def fail_bonds(self, u, time) -> list[tuple]:
        return []

    def history(self) -> dict[str, np.ndarray]:
        return {}

    def restore_history(self, data) -> None:
        pass
