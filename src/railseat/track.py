"""Track finite-element model: a Timoshenko rail on discrete fastenings, trackbed, subsoil.

One rail (vertical plane). Deflection w is positive **downwards** (the direction of the
wheel load), θ = dw/dx in the Euler–Bernoulli limit; a fastening force (rail seat load) is
positive in compression.

- **Rail**: 2-node Timoshenko elements, DOFs [w₁, θ₁, w₂, θ₂], the shear-locking-free
  element of Friedman & Kosmatka (1993) with interdependent interpolation; Φ = 12EI/(κGAL²).
  Φ = 0 gives the Euler–Bernoulli element: ``rail_model="rayleigh"`` keeps the rotary
  inertia ρI, ``rail_model="euler"`` drops it (the pure Euler–Bernoulli beam).
- **Fastenings**: Kelvin elements (k_f, c_f) at x_i = i·a between the rail node at x_i and
  the trackbed node below it (or a fixed base when ``track.base == "rigid"``).
- **Trackbed**: Euler–Bernoulli beam (E_t, ρ_t, b×h section) with one element per bay and
  Rayleigh damping matched to ζ_t at two reference frequencies.
- **Subsoil**: spring-dampers (k_s, c_s) under every trackbed node, or smeared into a
  Winkler foundation k_s/a under the trackbed beam (``distribution = "continuous"``).
- **Ballasted track** (``base = "ballasted"``): a sleeper mass M_s under each rail seat on a
  ballast block M_b through (k_b, c_b); neighbouring blocks coupled by shear (k_w, c_w);
  each block on the subgrade spring-damper (k_s, c_s) — the five-parameter ballast model
  of Zhai, Wang & Lin (2004). One vertical DOF per sleeper and per block.
- **Floating slab** (``base = "floating-slab"``): Euler–Bernoulli slab segments of length
  L_s = n·a with free joints midway between fastenings (at x = (k·n − ½)·a), each resting
  on isolators (k_i, c_i) at spacing s_i (the first s_i/2 from the segment's end) on a rigid
  invert; slab nodes at the fastenings, the isolators and the segment ends; Rayleigh
  damping ζ per segment.

Every DOF has a position ``dof_x`` and a layer number ``dof_layer`` (0 rail, 1 the support
under the fastenings, 2 the ballast), from which the solver orders the system along the
track; the solver does not care which layers made it.

References
----------
Z. Friedman, J.B. Kosmatka, "An improved two-node Timoshenko beam finite element",
Computers & Structures 47(3):473–481, 1993.
W. Zhai, K. Wang, J. Lin, "Modelling and experiment of railway ballast vibrations",
J. Sound Vib. 270:673–683, 2004.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np

from railseat import kernel
from railseat._memo import remember
from railseat.params import ParameterError, Track
from railseat.units import quantity

__all__ = [
    "RAIL_MODELS", "CooMatrix", "TrackModel", "build_track", "euler_element", "static_reach",
    "timoshenko_element", "timoshenko_shape", "with_absorbing_ends", "with_fastening_pads",
]

#: Rail beam theories of :func:`build_track`.
RAIL_MODELS = ("timoshenko", "rayleigh", "euler")


def timoshenko_element(EI: float, kGA: float, rhoA: float, rhoI: float, L: float,
                       euler: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and consistent mass matrices of the Friedman–Kosmatka element.

    Parameters
    ----------
    EI : float
        Bending stiffness [N·m²].
    kGA : float
        Shear stiffness κGA [N] (ignored when ``euler``).
    rhoA, rhoI : float
        Mass per length [kg/m] and rotary inertia per length ρI [kg·m].
    L : float
        Element length [m].
    euler : bool
        Φ = 0 (Euler–Bernoulli); rotary inertia kept if ``rhoI`` > 0.

    Returns
    -------
    K, M : numpy.ndarray
        4×4 matrices for DOFs [w₁, θ₁, w₂, θ₂] (units N/m, N, N·m … consistent with SI).
    """
    P = 0.0 if euler else 12.0 * EI / (kGA * L * L)
    c = EI / ((1.0 + P) * L**3)
    K = c * np.array([
        [12, 6 * L, -12, 6 * L],
        [6 * L, (4 + P) * L * L, -6 * L, (2 - P) * L * L],
        [-12, -6 * L, 12, -6 * L],
        [6 * L, (2 - P) * L * L, -6 * L, (4 + P) * L * L],
    ])
    P2 = P * P
    m11 = 70 * P2 + 147 * P + 78
    m12 = (35 * P2 + 77 * P + 44) * L / 4
    m13 = 35 * P2 + 63 * P + 27
    m14 = -(35 * P2 + 63 * P + 26) * L / 4
    m22 = (7 * P2 + 14 * P + 8) * L * L / 4
    m24 = -(7 * P2 + 14 * P + 6) * L * L / 4
    Mt = np.array([
        [m11, m12, m13, m14],
        [m12, m22, -m14, m24],
        [m13, -m14, m11, -m12],
        [m14, m24, -m12, m22],
    ])
    r12 = (3 - 15 * P) * L
    r22 = (10 * P2 + 5 * P + 4) * L * L
    r24 = (5 * P2 - 5 * P - 1) * L * L
    Mr = np.array([
        [36, r12, -36, r12],
        [r12, r22, -r12, r24],
        [-36, -r12, 36, -r12],
        [r12, r24, -r12, r22],
    ])
    M = rhoA * L / (210 * (1 + P) ** 2) * Mt + rhoI / (30 * (1 + P) ** 2 * L) * Mr
    return K, M


