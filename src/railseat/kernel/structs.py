"""The structures the time-stepping kernel takes, grouped by what they describe.

Each is a named tuple of typed arrays and scalars, the same object in Python and in the
kernel (numba types a named tuple field by field; the compiled module is built for these
field types and every call is checked against them, :func:`railseat.kernel._checked`).
Adding a layer or an output means adding a field here and reading it in
:mod:`railseat.kernel.source`: the kernel's argument list does not grow.

Field types: ``i8`` int64, ``f8`` float64, ``b1`` bool, ``f8[::1]`` a C-contiguous 1-d
array, ``f8[:,::1]`` a C-contiguous 2-d array. Arrays of the states and records are
written by the kernel; the others are read only. Units SI; track DOFs in the permuted
(track) order of :func:`railseat.track.track_dof_order`.

No numba here: importing this module costs a named tuple a structure.
"""

from __future__ import annotations

from collections import namedtuple

__all__ = ["CLASSES", "STRUCTS", "ContactState", "Probes", "Records", "Scheme", "TrackState",
           "TrackSystem", "VehicleState", "VehicleSystem", "Wheels", "Window"]


def _fields(text: str) -> tuple[tuple[str, str], ...]:
    return tuple(tuple(f.split(":", 1)) for f in text.split())  # type: ignore[misc]


#: name -> ((field, type), …): the one statement of each structure's layout.
STRUCTS: dict[str, tuple[tuple[str, str], ...]] = {
    # the HHT-α scheme: time step [s], α, β, γ, and the contact Newton's iteration cap
    "Scheme": _fields("dt:f8 alpha:f8 beta:f8 gamma:f8 newton_max_iter:i8"),
    # the track at this time step: K and C by dense diagonals (Kb, Cb at offsets doff)
    # and sparse entries (sp_*), S's factor by the envelope (cval … rlast) and by blocks
    # of 12 (bP, bD, bQ, brow; brow empty: the envelope solves), the DOF permutation, the
    # rail DOFs' influence windows of S⁻¹ (Xw, its row of each rail DOF Xrow, half width
    # W, padding Xpad), and the rail's geometry (first node x [m], element length [m],
    # shear parameter Φ)
    "TrackSystem": _fields(
        "Kb:f8[:,::1] Cb:f8[:,::1] doff:i8[::1] sp_i:i8[::1] sp_j:i8[::1] sp_K:f8[::1] "
        "sp_C:f8[::1] cval:f8[::1] cptr:i8[::1] cfirst:i8[::1] rval:f8[::1] rptr:i8[::1] "
        "rlast:i8[::1] bP:f8[:,::1] bD:f8[:,::1] bQ:f8[:,::1] brow:i8[::1] "
        "perm_inv:i8[::1] Xw:f8[:,::1] Xrow:i8[::1] W:i8 Xpad:i8 rail_x0:f8 L:f8 phi:f8"),
    # the track's displacements [m], velocities, accelerations (permuted order)
    "TrackState": _fields("u:f8[::1] v:f8[::1] a:f8[::1]"),
    # the vehicle: K_v, C_v, S_v⁻¹, gravity forces [N], the wheel DOFs, and the matrices'
    # non-zero columns row by row (the sums skip exact zeros only: the same terms in the
    # same order, the same result to the bit): of K_v or C_v, of S_v⁻¹, and the wheels j
    # with S_v⁻¹[i, wheel_dof[j]] ≠ 0; moving_loads: massless loads, no vehicle
    "VehicleSystem": _fields(
        "Kv:f8[:,::1] Cv:f8[:,::1] Sv_inv:f8[:,::1] gv:f8[::1] wheel_dof:i8[::1] "
        "vk_ptr:i8[::1] vk_col:i8[::1] vs_ptr:i8[::1] vs_col:i8[::1] vw_ptr:i8[::1] "
        "vw_j:i8[::1] moving_loads:b1"),
    # the vehicle's displacements, velocities, accelerations
    "VehicleState": _fields("u_v:f8[::1] v_v:f8[::1] a_v:f8[::1]"),
    # the wheels and what they roll over: initial positions [m], speed [m/s], Hertz
    # constants [m/N^(2/3)], the irregularity profile (first x [m], spacing [m], dips
    # [m]) and its ramp-in length [m]
    "Wheels": _fields("x_wheel0:f8[::1] speed:f8 Gc:f8[::1] x0g:f8 dxg:f8 zg:f8[::1] "
                      "ramp:f8"),
    # the contact forces [N] and the rail DOFs and shape weights they acted on last step
    "ContactState": _fields("p:f8[::1] p_prev_dofs:i8[:,::1] p_prev_N:f8[:,::1]"),
    # the moving window: state [left end x, track index of the model's fastening 0],
    # period [m], trigger [m], bays per period, DOF maps of a shift, rear wheel's initial
    # position [m]
    "Window": _fields("win:f8[::1] win_period:f8 win_trigger:f8 win_bays:i8 "
                      "shift_src:i8[::1] shift_dst:i8[::1] x_rear0:f8"),
    # what is measured: every out_every-th step, the forces of the track fastenings
    # meas_g (global indices); each model fastening's rail and support DOF (−1: a rigid
    # base) and its stiffness [N/m] and damping [N·s/m] as assembled into K and C
    "Probes": _fields("out_every:i8 meas_g:i8[::1] fast_rail:i8[::1] fast_base:i8[::1] "
                      "fast_k:f8[::1] fast_c:f8[::1]"),
    # where it is written, a row per stored step: rail seat loads [N], contact forces
    # [N], rail deflections at the fastenings [m], vehicle displacements, irregularity
    # under each wheel [m]; and the kernel's counters (railseat.solver.STAT_*). F and wr
    # hold a band of F.shape[1] consecutive stored fastenings a row, from the stored
    # fastening first[row] on: those the model holds at that step (every other stored
    # fastening is outside the moving window, at rest: zero); where the band is as wide
    # as meas_g, first is 0 and the rows hold every stored fastening
    "Records": _fields("F:f8[:,::1] P:f8[:,::1] wr:f8[:,::1] zv:f8[:,::1] eta:f8[:,::1] "
                       "first:i8[::1] stats:f8[::1]"),
}

Scheme = namedtuple("Scheme", [f for f, _ in STRUCTS["Scheme"]])
TrackSystem = namedtuple("TrackSystem", [f for f, _ in STRUCTS["TrackSystem"]])
TrackState = namedtuple("TrackState", [f for f, _ in STRUCTS["TrackState"]])
VehicleSystem = namedtuple("VehicleSystem", [f for f, _ in STRUCTS["VehicleSystem"]])
VehicleState = namedtuple("VehicleState", [f for f, _ in STRUCTS["VehicleState"]])
Wheels = namedtuple("Wheels", [f for f, _ in STRUCTS["Wheels"]])
ContactState = namedtuple("ContactState", [f for f, _ in STRUCTS["ContactState"]])
Window = namedtuple("Window", [f for f, _ in STRUCTS["Window"]])
Probes = namedtuple("Probes", [f for f, _ in STRUCTS["Probes"]])
Records = namedtuple("Records", [f for f, _ in STRUCTS["Records"]])

#: The structure classes by name.
CLASSES = {"Scheme": Scheme, "TrackSystem": TrackSystem, "TrackState": TrackState,
           "VehicleSystem": VehicleSystem, "VehicleState": VehicleState, "Wheels": Wheels,
           "ContactState": ContactState, "Window": Window, "Probes": Probes,
           "Records": Records}
