"""Vertical multibody vehicle model: the 10-DOF car on one rail, consists, moving loads.

Per car, DOFs (displacements positive **downwards**, pitch β positive nose-down so that a
point at longitudinal offset s from a body centre moves Z + s·β):

    [Z_c, β_c, Z_t1, β_t1, Z_t2, β_t2, Z_w1, Z_w2, Z_w3, Z_w4]

carbody, front bogie, rear bogie, wheelsets 1–4 from the front. Axle boxes move with their
wheelset. Primary springs (k_1, c_1) join each wheelset to its bogie at offset ±l_t;
secondary springs (k_2, c_2) join each bogie to the carbody at offset ±l_c.

**One-rail (half-vehicle) mapping**: railseat models one rail, so each body carries half
of the car's mass and pitch inertia; the wheelset mass on one rail is (M_w + 2M_b)/2;
one primary spring per wheel (one axle box per wheel per side) and one secondary spring
per bogie side, each with the full per-spring values of the parameter set. The wheel load
on the rail is then half the axle load.

References
----------
W. Zhai, K. Wang, C. Cai, "Fundamentals of vehicle–track coupled dynamics",
Vehicle System Dynamics 47(11):1349–1376, 2009 (10-DOF vertical car model).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from railseat.params import Consist, Vehicle

__all__ = ["GRAVITY", "MovingLoads", "VehicleModel", "build_vehicle", "car_matrices",
           "DOF_NAMES"]

GRAVITY = 9.81  # m/s²
DOF_NAMES = ("carbody_bounce", "carbody_pitch", "bogie1_bounce", "bogie1_pitch",
             "bogie2_bounce", "bogie2_pitch", "wheel1", "wheel2", "wheel3", "wheel4")
_WHEELS = np.arange(6, 10)


def car_matrices(v: Vehicle) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """M, C, K (10×10) of one car on one rail, and the wheel offsets from the car centre.

    Returns
    -------
    M, C, K : numpy.ndarray
        Mass [kg, kg·m²], damping and stiffness matrices (SI).
    wheel_offsets : numpy.ndarray
        Longitudinal offsets of wheelsets 1–4 from the car centre [m], front positive:
        (l_c + l_t, l_c − l_t, −l_c + l_t, −l_c − l_t).
    """
    lc, lt = v.bogie_centre_distance / 2, v.wheelbase / 2
    M = np.diag([v.carbody_mass / 2, v.carbody_pitch_inertia / 2,
                 v.bogie_mass / 2, v.bogie_pitch_inertia / 2,
                 v.bogie_mass / 2, v.bogie_pitch_inertia / 2]
                + [(v.wheelset_mass + 2 * v.axle_box_mass) / 2] * 4)
    K = np.zeros((10, 10))
    C = np.zeros((10, 10))

    def spring(T, k, c):
        T = np.asarray(T, float)
        K[:] += k * np.outer(T, T)
        C[:] += c * np.outer(T, T)

    for i, s in enumerate((lc, -lc)):  # secondary: carbody point at s − bogie centre
        T = np.zeros(10)
        T[0], T[1], T[2 + 2 * i] = 1.0, s, -1.0
        spring(T, v.secondary_stiffness, v.secondary_damping)
        for j, r in enumerate((lt, -lt)):  # primary: bogie point at r − wheelset
            T = np.zeros(10)
            T[2 + 2 * i], T[3 + 2 * i], T[6 + 2 * i + j] = 1.0, r, -1.0
            spring(T, v.primary_stiffness, v.primary_damping)
    offsets = np.array([lc + lt, lc - lt, -lc + lt, -lc - lt])
    return M, C, K, offsets


@dataclass(frozen=True)
class VehicleModel:
    """Assembled vehicle (one car or a consist) on one rail.

    Attributes
    ----------
    M, C, K : numpy.ndarray
        Block-diagonal matrices (10 DOFs per car).
    gravity_force : numpy.ndarray
        Weight of every DOF (translational DOFs only) [N], downward positive.
    wheel_dofs : numpy.ndarray
        Index of each wheel's DOF, front wheel first.
    wheel_offsets : numpy.ndarray
        Position of each wheel relative to the front wheel [m] (0, negative behind).
    wheel_radius : numpy.ndarray
        Wheel radius of each wheel [m].
    names : tuple[str, ...]
        DOF names ``car{k}_...``.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    gravity_force: np.ndarray
    wheel_dofs: np.ndarray
    wheel_offsets: np.ndarray
    wheel_radius: np.ndarray
    names: tuple[str, ...]
    n_cars: int

    @property
    def n_dof(self) -> int:
        """Number of vehicle degrees of freedom."""
        return self.M.shape[0]

    @property
    def n_wheels(self) -> int:
        """Number of wheels on the rail."""
        return self.wheel_dofs.size

    @property
    def body_dofs(self) -> np.ndarray:
        """The DOFs other than the wheels', in order (a mask, not np.setdiff1d: numpy 2.4's
        imports numpy.ma on its first call, ≈ 20 ms of a `railseat simulate`)."""
        free = np.ones(self.n_dof, dtype=bool)
        free[self.wheel_dofs] = False
        return np.flatnonzero(free)

    def static_wheel_loads(self) -> np.ndarray:
        """Static wheel–rail forces [N] (wheels held fixed; statically determinate)."""
        f = self.body_dofs
        w = self.wheel_dofs
        zf = np.linalg.solve(self.K[np.ix_(f, f)], self.gravity_force[f])
        return self.gravity_force[w] - self.K[np.ix_(w, f)] @ zf

    def static_state(self, wheel_displacement: np.ndarray) -> np.ndarray:
        """Static DOFs given the wheel displacements [m] (bodies in equilibrium)."""
        f = self.body_dofs
        w = self.wheel_dofs
        z = np.zeros(self.n_dof)
        z[w] = wheel_displacement
        rhs = self.gravity_force[f] - self.K[np.ix_(f, w)] @ z[w]
        z[f] = np.linalg.solve(self.K[np.ix_(f, f)], rhs)
        return z

    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequencies with the wheels held fixed (rigid track) [Hz]."""
        import scipy.linalg as sla

        f = self.body_dofs
        lam = sla.eigh(self.K[np.ix_(f, f)], self.M[np.ix_(f, f)], eigvals_only=True)
        return np.sqrt(np.clip(lam, 0, None)) / (2 * np.pi)


def _block_diag(blocks: list[np.ndarray]) -> np.ndarray:
    """The block-diagonal matrix of square blocks (scipy.linalg.block_diag, without
    importing scipy.linalg in a run)."""
    n = sum(b.shape[0] for b in blocks)
    out = np.zeros((n, n))
    i = 0
    for b in blocks:
        k = b.shape[0]
        out[i:i + k, i:i + k] = b
        i += k
    return out


def build_vehicle(consist: Consist | Vehicle) -> VehicleModel:
    """Assemble a car or a consist (cars front first, centres one car length apart)."""
    cars = consist.cars if isinstance(consist, Consist) else [consist]
    blocks_M, blocks_C, blocks_K, offs, radius, names = [], [], [], [], [], []
    centre = 0.0
    prev_half = None
    for k, v in enumerate(cars):
        M, C, K, o = car_matrices(v)
        if prev_half is not None:
            centre -= prev_half + v.car_length / 2
        prev_half = v.car_length / 2
        blocks_M.append(M)
        blocks_C.append(C)
        blocks_K.append(K)
        offs.append(centre + o)
        radius += [v.wheel_radius] * 4
        names += [f"car{k + 1}_{n}" for n in DOF_NAMES]
    M = _block_diag(blocks_M)
    n = M.shape[0]
    g = np.zeros(n)
    trans = np.array([i for i in range(n) if (i % 10) in (0, 2, 4, 6, 7, 8, 9)])
    g[trans] = M[trans, trans] * GRAVITY
    offsets = np.concatenate(offs)
    return VehicleModel(
        M=M, C=_block_diag(blocks_C), K=_block_diag(blocks_K), gravity_force=g,
        wheel_dofs=np.concatenate([10 * k + _WHEELS for k in range(len(cars))]),
        wheel_offsets=offsets - offsets[0], wheel_radius=np.array(radius),
        names=tuple(names), n_cars=len(cars),
    )


@dataclass(frozen=True)
class MovingLoads:
    """Massless constant vertical forces moving at constant speed (textbook moving load).

    Parameters
    ----------
    loads : tuple[float, ...]
        Force of each load on the rail [N], downward positive.
    offsets : tuple[float, ...]
        Position of each load relative to the first [m] (0 first, negative behind).
    """

    loads: tuple[float, ...]
    offsets: tuple[float, ...] = (0.0,)

    def __post_init__(self) -> None:
        if len(self.loads) != len(self.offsets):
            raise ValueError(f"MovingLoads: {len(self.loads)} loads but {len(self.offsets)} "
                             "offsets")
        if not all(np.isfinite(self.loads)) or not all(np.isfinite(self.offsets)):
            raise ValueError("MovingLoads: loads [N] and offsets [m] must be finite")

    @property
    def n_wheels(self) -> int:
        """Number of loads."""
        return len(self.loads)

    @property
    def wheel_offsets(self) -> np.ndarray:
        """Offsets of the loads behind the first [m]."""
        return np.asarray(self.offsets, float)

    def static_wheel_loads(self) -> np.ndarray:
        """The loads [N]."""
        return np.asarray(self.loads, float)