def euler_element(EI: float, rhoA: float, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Euler–Bernoulli beam element (no rotary inertia): K and consistent M, 4×4."""
    return timoshenko_element(EI, 1.0, rhoA, 0.0, L, euler=True)


def timoshenko_shape(xi: np.ndarray, L: float, phi: float) -> np.ndarray:
    """Deflection shape functions of the Friedman–Kosmatka element at ξ = s/L ∈ [0, 1].

    Returns an array (..., 4) of N_w1…N_w4 so that w(ξ) = N·[w₁, θ₁, w₂, θ₂]. Φ = 0 gives
    the cubic Hermite functions.
    """
    xi = np.asarray(xi, dtype=float)
    a = 1.0 / (1.0 + phi)
    x2, x3 = xi * xi, xi**3
    return np.stack([
        a * (2 * x3 - 3 * x2 - phi * xi + 1 + phi),
        a * L * (x3 - (2 + phi / 2) * x2 + (1 + phi / 2) * xi),
        a * (-2 * x3 + 3 * x2 + phi * xi),
        a * L * (x3 - (1 - phi / 2) * x2 - (phi / 2) * xi),
    ], axis=-1)


@dataclass(frozen=True, eq=False)
class CooMatrix:
    """A sparse matrix as coordinates (row, col, data), duplicates summed and zeros dropped:
    what :func:`build_track` assembles.

    Why not a scipy.sparse matrix: importing scipy.sparse costs about 0.17 s of every
    run's start-up, and a run needs only the coordinates (the solver builds band storage
    from them). scipy's matrices are made on demand — :meth:`tocsr`, :meth:`tocsc`; the
    products ``A @ x``, ``x @ A``, sums and differences, indexing and :meth:`toarray` work
    as on a scipy matrix (through scipy, except the products).
    """

    row: np.ndarray
    col: np.ndarray
    data: np.ndarray
    shape: tuple[int, int]

    __array_ufunc__ = None  # `x @ A` with a numpy x comes to __rmatmul__

    @classmethod
    def from_triplets(cls, row, col, data, shape) -> CooMatrix:
        """Duplicates summed, exact zeros dropped, entries in row-major order."""
        return cls.from_shared_triplets(row, col, [data], shape)[0]

    @classmethod
    def from_shared_triplets(cls, row, col, datas, shape) -> list[CooMatrix]:
        """One matrix per array of ``datas`` on the same coordinates (a model's K, C and M
        from one assembly), each as :meth:`from_triplets` gives it: the coordinates'
        duplicates are found once for all of them."""
        row, col = np.asarray(row, np.int64).ravel(), np.asarray(col, np.int64).ravel()
        datas = [np.asarray(d, float).ravel() for d in datas]
        shape = (int(shape[0]), int(shape[1]))
        key, inv = np.unique(row * shape[1] + col, return_inverse=True)
        inv = inv.ravel()
        out = []
        for data in datas:
            vals = np.bincount(inv, weights=data, minlength=key.size)
            keep = vals != 0.0
            k = key[keep]
            out.append(cls(k // shape[1], k % shape[1], vals[keep], shape))
        return out

    @property
    def nnz(self) -> int:
        return int(self.data.size)

    def tocoo(self) -> CooMatrix:
        return self

    def tocsr(self):
        import scipy.sparse as sp

        return sp.csr_matrix((self.data, (self.row, self.col)), shape=self.shape)

    def tocsc(self):
        return self.tocsr().tocsc()

    def toarray(self) -> np.ndarray:
        out = np.zeros(self.shape)
        out[self.row, self.col] = self.data
        return out

    def diagonal(self) -> np.ndarray:
        d = np.zeros(min(self.shape))
        on = self.row == self.col
        d[self.row[on]] = self.data[on]
        return d

    def __matmul__(self, x):
        x = np.asarray(x, dtype=float)
        out = np.zeros((self.shape[0], *x.shape[1:]))
        np.add.at(out, self.row, self.data.reshape(-1, *([1] * (x.ndim - 1))) * x[self.col])
        return out

    def __rmatmul__(self, x):
        x = np.asarray(x, dtype=float)
        return (CooMatrix(self.col, self.row, self.data, self.shape[::-1]) @ x.T).T

    def __getitem__(self, key):
        return self.tocsr()[key]

    def __add__(self, other):
        return self.tocsr() + (other.tocsr() if isinstance(other, CooMatrix) else other)

    def __sub__(self, other):
        return self.tocsr() - (other.tocsr() if isinstance(other, CooMatrix) else other)

    __radd__ = __add__

    def __rsub__(self, other):
        return other - self.tocsr()


@dataclass(frozen=True)
class TrackModel:
    """Assembled track: sparse K, C, M, node and fastening layout, shape functions.

    DOF order: rail nodes (w, θ) left to right, then trackbed nodes (w, θ). The rail runs
    from the first to the last fastening, x = 0 … n_bays·a.

    Attributes
    ----------
    track : Track
    n_bays, elements_per_bay : int
    rail_x : numpy.ndarray
        Rail node coordinates [m].
    fastening_x : numpy.ndarray
        Fastening coordinates [m].
    K, C, M : CooMatrix
        Stiffness [N/m], damping [N·s/m], mass [kg] (consistent), n_dof × n_dof
        (``.tocsr()`` for scipy's matrix).
    fastening_rail_dof, fastening_base_dof : numpy.ndarray
        Global index of the rail w-DOF above each fastening and of the support w-DOF
        below it (trackbed, sleeper or slab; −1 on a rigid base).
    fastening_stiffness, fastening_damping : numpy.ndarray
        Each fastening's stiffness [N/m] and damping [N·s/m] as assembled into K and C
        (the track's values everywhere, unless changed by :func:`with_fastening_pads`):
        what the rail seat loads are computed with.
    phi : float
        Shear parameter Φ of the rail elements (0 for Euler–Bernoulli).
    dof_x, dof_layer : numpy.ndarray
        Position [m] and layer (0 rail, 1 support, 2 ballast) of every DOF.
    """

    track: Track
    n_bays: int
    elements_per_bay: int
    rail_x: np.ndarray
    fastening_x: np.ndarray
    K: CooMatrix
    C: CooMatrix
    M: CooMatrix
    fastening_rail_dof: np.ndarray
    fastening_base_dof: np.ndarray
    phi: float
    fastening_stiffness: np.ndarray
    fastening_damping: np.ndarray
    rail_model: str = "timoshenko"
    dof_x: np.ndarray | None = None
    dof_layer: np.ndarray | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom."""
        return self.K.shape[0]

    @property
    def spacing(self) -> float:
        """Fastening spacing a [m]."""
        return self.track.fastening.spacing

    @property
    def period_bays(self) -> int:
        """Bays per period of the track along x (1; a floating slab's segment length in
        bays)."""
        return self.track.period_bays

    @property
    def element_length(self) -> float:
        """Rail element length [m]."""
        return self.spacing / self.elements_per_bay

    @property
    def length(self) -> float:
        """Length of the modelled track [m]."""
        return float(self.rail_x[-1] - self.rail_x[0])

    @property
    def rigid_base(self) -> bool:
        """Whether the fastenings sit on a fixed base."""
        return self.track.base == "rigid"

    def rail_shape(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rail DOF indices and shape-function weights for w at positions x.

        Returns ``(dofs, weights)``, both shaped (len(x), 4), with w(x) = Σ weights·u[dofs].
        Positions outside the rail raise ``ValueError``.
        """
        x = np.atleast_1d(np.asarray(x, dtype=float))
        L = self.element_length
        if np.any(x < self.rail_x[0] - 1e-12) or np.any(x > self.rail_x[-1] + 1e-12):
            raise ValueError(
                f"position(s) {x.min():g}…{x.max():g} m outside the rail "
                f"{self.rail_x[0]:g}…{self.rail_x[-1]:g} m"
            )
        n_el = self.rail_x.size - 1
        e = np.clip(np.floor((x - self.rail_x[0]) / L).astype(int), 0, n_el - 1)
        xi = (x - self.rail_x[e]) / L
        dofs = np.stack([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3], axis=-1)
        return dofs, timoshenko_shape(xi, L, self.phi)

    def load_vector(self, positions, loads) -> np.ndarray:
        """Consistent nodal load vector(s) of point loads on the rail [N].

        ``positions`` [m] and ``loads`` [N] broadcast together; returns (n_dof,).
        """
        positions, loads = np.broadcast_arrays(np.asarray(positions, float),
                                               np.asarray(loads, float))
        F = np.zeros(self.n_dof)
        dofs, w = self.rail_shape(positions.ravel())
        np.add.at(F, dofs.ravel(), (w * loads.ravel()[:, None]).ravel())
        return F

    def unit_load_matrix(self, positions):
        """Sparse (n_dof, n_pos) matrix (scipy CSC) whose column j is the load vector of
        1 N at x_j."""
        import scipy.sparse as sp

        positions = np.atleast_1d(np.asarray(positions, float))
        dofs, w = self.rail_shape(positions)
        cols = np.repeat(np.arange(positions.size), 4)
        return sp.csc_matrix((w.ravel(), (dofs.ravel(), cols)),
                             shape=(self.n_dof, positions.size))

    def rail_deflection(self, u: np.ndarray, x) -> np.ndarray:
        """Rail deflection at x [m] from the DOF vector(s) u (n_dof,) or (n_dof, k)."""
        dofs, w = self.rail_shape(x)
        return np.einsum("pj,pj...->p...", w, u[dofs])

    @property
    def uniform_pads(self) -> bool:
        """Whether every fastening has the same stiffness and damping (the track then
        repeats itself bay by bay, or segment by segment)."""
        k, c = self.fastening_stiffness, self.fastening_damping
        return bool(np.all(k == k[0]) and np.all(c == c[0]))

    def fastening_forces(self, u: np.ndarray, v: np.ndarray | None = None) -> np.ndarray:
        """Rail seat loads k_i(w_r − w_b) + c_i(ẇ_r − ẇ_b) [N], compression positive, with
        each fastening's own stiffness k_i and damping c_i as assembled
        (:attr:`fastening_stiffness`, :attr:`fastening_damping`).

        ``u`` (and ``v``) may be (n_dof,) or (n_dof, k); returns (n_fastening,) or (n_f, k).
        """
        rel = u[self.fastening_rail_dof]
        if not self.rigid_base:
            rel = rel - u[self.fastening_base_dof]
        extra = (slice(None),) + (None,) * (rel.ndim - 1)
        out = self.fastening_stiffness[extra] * rel
        if v is not None and np.any(self.fastening_damping):
            relv = v[self.fastening_rail_dof]
            if not self.rigid_base:
                relv = relv - v[self.fastening_base_dof]
            out = out + self.fastening_damping[extra] * relv
        return out

    def derived(self, key, make):
        """What ``make()`` builds from this model, kept by the model under ``key`` (a few
        keys: the runs of a study on this model share its time-step layouts,
        :func:`railseat.solver.track_layouts`); bounded, so a sweep over time steps does
        not grow it without end."""
        store = self._cache.setdefault("derived", {})
        return remember(store, key, make, DERIVED_KEPT)

    def factorized_stiffness(self) -> tuple[np.ndarray, np.ndarray]:
        """Banded Cholesky factor of K with the DOFs in track order (:func:`track_dof_order`,
        a narrow band), cached: (permutation, factor in LAPACK upper band storage)."""
        if "chol" not in self._cache:
            perm = track_dof_order(self)
            try:
                U = kernel.cholesky_banded(kernel.upper_band(self.K, order=perm))
            except kernel.NotPositiveDefinite as exc:
                raise ParameterError(
                    f"track {self.track.name!r}: its stiffness matrix is {exc.args[0]}, so it "
                    "has no static equilibrium: a layer without support or a stiffness "
                    "that is not positive; check the track's stiffnesses") from None
            self._cache["chol"] = perm, U
        return self._cache["chol"]

    def solve_static(self, F: np.ndarray) -> np.ndarray:
        """Static displacements K u = F for one or several load vectors (columns)."""
        F = np.asarray(F, dtype=float)
        perm, U = self.factorized_stiffness()
        x = np.empty_like(F)
        x[perm] = kernel.cho_solve_banded(U, F[perm])
        return x


#: Most of what a model keeps of :meth:`TrackModel.derived` at once.
DERIVED_KEPT = 8


def with_fastening_pads(model: TrackModel, stiffness, damping=None) -> TrackModel:
    """The model with its fastenings' stiffness [N/m] (and damping [N·s/m]) set rail seat
    by rail seat: one value per fastening (or one value for all), each a number [SI] or a
    text with its unit ("25 MN/m"), checked like a parameter file's value, replacing the
    track's (``model.track`` stays the track's set: its fastening values are those the
    pads had before). The fastening elements of K and C are changed by the difference (the rest of
    the model stays to the bit); the rail seat loads then use these values
    (:meth:`TrackModel.fastening_forces`, and the kernel's output). Such a track does not
    repeat itself bay by bay: a moving window of it is refused
    (:class:`railseat.solver.CoupledSystem`)."""
    n = model.fastening_x.size

    def per_seat(value, name: str) -> np.ndarray:
        # a value with its unit ("25 MN/m"), a number [SI], or one a fastening; each
        # checked like a parameter file's (units.quantity: unit and plausible range)
        values = [value] if isinstance(value, str) or np.ndim(value) == 0 else list(value)
        if len(values) not in (1, n):
            raise ParameterError(f"fastening {name}: one value, or one for each of the "
                                 f"model's {n} fastenings; got {len(values)}")
        x = np.array([quantity(f"fastening_{name}", v, label=f"fastening {name}")
                      for v in values], dtype=float)
        return np.broadcast_to(x, (n,)).copy()

    k = per_seat(stiffness, "stiffness")
    c = model.fastening_damping.copy() if damping is None else per_seat(damping, "damping")
    for name, x in (("stiffness", k), ("damping", c)):
        if not np.all(np.isfinite(x)) or np.any(x < 0) or (name == "stiffness"
                                                          and np.any(x <= 0)):
            raise ParameterError(f"fastening {name}: every rail seat's value must be "
                                 f"{'positive' if name == 'stiffness' else 'non-negative'} "
                                 f"and finite, got {x.min():g} … {x.max():g}")
    dk, dc = k - model.fastening_stiffness, c - model.fastening_damping
    trip = []  # (rows, cols, Δk, Δc) of the Kelvin elements' change
    _kelvin(lambda r, cc, kk, cd=0.0, m=0.0: trip.append(
        (r, cc, np.broadcast_to(kk, np.shape(r)), np.broadcast_to(cd, np.shape(r)))),
        model.fastening_rail_dof, model.fastening_base_dof, dk, dc)
    rows = np.concatenate([t[0] for t in trip])
    cols = np.concatenate([t[1] for t in trip])

    def changed(A, j):
        A = A.tocoo()
        return CooMatrix.from_triplets(np.concatenate([A.row, rows]),
                                       np.concatenate([A.col, cols]),
                                       np.concatenate([A.data] + [t[j] for t in trip]),
                                       A.shape)

    return dataclasses.replace(model, K=changed(model.K, 2), C=changed(model.C, 3),
                               fastening_stiffness=k, fastening_damping=c, _cache={})


#: Grid of DOF positions: 1 / POSITION_GRID of an element length.
POSITION_GRID = 10**6


def position_key(track_model) -> np.ndarray:
    """Each DOF's position as an integer on a grid of 1e-6 element lengths: DOFs at one x
    (computed by different sums, an ulp apart) tie exactly, so orderings and translations
    built on it are exact on a periodic track."""
    return np.round(track_model.dof_x / track_model.element_length
                    * POSITION_GRID).astype(np.int64)


def track_dof_order(track_model) -> np.ndarray:
    """DOF ordering along the track: by position, the deeper layer first (ballast, then
    the support, then the rail node above it). For this chain-like structure it gives about
    half the Cholesky envelope of a reverse Cuthill–McKee ordering (6.5 k against 12.1 k
    entries for a 71 m monolithic track)."""
    key = position_key(track_model)
    kind = -track_model.dof_layer
    return np.lexsort((np.arange(key.size), kind, key)).astype(np.int64)


#: Longest model :func:`static_reach` may build [bays] (it doubles from 120: at most 1 920).
STATIC_REACH_MAX_BAYS = 2000


def static_reach(track: Track, tol: float = 1e-5, elements_per_bay: int = 4,
                 rail_model: str = "timoshenko") -> float:
    """Distance [m] from a static point load beyond which the rail deflection and the rail
    seat loads stay below ``tol`` of their largest values.

    Computed on a model long enough that its ends do not matter (lengthened until the
    reach is under a third of its half length, up to STATIC_REACH_MAX_BAYS): a measure of
    how far along the track the load is felt, used to size a moving window of track
    (:func:`railseat.simulation.window_extent`). A track whose load is felt further is
    refused (ParameterError) rather than given a reach that the model's ends cut short.
    Computed once per process for equal arguments (a track's parameters are frozen).
    """
    return _reach_of(track.content_key, float(tol), int(elements_per_bay), rail_model)


@functools.lru_cache(maxsize=64)
def _reach_of(track_json: str, tol: float, elements_per_bay: int, rail_model: str) -> float:
    """:func:`static_reach`, keyed by the track's JSON (every parameter, not its name): the
    runs of a study share a track, and each would build and solve the same 72 m model
    (≈ 5 ms of a one-car run's set-up). The track is rebuilt from its JSON on a miss (the
    same values: floats round-trip)."""
    return _static_reach(Track.model_validate_json(track_json), tol, elements_per_bay,
                         rail_model)


def _static_reach(track: Track, tol: float, elements_per_bay: int, rail_model: str) -> float:
    n_bays = 120
    a = track.fastening.spacing
    while n_bays <= STATIC_REACH_MAX_BAYS:
        m = build_track(track, n_bays=n_bays, elements_per_bay=elements_per_bay,
                        rail_model=rail_model)
        xc = (n_bays // 2 + 0.5) * a  # mid-bay, the case of the widest basin
        u = m.solve_static(m.load_vector([xc], [1.0]))
        reach = 0.0
        for q in (np.abs(u[m.fastening_rail_dof]), np.abs(m.fastening_forces(u))):
            far = np.abs(m.fastening_x - xc)[q > tol * q.max()]
            reach = max(reach, float(far.max()))
        if reach < m.length / 6:
            return reach + a / 2
        n_bays *= 2
    raise ParameterError(
        f"track {track.name!r}: a static point load is still felt (above {tol:g} of its "
        f"peak) {reach:.4g} m away on a {m.length:.4g} m model; a moving window cannot be "
        "sized for so soft a support — check its stiffnesses, or set moving_window = false "
        "and a margin that long")


def with_absorbing_ends(model: TrackModel, length: float, rate: float) -> TrackModel:
    """The model with an absorbing layer of ``length`` [m] at each end.

    Caughey absorbing layer method (Semblat, Lenti & Gandomzadeh 2011, IJNME 85:1543): a
    mass-proportional damping C_a = D M D, D = diag(√η(x)), graded from zero at the inner
    edge of each layer to ``rate`` [1/s] at the model's end as η = rate·s², s the depth
    into the layer over its length. Mass-proportional, so every layer of the track (rail,
    support, ballast) decays at the same rate η/2; graded, so waves enter it with little
    reflection and die out in it instead of coming back from the cut ends. Static
    deflections are unchanged (no stiffness is added); so are the matrices outside the
    layers.
    """
    if not 0 < length < model.length / 2:
        raise ValueError(f"absorbing layer length must be in (0, {model.length / 2:g}) m, "
                         f"got {length:g} m")
    x0, x1 = model.rail_x[0], model.rail_x[-1]
    depth = np.maximum(length - (model.dof_x - x0), length - (x1 - model.dof_x)) / length
    eta = rate * np.clip(depth, 0.0, None) ** 2
    # C + D M D, D = diag(√η): the mass entries scaled by √η of their row and column
    d, C, M = np.sqrt(eta), model.C.tocoo(), model.M.tocoo()
    C = CooMatrix.from_triplets(np.concatenate([C.row, M.row]), np.concatenate([C.col, M.col]),
                                np.concatenate([C.data, d[M.row] * M.data * d[M.col]]),
                                C.shape)
    return dataclasses.replace(model, C=C, _cache={})


def _rayleigh(zeta: float, f1: float, f2: float) -> tuple[float, float]:
    """Rayleigh coefficients (α, β) giving damping ratio ζ at f1 and f2 [Hz]."""
    w1, w2 = 2 * math.pi * f1, 2 * math.pi * f2
    return 2 * zeta * w1 * w2 / (w1 + w2), 2 * zeta / (w1 + w2)


def _assemble_beam(n_el: int, Ke: np.ndarray, Me: np.ndarray, offset: int):
    """Triplets (rows, cols, k, m) of n_el identical 2-node beam elements in a row, element
    after element and each element's 4×4 block row by row (vectorised)."""
    loc = np.arange(4)
    d = offset + 2 * np.arange(n_el)[:, None] + loc[None, :]  # (n_el, 4) DOFs
    rows = np.repeat(d, 4, axis=1).ravel()
    cols = np.tile(d, (1, 4)).ravel()
    kv = np.tile(Ke.ravel(), n_el)
    mv = np.tile(Me.ravel(), n_el)
    return rows, cols, kv, mv


def build_track(track: Track, n_bays: int = 60, elements_per_bay: int | None = None,
                rail_model: str = "timoshenko") -> TrackModel:
    """Assemble the track model.

    Parameters
    ----------
    track : Track
        Parameter set (:func:`railseat.params.load_track`).
    n_bays : int
        Number of fastening bays; the rail spans n_bays·a with n_bays + 1 fastenings.
        Default 60 (36 m at a = 0.6 m, ≫ 2× the rail's characteristic length ≈ 0.8 m).
    elements_per_bay : int, optional
        Rail elements between adjacent fastenings; default 4 (element length a/4).
    rail_model : {"timoshenko", "rayleigh", "euler"}
        Timoshenko (shear and rotary inertia), Rayleigh (Euler–Bernoulli bending with the
        rail's rotary inertia ρI) or pure Euler–Bernoulli (no shear, no rotary inertia).
    """
    if rail_model not in RAIL_MODELS:
        raise ValueError(f"rail_model must be one of {RAIL_MODELS}, got {rail_model!r}")
    if int(n_bays) != n_bays or n_bays < 2:
        raise ValueError(f"n_bays must be an integer ≥ 2, got {n_bays}")
    epb = 4 if elements_per_bay is None else elements_per_bay
    if int(epb) != epb or epb < 1:
        raise ValueError(f"elements_per_bay must be an integer ≥ 1, got {elements_per_bay}")
    a = track.fastening.spacing
    rail = track.rail
    L = a / epb
    n_el = n_bays * epb
    n_rail_nodes = n_el + 1
    euler = rail_model in ("euler", "rayleigh")
    phi = 0.0 if euler else 12 * rail.bending_stiffness / (rail.shear_stiffness * L * L)
    rho_i = 0.0 if rail_model == "euler" else rail.rotary_inertia
    Ke, Me = timoshenko_element(rail.bending_stiffness, rail.shear_stiffness,
                                rail.mass_per_length, rho_i, L, euler=euler)
    triplets: list[tuple] = []  # (rows, cols, k, c, m) of every contribution

    def add(r, c, k, cdamp=0.0, m=0.0):
        k = np.broadcast_to(np.asarray(k, float), np.shape(r))
        triplets.append((r, c, k, np.broadcast_to(np.asarray(cdamp, float), k.shape),
                         np.broadcast_to(np.asarray(m, float), k.shape)))

    r, c, kv, mv = _assemble_beam(n_el, Ke, Me, 0)
    add(r, c, kv, 0.0, mv)
    n_rail_dof = 2 * n_rail_nodes
    fast_rail = 2 * epb * np.arange(n_bays + 1)
    f = track.fastening
    fx = a * np.arange(n_bays + 1)
    dof_x = [np.repeat(np.linspace(0.0, n_bays * a, n_rail_nodes), 2)]
    dof_layer = [np.zeros(n_rail_dof, dtype=np.int64)]
    fast_k = np.full(n_bays + 1, float(f.stiffness))  # each fastening's, as assembled
    fast_c = np.full(n_bays + 1, float(f.damping))

    def fasten(fast_base):
        # fastening Kelvin elements between the rail and the support below it (or the ground)
        _kelvin(add, fast_rail, fast_base, fast_k, fast_c)

    if track.base == "rigid":
        fast_base = np.full(n_bays + 1, -1)
        fasten(fast_base)
    else:
        support = {"trackbed": _trackbed, "ballasted": _ballasted,
                   "floating-slab": _floating_slab}[track.base]
        fast_base, sx, slayer = support(track, fx, n_rail_dof, add, fasten)
        dof_x.append(sx)
        dof_layer.append(slayer)
    dof_x, dof_layer = np.concatenate(dof_x), np.concatenate(dof_layer)
    n_dof = dof_x.size
    rows, cols, kvals, cvals, mvals = (list(t) for t in zip(*triplets, strict=True))
    R, Cc = np.concatenate(rows), np.concatenate(cols)
    shape = (n_dof, n_dof)
    K, M, C = CooMatrix.from_shared_triplets(
        R, Cc, [np.concatenate(v) for v in (kvals, mvals, cvals)], shape)
    return TrackModel(
        track=track, n_bays=int(n_bays), elements_per_bay=int(epb),
        rail_x=np.linspace(0.0, n_bays * a, n_rail_nodes), fastening_x=a * np.arange(n_bays + 1),
        K=K, C=C, M=M, fastening_rail_dof=fast_rail, fastening_base_dof=fast_base, phi=phi,
        fastening_stiffness=fast_k, fastening_damping=fast_c, rail_model=rail_model,
        dof_x=dof_x, dof_layer=dof_layer,
    )


def _kelvin(add, i, j, k, c) -> None:
    """A spring-damper (k, c) between DOFs i and j (arrays; j = −1: to the ground; k and
    c one value, or one an element)."""
    i, j = np.atleast_1d(i), np.atleast_1d(j)
    k, c = (np.broadcast_to(np.asarray(x, float), i.shape) for x in (k, c))
    add(i, i, k, c)
    g = j >= 0
    if np.any(g):
        i, j, k, c = i[g], j[g], k[g], c[g]
        add(j, j, k, c)
        add(i, j, -k, -c)
        add(j, i, -k, -c)


def _trackbed(track: Track, fx: np.ndarray, offset: int, add, fasten):
    """Monolithic trackbed beam (one element per bay) on subsoil springs."""
    tb, ss = track.trackbed, track.subsoil
    a = track.fastening.spacing
    n_bays = fx.size - 1
    Kt, Mt = euler_element(tb.youngs_modulus * tb.second_moment, tb.mass_per_length, a)
    al, be = _rayleigh(tb.damping_ratio, *tb.rayleigh_frequencies)
    r, c, kv, mv = _assemble_beam(n_bays, Kt, Mt, offset)
    add(r, c, kv, al * mv + be * kv, mv)
    fast_base = offset + 2 * np.arange(n_bays + 1)
    fasten(fast_base)
    if ss.distribution == "discrete":
        # one subsoil spring-damper under every trackbed node (fastening position)
        add(fast_base, fast_base, ss.stiffness, ss.damping)
    else:
        # Winkler foundation k_s/a [N/m²] with the consistent element matrix, which has
        # the shape of the Euler–Bernoulli consistent mass matrix (ρA → k)
        _, Wk = euler_element(1.0, ss.stiffness / a, a)
        _, Wc = euler_element(1.0, ss.damping / a, a)
        r, c, wk, wc = _assemble_beam(n_bays, Wk, Wc, offset)
        add(r, c, wk, wc)
    return fast_base, np.repeat(fx, 2), np.ones(2 * fx.size, dtype=np.int64)


def _ballasted(track: Track, fx: np.ndarray, offset: int, add, fasten):
    """Sleepers on ballast blocks with shear coupling on the subgrade (Zhai et al. 2004)."""
    n = fx.size
    sl, bl, sg = track.sleeper, track.ballast, track.subsoil
    sleeper = offset + np.arange(n)
    block = offset + n + np.arange(n)
    fasten(sleeper)
    add(sleeper, sleeper, 0.0, 0.0, sl.mass)
    add(block, block, 0.0, 0.0, bl.mass)
    _kelvin(add, sleeper, block, bl.stiffness, bl.damping)
    _kelvin(add, block[:-1], block[1:], bl.shear_stiffness, bl.shear_damping)
    _kelvin(add, block, np.full(n, -1), sg.stiffness, sg.damping)
    return (sleeper, np.r_[fx, fx],
            np.r_[np.ones(n, dtype=np.int64), np.full(n, 2, dtype=np.int64)])


def _floating_slab(track: Track, fx: np.ndarray, offset: int, add, fasten):
    """Slab segments (free joints midway between fastenings) on isolators, rigid invert.

    Every segment has the same nodes (its ends, its fastenings, its isolators) and so the
    same elements: the pattern is built once and repeated, segment k starting at
    x = (k·n − ½)·a."""
    a = track.fastening.spacing
    slab, iso = track.slab, track.isolator
    n_per = int(round(slab.segment_length / a))
    n_iso = int(round(slab.segment_length / iso.spacing))
    n_seg = -(-fx.size // n_per)  # segments cover every fastening
    al, be = _rayleigh(slab.damping_ratio, *slab.rayleigh_frequencies)
    EI, rhoA = slab.youngs_modulus * slab.second_moment, slab.mass_per_length
    # one segment, from its left end: nodes, the node under each fastening and isolator
    at_f = a * (0.5 + np.arange(n_per))
    at_i = iso.spacing * (0.5 + np.arange(n_iso))
    nodes = np.sort(np.r_[0.0, at_f, at_i, slab.segment_length])  # (np.unique imports np.ma)
    nodes = nodes[np.r_[True, np.diff(nodes) > 1e-9 * a]]  # coincident ones once
    node_f = np.abs(nodes[None, :] - at_f[:, None]).argmin(axis=1)
    node_i = np.abs(nodes[None, :] - at_i[:, None]).argmin(axis=1)
    elems = [euler_element(EI, rhoA, float(L)) for L in np.diff(nodes)]
    loc = np.arange(4)
    for k in range(n_seg):
        node0 = k * nodes.size
        for e, (Ke, Me) in enumerate(elems):
            d = offset + 2 * (node0 + e) + loc
            rr, cc = np.meshgrid(d, d, indexing="ij")
            add(rr.ravel(), cc.ravel(), Ke.ravel(), (al * Me + be * Ke).ravel(), Me.ravel())
    seg = np.arange(n_seg)[:, None] * nodes.size
    fast_base = (offset + 2 * (seg + node_f[None, :])).ravel()[:fx.size]
    iso_dofs = (offset + 2 * (seg + node_i[None, :])).ravel()
    fasten(fast_base)
    _kelvin(add, iso_dofs, np.full(iso_dofs.size, -1), iso.stiffness, iso.damping)
    x = np.repeat(((np.arange(n_seg) * n_per - 0.5) * a)[:, None] + nodes[None, :], 2)
    return fast_base, x.ravel(), np.ones(2 * n_seg * nodes.size, dtype=np.int64)
