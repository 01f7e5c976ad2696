"""Study files (TOML): what to run for ``railseat sensitivity`` and ``railseat design``.

```toml
outdir = "out/design"
method = "bogie-half"          # LSR extraction method
center_runs = 2                # design only
[[factors]]                    # design only (default: k_f 20–50 MN/m, a 0.50–0.65 m)
name = "fastening_stiffness"
unit = "MN/m"
lower = 20
upper = 50
[base]                         # any RunConfig field; defaults = the paper's reference case
speed = "80 km/h"
```
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from railseat.params import ParameterError, _validate
from railseat.simulation import RunConfig
from railseat.study.design import Factor

__all__ = ["FactorSpec", "StudyConfig", "load_study"]


class FactorSpec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str
    unit: str
    lower: float
    upper: float
    symbol: str = ""

    def factor(self) -> Factor:
        return Factor(self.name, self.unit, self.lower, self.upper, self.symbol)


class StudyConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    outdir: str | None = None
    method: Literal["single", "bogie-half", "deconvolve"] = "bogie-half"
    change: float = Field(0.10, gt=-1, description="relative change of each parameter [-]")
    parameters: tuple[str, ...] = ("speed", "axle_load", "fastening_stiffness",
                                   "fastening_damping", "fastening_spacing", "trackbed_modulus",
                                   "subsoil_stiffness")
    factors: tuple[FactorSpec, ...] = (
        FactorSpec(name="fastening_stiffness", unit="MN/m", lower=20, upper=50, symbol="k_f"),
        FactorSpec(name="fastening_spacing", unit="m", lower=0.50, upper=0.65, symbol="a"),
    )
    center_runs: int = Field(2, ge=1)
    fraction: Literal["full", "half"] = "full"
    base: RunConfig = RunConfig()


def load_study(path: str | Path | None = None, **overrides) -> StudyConfig:
    data: dict = {}
    if path is not None:
        try:
            data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ParameterError(f"study file {path}: {exc}") from None
    data.update({k: v for k, v in overrides.items() if v is not None})
    return _validate(StudyConfig, data, f"study file {path}" if path else "study")
