"""Generic discrete structure: nodes, bars, lumped masses, supports, springs, wind sections.

Data only plus vectorised force/tangent evaluation; the catenary builder (:mod:`.formfinding`)
and the closed-form test structures (:func:`taut_wire`) fill it; :mod:`.integrator` solves it.
DOF numbering: node n has DOFs 3n, 3n+1, 3n+2 (X, Y, Z). Builders number nodes so that the
bandwidth is small (the catenary interleaves contact and messenger nodes by X).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from . import aerodynamics
from .aerodynamics import AeroGroup, AeroLayout, AeroTable  # noqa: F401 (AeroGroup: the builders')
from .elements import bar_axial_force, bar_geometry, bar_strain_energy, bar_tangent_blocks
from .parameters import GRAVITY


@dataclass
class Structure:
    """A bar structure in its reference configuration ``x0`` (flattened, shape (3·n_nodes,)).

    Bars 0…n_cable−1 are cables, n_cable… are tension-only (droppers). Springs act on single
    DOFs: f = k (x − x0) + preload. ``f_const`` is the constant external load (gravity).
    Anchored bars (steady arms): a bar from a fixed hinge ``anchor_xyz[g]`` to the free node
    ``anchor_node[g]``, the same bar element as the others (N = k(l − l0), either sign), its
    3×3 tangent block k e eᵀ + (N/l)(I − e eᵀ) on that node alone (none by default).
    """

    x0: np.ndarray
    mass: np.ndarray
    fixed: np.ndarray
    elem_a: np.ndarray
    elem_b: np.ndarray
    elem_l0: np.ndarray
    elem_k: np.ndarray
    n_cable: int
    spring_dof: np.ndarray
    spring_k: np.ndarray
    spring_preload: np.ndarray
    f_const: np.ndarray
    aero_groups: list = field(default_factory=list)
    n_wind_points: int = 0
    #: the fast path's wire velocity of the aerodynamic force (``CatenaryParams.aero_velocity``)
    aero_velocity: str = "predictor"
    anchor_node: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    anchor_xyz: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    anchor_l0: np.ndarray = field(default_factory=lambda: np.zeros(0))
    anchor_k: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self):
        self.n_dof = self.x0.shape[0]
        comp = np.arange(3)
        self._da = (3 * self.elem_a[:, None] + comp).ravel()
        self._db = (3 * self.elem_b[:, None] + comp).ravel()
        # node-level gather indices and COO pattern of the 6×6 element blocks
        ea = 3 * self.elem_a[:, None] + comp          # (E, 3)
        eb = 3 * self.elem_b[:, None] + comp
        dofs = np.concatenate([ea, eb], axis=1)        # (E, 6)
        self._coo_rows = np.repeat(dofs, 6, axis=1).ravel()
        self._coo_cols = np.tile(dofs, (1, 6)).ravel()
        self.bandwidth = int(np.max(np.abs(dofs[:, :, None] - dofs[:, None, :]))) if dofs.size else 0
        if self.anchor_node.size:             # a node's 3×3 block
            self.bandwidth = max(self.bandwidth, 2)
        self.free = ~self.fixed
        # fast path: cable k joins node k and node k + stride (chains, interleaved if stride > 1),
        # so gathers and scatters are slices; tension-only bars must touch distinct nodes
        nc = self.n_cable
        #: > 0 when cable k joins node k and node k + stride for every cable (see above)
        self.cable_stride = 0
        if nc and np.array_equal(self.elem_a[:nc], np.arange(nc)):
            stride = int(self.elem_b[0] - self.elem_a[0])
            if stride > 0 and np.all(self.elem_b[:nc] - self.elem_a[:nc] == stride) \
                    and nc + stride == self.n_dof // 3:
                ends = np.concatenate([self.elem_a[nc:], self.elem_b[nc:]])
                if np.unique(ends).size == ends.size:
                    self.cable_stride = stride
        self._aero = None

    # -- forces --------------------------------------------------------------------------------
    def bar_state(self, x: np.ndarray):
        """d (E,3), l (E,), N (E,) of all bars at positions ``x`` (flattened)."""
        X = x.reshape(-1, 3)
        if self.cable_stride:
            nc, st = self.n_cable, self.cable_stride
            d = np.empty((self.elem_a.size, 3))
            np.subtract(X[st:], X[:nc], out=d[:nc])
            if nc < d.shape[0]:
                np.subtract(X[self.elem_b[nc:]], X[self.elem_a[nc:]], out=d[nc:])
            l = np.sqrt(np.einsum("ij,ij->i", d, d))
        else:
            d, l = bar_geometry(X[self.elem_a], X[self.elem_b])
        n = bar_axial_force(l, self.elem_l0, self.elem_k, self.n_cable)
        return d, l, n

    def _scatter(self, fe: np.ndarray) -> np.ndarray:
        """Nodal vector of bar end forces: +fe at node b, −fe at node a; fe shape (E, 3)."""
        if self.cable_stride:
            nc, st = self.n_cable, self.cable_stride
            f = np.zeros((self.n_dof // 3, 3))
            f[st:] += fe[:nc]
            f[:nc] -= fe[:nc]
            if nc < fe.shape[0]:
                f[self.elem_b[nc:]] += fe[nc:]      # distinct nodes: fancy add is exact
                f[self.elem_a[nc:]] -= fe[nc:]
            return f.ravel()
        if not fe.size:                       # no bars (an anchored-bar test structure)
            return np.zeros(self.n_dof)
        flat = fe.ravel()
        return np.bincount(self._db, flat, self.n_dof) - np.bincount(self._da, flat, self.n_dof)

    def internal_force(self, x: np.ndarray):
        """[N] internal force vector (bars + springs + anchored bars) at ``x``; returns
        (f, d, l, N) of the bars."""
        d, l, n = self.bar_state(x)
        f = self._scatter(d * (n / l)[:, None])
        s = self.spring_dof
        f[s] += self.spring_k * (x[s] - self.x0[s]) + self.spring_preload
        if self.anchor_node.size:
            da, la, na = self.anchor_state(x)
            f3 = f.reshape(-1, 3)
            f3[self.anchor_node] += da * (na / la)[:, None]    # distinct nodes: exact
        return f, d, l, n

    def anchor_state(self, x: np.ndarray):
        """d (G,3) [m] hinge → node, l (G,) [m], N (G,) [N] (tension > 0) of the anchored bars
        at positions ``x``."""
        d, l = bar_geometry(self.anchor_xyz, x.reshape(-1, 3)[self.anchor_node])
        return d, l, bar_axial_force(l, self.anchor_l0, self.anchor_k, l.size)

    def anchor_tangent(self, x: np.ndarray) -> sp.csr_matrix:
        """[N/m] the anchored bars' tangent (n_dof, n_dof): their 3×3 blocks at their nodes."""
        d, l, n = self.anchor_state(x)
        blocks = bar_tangent_blocks(d, l, n, self.anchor_k)
        dofs = 3 * self.anchor_node[:, None] + np.arange(3)
        rows = np.repeat(dofs, 3, axis=1).ravel()
        cols = np.tile(dofs, (1, 3)).ravel()
        return sp.coo_matrix((blocks.ravel(), (rows, cols)), shape=(self.n_dof, self.n_dof))

    def cable_internal_force(self, x: np.ndarray) -> np.ndarray:
        """[N] internal force vector of the cables alone (no tension-only bars, no springs)."""
        X = x.reshape(-1, 3)
        nc = self.n_cable
        if self.cable_stride:
            d = X[self.cable_stride:] - X[:nc]
        else:
            d = X[self.elem_b[:nc]] - X[self.elem_a[:nc]]
        l = np.sqrt(np.einsum("ij,ij->i", d, d))
        fe = d * (self.elem_k[:nc] * (l - self.elem_l0[:nc]) / l)[:, None]
        if self.cable_stride:
            f = np.zeros((self.n_dof // 3, 3))
            f[self.cable_stride:] += fe
            f[:nc] -= fe
            return f.ravel()
        flat = fe.ravel()
        da, db = self._da[:3 * nc], self._db[:3 * nc]
        return np.bincount(db, flat, self.n_dof) - np.bincount(da, flat, self.n_dof)

    def cable_tangent(self, x: np.ndarray) -> sp.csr_matrix:
        """[N/m] tangent stiffness of the cables alone at ``x``, sparse (n_dof, n_dof)."""
        d, l, n = self.bar_state(x)
        nc = self.n_cable
        blocks = bar_tangent_blocks(d[:nc], l[:nc], n[:nc], self.elem_k[:nc])
        e6 = np.empty((nc, 6, 6))
        e6[:, :3, :3] = blocks
        e6[:, 3:, 3:] = blocks
        e6[:, :3, 3:] = -blocks
        e6[:, 3:, :3] = -blocks
        m = 36 * nc
        return sp.coo_matrix((e6.ravel(), (self._coo_rows[:m], self._coo_cols[:m])),
                             shape=(self.n_dof, self.n_dof)).tocsr()

    def tangent(self, x: np.ndarray) -> sp.csr_matrix:
        """[N/m] tangent stiffness (bars + springs) at ``x``, sparse (n_dof, n_dof)."""
        d, l, n = self.bar_state(x)
        kt = self.elem_k.copy()
        if self.n_cable < kt.shape[0]:
            kt[self.n_cable:] = np.where(n[self.n_cable:] > 0.0, kt[self.n_cable:], 0.0)
        blocks = bar_tangent_blocks(d, l, n, kt)            # (E,3,3)
        e6 = np.empty((blocks.shape[0], 6, 6))
        e6[:, :3, :3] = blocks
        e6[:, 3:, 3:] = blocks
        e6[:, :3, 3:] = -blocks
        e6[:, 3:, :3] = -blocks
        k = sp.coo_matrix((e6.ravel(), (self._coo_rows, self._coo_cols)),
                          shape=(self.n_dof, self.n_dof)).tocsr()
        spring = sp.coo_matrix((self.spring_k, (self.spring_dof, self.spring_dof)),
                               shape=(self.n_dof, self.n_dof))
        if self.anchor_node.size:
            return (k + spring + self.anchor_tangent(x)).tocsr()
        return (k + spring).tocsr()

    def strain_energy(self, x: np.ndarray) -> float:
        """[J] elastic energy of bars and springs relative to the spring reference."""
        _, l, _ = self.bar_state(x)
        s = self.spring_dof
        du = x[s] - self.x0[s]
        e = bar_strain_energy(l, self.elem_l0, self.elem_k, self.n_cable) + float(
            np.dot(0.5 * self.spring_k * du + self.spring_preload, du))
        if self.anchor_node.size:
            _, la, _ = self.anchor_state(x)
            e += bar_strain_energy(la, self.anchor_l0, self.anchor_k, la.size)
        return e

    @property
    def aero_layout(self) -> AeroLayout | None:
        """The wind elements, every group's in bar order (:class:`~.aerodynamics.AeroLayout`,
        made at first use); None without wind sections."""
        if self._aero is None and self.aero_groups:
            self._aero = aerodynamics.aero_layout(self.aero_groups, self.elem_a, self.elem_b,
                                                  self.n_cable, self.cable_stride, self.n_dof)
        return self._aero

    def wind_at_elements(self, wind: np.ndarray) -> np.ndarray:
        """[m/s] wind interpolated linearly along X to the wind-element midpoints (E_w, 3)
        (:func:`~.aerodynamics.wind_at_elements`)."""
        return aerodynamics.wind_at_elements(self.aero_layout, wind)

    def aero_force(self, x: np.ndarray, v: np.ndarray, wind_mid: np.ndarray) -> np.ndarray:
        """[N] nodal aerodynamic forces for the element wind ``wind_mid`` (from
        :meth:`wind_at_elements`): :func:`~.aerodynamics.nodal_force` (0 without wind
        sections)."""
        if not self.aero_groups:
            return np.zeros(self.n_dof)
        return aerodynamics.nodal_force(self.aero_layout, v, wind_mid)

    def aero_linearisation(self, v: np.ndarray, wind_mid: np.ndarray):
        """(nodal force, lin): :func:`~.aerodynamics.nodal_linearisation`."""
        return aerodynamics.nodal_linearisation(self.aero_layout, v, wind_mid)

    def aero_force_linear(self, v: np.ndarray, wind_mid: np.ndarray, lin: np.ndarray):
        """[N] :func:`~.aerodynamics.nodal_force_linear`."""
        return aerodynamics.nodal_force_linear(self.aero_layout, v, wind_mid, lin)


def taut_wire(length: float, tension: float, mass_per_length: float, ea: float, n_elements: int,
              gravity: bool = False, diameter: float = 0.0, air_density: float = 1.225,
              table: AeroTable | None = None) -> Structure:
    """A straight wire along X between two fixed ends, pre-tensioned to ``tension`` [N].

    Closed-form test structure: string frequencies, sag, point load, crosswind. The straight
    configuration is an equilibrium without gravity; with ``gravity=True`` the constant load
    is the lumped self-weight and the statics must be solved. Two wind points at the ends.
    """
    n_nodes = n_elements + 1
    xs = np.linspace(0.0, length, n_nodes)
    x0 = np.zeros((n_nodes, 3))
    x0[:, 0] = xs
    h = length / n_elements
    l0 = np.full(n_elements, h / (1.0 + tension / ea))
    node_mass = np.full(n_nodes, mass_per_length * h)
    node_mass[[0, -1]] *= 0.5
    mass = np.repeat(node_mass, 3)
    fixed = np.zeros(3 * n_nodes, dtype=bool)
    fixed[:3] = fixed[-3:] = True
    f_const = np.zeros(3 * n_nodes)
    if gravity:
        f_const[2::3] = -GRAVITY * node_mass
    groups = []
    if table is not None:
        elements = np.arange(n_elements)
        xm = 0.5 * (xs[:-1] + xs[1:])
        ny = np.tile([0.0, 1.0, 0.0], (n_elements, 1))
        groups.append(AeroGroup(table, elements, ny, np.full(n_elements, 0.5 * air_density * diameter * h),
                                np.zeros(n_elements, dtype=int), np.ones(n_elements, dtype=int),
                                xm / length))
    return Structure(
        x0=x0.ravel(), mass=mass, fixed=fixed, elem_a=np.arange(n_elements),
        elem_b=np.arange(1, n_nodes), elem_l0=l0, elem_k=ea / l0, n_cable=n_elements,
        spring_dof=np.zeros(0, dtype=int), spring_k=np.zeros(0), spring_preload=np.zeros(0),
        f_const=f_const, aero_groups=groups, n_wind_points=2 if table is not None else 0)
