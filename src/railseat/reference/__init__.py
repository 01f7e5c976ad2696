"""Independent references to check a model against: closed-form and semi-analytical
solutions of the physics railseat models, written from their sources and sharing no code
with the model they check.

Each submodule uses numpy and scipy only (none imports :mod:`railseat.track`,
:mod:`railseat.solver`, :mod:`railseat.simulation`, :mod:`railseat.vehicle` or the kernel:
a reference built from the model's own assembly would check nothing). Arguments and
results are SI. The tests check railseat against them (tests/test_track.py,
tests/test_track_layers.py, tests/test_dynamics_references.py,
tests/test_vehicle_contact.py), with the compiled and the JIT kernel alike where a
reference drives the time integration, and the documentation's validation page shows them.

- :mod:`railseat.reference.beam` — a constant force moving on a damped Euler–Bernoulli
  beam on a Winkler foundation, its steady state by Frýba's Fourier integral (Frýba,
  *Vibration of Solids and Structures under Moving Loads*, 1999) and its critical speed;
  the same on a double beam (a rail on a floating slab); the pinned–pinned frequency of a
  rail on discrete supports from the Euler, Rayleigh and Timoshenko frequency equations.
- :mod:`railseat.reference.static` — the rail on discrete springs by the flexibility
  method, with the closed-form Green's function of the infinite beam on an elastic
  foundation (Hetényi 1946); the same over a flexible support given by its flexibility
  matrix; a free beam on point springs by the transfer-matrix method (Pestel & Leckie
  1963), and from it a segmented floating slab's flexibility; the ballast's (Zhai et al.
  2004).
- :mod:`railseat.reference.layers` — the ballasted track's K, C, M assembled
  independently, and a point receptance from any matrices.
- :mod:`railseat.reference.integrator` — the HHT-α amplification matrix written from
  Hilber, Hughes & Taylor (1977), its free vibration, principal eigenvalue and
  algorithmic damping, and the trapezoidal rule's closed-form phase 2·arctan(Ω/2).
- :mod:`railseat.reference.vehicle` — the car's natural frequencies and damped
  eigenvalues with the wheels held, by the symmetric/antisymmetric decomposition of the
  half car assembled from the published masses and suspension.
- :mod:`railseat.reference.coupled` — a car coupled to the track at speed: the rail and
  trackbed as sine-mode series of simply supported beams with the fastening and subsoil
  springs, the 10-DOF car, Hertz contact, solved by ``scipy.integrate.solve_ivp``
  (tests/test_coupled_reference.py).

Example: the static rail seat loads of a track on a rigid base against the flexibility
solution:

```python
import numpy as np
import railseat as rs
from railseat.lsr.static import static_reactions
from railseat.reference import discrete_support_reactions

t = rs.load_track().rigid()
EI, kf, a = t.rail.bending_stiffness, t.fastening.stiffness, t.fastening.spacing
x, R_ref = discrete_support_reactions(EI, kf, a, [0.0], 1.0)
R = static_reactions(t, [0.0], 1.0, rail_model="euler")
c, k = len(R) // 2, len(x) // 2
print(np.max(np.abs(R[c - 8:c + 9] - R_ref[k - 8:k + 9])))  # 3e-8 of the load
```
"""

from railseat.reference import beam, coupled, integrator, layers, static, vehicle  # noqa: F401
from railseat.reference.beam import (
    double_beam_critical_speed,
    double_beam_steady_state,
    moving_load_steady_state,
    pinned_pinned_frequency,
    winkler_critical_speed,
)
from railseat.reference.coupled import CoupledReference, coupled_reference
from railseat.reference.integrator import (
    hht_algorithmic_damping,
    hht_amplification,
    hht_free_vibration,
    hht_principal_eigenvalue,
    trapezoidal_phase,
)
from railseat.reference.layers import ballasted_track_matrices, point_receptance
from railseat.reference.static import (
    ballast_flexibility,
    discrete_support_reactions,
    free_beam_on_springs_flexibility,
    layered_support_reactions,
    segmented_slab_flexibility,
    winkler_green,
)
from railseat.reference.vehicle import (
    damped_eigenvalues,
    half_car_damped_eigenvalues,
    half_car_natural_frequencies,
)

__all__ = [
    # beam: moving loads, double beam, pinned-pinned
    "double_beam_critical_speed", "double_beam_steady_state", "moving_load_steady_state",
    "pinned_pinned_frequency", "winkler_critical_speed",
    # static: flexibility and transfer-matrix solutions
    "ballast_flexibility", "discrete_support_reactions", "free_beam_on_springs_flexibility",
    "layered_support_reactions", "segmented_slab_flexibility", "winkler_green",
    # layers: independent assembly
    "ballasted_track_matrices", "point_receptance",
    # integrator: HHT-α
    "hht_algorithmic_damping", "hht_amplification", "hht_free_vibration",
    "hht_principal_eigenvalue", "trapezoidal_phase",
    # vehicle: the car's modes
    "damped_eigenvalues", "half_car_damped_eigenvalues", "half_car_natural_frequencies",
    # coupled: a car on the track at speed, by the track's modes and scipy's ODE solver
    "CoupledReference", "coupled_reference",
]
