"""The published data of Liu et al. (2021): the paper's tables, equations and statements
as printed (package data), and its orthogonal design rebuilt by railseat. Read by
:mod:`railseat.cases.liu2021` (the recipe) and :mod:`railseat.cases.liu2021_report` (the
report); computes nothing else."""

from __future__ import annotations

import tomllib
from importlib.resources import files

import pandas as pd

from railseat.study.design import Factor, OrthogonalDesign, orthogonal_design

__all__ = ["CITATION", "FACTORS", "PAPER_SENSITIVITY", "citation", "design", "published_eq7",
           "published_eq8", "table3", "table4", "table5"]

_DATA = files("railseat") / "data" / "liu2021"

#: The two main factors of the paper's orthogonal test (§4.2), in the units of Table 4.
FACTORS = (
    Factor("fastening_stiffness", "MN/m", 20.0, 50.0, symbol="k_f"),
    Factor("fastening_spacing", "m", 0.50, 0.65, symbol="a"),
)


def citation() -> dict:
    """Bibliographic record of the paper (title, authors, DOI …)."""
    return tomllib.loads((_DATA / "citation.toml").read_text(encoding="utf-8"))


CITATION = "Liu, Zhang, Jin & Song (2021), Shock and Vibration 5530474, doi:10.1155/2021/5530474"


def _csv(name: str, **kw) -> pd.DataFrame:
    with (_DATA / name).open("r", encoding="utf-8") as fh:
        return pd.read_csv(fh, **kw)


def table3() -> pd.DataFrame:
    """Table 3: the eight sensitivity conditions (units in the column names)."""
    return _csv("table3.csv", index_col="condition")


def table4() -> pd.DataFrame:
    """Table 4: factor level coding, as printed."""
    return _csv("table4.csv", index_col="factor")


def table5() -> pd.DataFrame:
    """Table 5: the design as printed (γ rounded to 1.078) with A, B, R² of each run."""
    return _csv("table5.csv", index_col="run")


def published_eq7() -> pd.DataFrame:
    """Coefficients of eqs. (7a), (7b) as printed (coded variables)."""
    return _csv("eq7.csv", index_col="response")


def published_eq8() -> pd.DataFrame:
    """Coefficients of eqs. (8a), (8b) as printed (k_f in MN/m, a in m)."""
    return _csv("eq8.csv", index_col="response")


def design() -> OrthogonalDesign:
    """The paper's design: 2 factors, full 2² cube, 4 star runs, 2 centre runs (N = 10)."""
    return orthogonal_design(FACTORS, center_runs=2)


#: The paper's printed sensitivity statement (§4.2, conclusion 2), for the report.
PAPER_SENSITIVITY = ("fastening spacing and fastening stiffness are the primary factors; "
                     "fastening damping, train speed and axle load have little influence; "
                     "subsoil stiffness and trackbed modulus have almost no effect")
