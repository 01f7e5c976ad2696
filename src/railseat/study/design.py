"""Quadratic regression orthogonal design (central composite, orthogonal star arm).

The design of Liu et al. 2021 §3.3 and §4.2: m_c two-level runs (a full 2^m cube, or a
resolution-V half fraction for m ≥ 5), 2m star runs at ±γ on each axis and m_0 centre
runs. The star arm γ of eq. (5) makes the *centred* quadratic columns z_j² − mean(z_j²)
orthogonal to each other and to every other column, so each regression coefficient of
eq. (6) is estimated independently.

Coding (eq. 4): z_j = (x_j − x_0j)/Δ_j with x_0j the centre of the range and
Δ_j = (x_2j − x_0j)/γ, so that the star points fall on the bounds x_1j and x_2j and the
cube on x_0j ± Δ_j (Table 4).

Note: ``pydoe.ccdesign(alpha="orthogonal")`` computes the orthogonal-*blocking* axial
distance, a different quantity; railseat computes γ itself from eq. (5).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pandas as pd

__all__ = ["Factor", "OrthogonalDesign", "asterisk_arm", "orthogonal_design", "two_level_runs"]


def asterisk_arm(m: int, m0: int, mc: int | None = None) -> float:
    """Star (asterisk) arm γ of the quadratic regression orthogonal design, eq. (5).

    γ = sqrt( (sqrt((m_c + 2m + m_0)·m_c) − m_c) / 2 )

    Parameters
    ----------
    m : int
        Number of factors (≥ 1).
    m0 : int
        Number of centre (zero-level) runs (≥ 1).
    mc : int, optional
        Number of two-level runs; default 2^m.

    Returns
    -------
    float
        γ in coded units [-]. Examples: m=2, m0=1 → 1.000; m=2, m0=2 → 1.078 (paper);
        m=3, m0=1 → 1.215; m=4, m0=1 → 1.414.

    References
    ----------
    Liu et al. 2021, eq. (5).
    """
    if int(m) != m or m < 1:
        raise ValueError(f"asterisk_arm: m (number of factors) must be an integer ≥ 1, got {m}")
    if int(m0) != m0 or m0 < 0:
        raise ValueError(f"asterisk_arm: m0 (centre runs) must be an integer ≥ 0, got {m0}")
    mc = 2**m if mc is None else mc
    if int(mc) != mc or mc < 1:
        raise ValueError(f"asterisk_arm: mc (two-level runs) must be an integer ≥ 1, got {mc}")
    n = mc + 2 * m + m0
    return float(np.sqrt((np.sqrt(n * mc) - mc) / 2.0))


@dataclass(frozen=True)
class Factor:
    """A test factor: name, unit, and the bounds of its range (star points).

    Parameters
    ----------
    name : str
        Identifier, e.g. ``"fastening_stiffness"`` (used as keyword in ``predict``).
    unit : str
        Unit in which ``lower``/``upper`` (and every actual value of this factor) are
        expressed, e.g. ``"MN/m"``. railseat never converts between factor units silently.
    lower, upper : float
        Bounds of the range, in ``unit``; the star points of the design fall on them.
    symbol : str, optional
        Short label for tables and equations (default: ``name``).
    """

    name: str
    unit: str
    lower: float
    upper: float
    symbol: str = ""

    @property
    def si_per_unit(self) -> float:
        """SI value of one ``unit`` (1 for a unit railseat does not convert)."""
        from railseat.units import UNITS

        return UNITS[self.unit][0] if self.unit in UNITS else 1.0

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"Factor name {self.name!r} must be a Python identifier")
        lo, hi = float(self.lower), float(self.upper)
        if not (np.isfinite(lo) and np.isfinite(hi)) or not hi > lo:
            raise ValueError(
                f"Factor {self.name!r}: need finite lower < upper, got {self.lower} .. "
                f"{self.upper} {self.unit}"
            )
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        if not self.symbol:
            object.__setattr__(self, "symbol", self.name)

    @property
    def center(self) -> float:
        """Zero level x_0 = (lower + upper)/2 [unit]."""
        return 0.5 * (self.lower + self.upper)

    def label(self) -> str:
        """Symbol (or name) with the unit, for tables and axes."""
        return f"{self.symbol} [{self.unit}]"


def two_level_runs(m: int, fraction: str = "full") -> np.ndarray:
    """The ±1 cube: a full 2^m factorial or a half fraction of resolution ≥ V.

    The half fraction (m ≥ 5) uses the generator x_m = x_1·x_2·…·x_{m−1} (defining
    relation I = 12…m, resolution m): main effects and two-factor interactions are not
    aliased with each other, which is what the quadratic model needs.
    """
    if fraction not in ("full", "half"):
        raise ValueError(f"fraction must be 'full' or 'half', got {fraction!r}")
    if fraction == "half" and m < 5:
        raise ValueError(
            f"a half fraction with m={m} factors has resolution {m} < V and aliases "
            "two-factor interactions; use fraction='full' for m < 5"
        )
    k = m if fraction == "full" else m - 1
    # the order of the paper's Table 5: all +1 first, last factor alternating fastest
    cube = np.array(list(itertools.product([1.0, -1.0], repeat=k)))
    if fraction == "half":
        cube = np.column_stack([cube, cube.prod(axis=1)])
    return cube


@dataclass(frozen=True)
class OrthogonalDesign:
    """Run table of a quadratic regression orthogonal design.

    Attributes
    ----------
    factors : tuple[Factor, ...]
    gamma : float
        Star arm γ (eq. 5) [-].
    coded : numpy.ndarray
        (N, m) coded levels z (eq. 4).
    kind : tuple[str, ...]
        ``"cube"``, ``"star"`` or ``"centre"`` for each run.
    """

    factors: tuple[Factor, ...]
    gamma: float
    coded: np.ndarray
    kind: tuple[str, ...]

    @property
    def m(self) -> int:
        """Number of factors."""
        return len(self.factors)

    @property
    def n_runs(self) -> int:
        """Number of runs N = m_c + 2m + m_0."""
        return self.coded.shape[0]

    @property
    def center_runs(self) -> int:
        """Number of centre runs m_0."""
        return self.kind.count("centre")

    @property
    def delta(self) -> np.ndarray:
        """Variation range Δ_j = (x_2j − x_0j)/γ of each factor, eq. (4) [factor unit]."""
        return np.array([(f.upper - f.center) / self.gamma for f in self.factors])

    @property
    def x0(self) -> np.ndarray:
        """Centre level of each factor, in its unit."""
        return np.array([f.center for f in self.factors])

    @property
    def actual(self) -> np.ndarray:
        """(N, m) actual levels x = x_0 + Δ·z [factor units]."""
        return self.x0 + self.coded * self.delta

    def encode(self, actual: np.ndarray) -> np.ndarray:
        """Coded levels z (eq. 4) of actual values (…, m) in the factors' units."""
        return (np.asarray(actual, dtype=float) - self.x0) / self.delta

    def decode(self, coded: np.ndarray) -> np.ndarray:
        """Actual factor values (factor units) of coded levels z (eq. 4 inverted)."""
        return self.x0 + np.asarray(coded, dtype=float) * self.delta

    @property
    def star_on_faces(self) -> bool:
        """True where γ = 1: the star points fall on the face centres of the cube."""
        return bool(np.isclose(self.gamma, 1.0, atol=1e-12))

    def coding_table(self) -> pd.DataFrame:
        """Factor level coding, as Table 4 of the paper."""
        g = self.gamma
        rows = []
        for f, d in zip(self.factors, self.delta, strict=True):
            rows.append({
                "factor": f.label(), "zero level (0)": f.center, "variation range (Δ)": d,
                "upper level (+1)": f.center + d, "lower level (-1)": f.center - d,
                f"upper star (+{g:.3f})": f.upper, f"lower star (-{g:.3f})": f.lower,
            })
        return pd.DataFrame(rows).set_index("factor")

    def to_dataframe(self) -> pd.DataFrame:
        """Run table: test number, kind, coded z_j and actual levels."""
        data: dict[str, object] = {"run": np.arange(1, self.n_runs + 1), "kind": list(self.kind)}
        for j in range(self.m):
            data[f"z{j + 1}"] = self.coded[:, j]
        for j, f in enumerate(self.factors):
            data[f"{f.name} [{f.unit}]"] = self.actual[:, j]
        return pd.DataFrame(data).set_index("run")

    def model_matrix(self, coded: np.ndarray | None = None, centred: bool = False) -> np.ndarray:
        """Columns of the full quadratic model (eq. 6): 1, z_j, z_j·z_k (j<k), z_j².

        With ``centred=True`` the quadratic columns are z_j² − mean over the design of
        z_j² (the orthogonal form).
        """
        z = self.coded if coded is None else np.atleast_2d(np.asarray(coded, dtype=float))
        cols = [np.ones(z.shape[0])]
        cols += [z[:, j] for j in range(self.m)]
        cols += [z[:, j] * z[:, k] for j, k in itertools.combinations(range(self.m), 2)]
        sq = [z[:, j] ** 2 for j in range(self.m)]
        if centred:
            means = (self.coded**2).mean(axis=0)
            sq = [s - means[j] for j, s in enumerate(sq)]
        return np.column_stack(cols + sq)

    def term_names(self) -> list[str]:
        """Names of the model columns in :meth:`model_matrix` order (z1, z1*z2, z1^2 …)."""
        idx = range(1, self.m + 1)
        names = ["1"] + [f"z{j}" for j in idx]
        names += [f"z{j}*z{k}" for j, k in itertools.combinations(idx, 2)]
        return names + [f"z{j}^2" for j in idx]


def orthogonal_design(
    factors: list[Factor] | tuple[Factor, ...] | dict,
    center_runs: int = 2,
    fraction: str = "full",
) -> OrthogonalDesign:
    """Build the quadratic regression orthogonal design for 1 … 6 factors.

    Parameters
    ----------
    factors
        A sequence of :class:`Factor`, or a mapping ``name -> (lower, upper, unit)``.
    center_runs : int
        m_0, the number of zero-level (centre) runs (≥ 1). Default 2, as in the paper.
    fraction : {"full", "half"}
        Two-level part: full 2^m cube, or a resolution-V half fraction (m ≥ 5).

    Returns
    -------
    OrthogonalDesign
        Runs in the order cube, star (±γ for factor 1, then factor 2, …), centre — the
        order of the paper's Table 5.
    """
    if isinstance(factors, dict):
        factors = [Factor(name, unit, lo, hi) for name, (lo, hi, unit) in factors.items()]
    factors = tuple(factors)
    m = len(factors)
    if not 1 <= m <= 6:
        raise ValueError(f"orthogonal_design supports 1 to 6 factors, got {m}")
    names = [f.name for f in factors]
    if len(set(names)) != m:
        raise ValueError(f"orthogonal_design: factor names must be unique, got {names}")
    if int(center_runs) != center_runs or center_runs < 1:
        raise ValueError(
            f"orthogonal_design: center_runs must be an integer ≥ 1, got {center_runs}"
        )
    cube = two_level_runs(m, fraction)
    gamma = asterisk_arm(m, center_runs, cube.shape[0])
    star = np.zeros((2 * m, m))
    for j in range(m):
        star[2 * j, j] = gamma
        star[2 * j + 1, j] = -gamma
    centre = np.zeros((center_runs, m))
    coded = np.vstack([cube, star, centre])
    kind = ("cube",) * cube.shape[0] + ("star",) * (2 * m) + ("centre",) * center_runs
    return OrthogonalDesign(factors=factors, gamma=gamma, coded=coded, kind=kind)
