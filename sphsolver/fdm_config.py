"""Config model of ``mdsph fdm`` (1D layered-bar finite-difference reference, docs/fdm.md).

All SI: lengths m, times s, temperatures K, density kg/m^3, specific heat J/(kg K),
conductivity W/(m K). Material cards are read at run time (relative paths against the
config file's folder first, then the working directory).
"""
from __future__ import annotations

from pathlib import Path
from typing import Literal, Optional

from pydantic import Field, PositiveFloat, field_validator, model_validator

from mdsph.config import InputPathField, StrictModel, TimeWindow, check_unique_names


class LayerMaterial(StrictModel):
    card: Optional[Path] = InputPathField(None, description="material card JSON (mdsph.material_card); inline keys override it")
    density: Optional[PositiveFloat] = Field(None, description="rho [kg/m^3]")
    specific_heat: Optional[PositiveFloat] = Field(None, description="c [J/(kg K)]")
    conductivity: Optional[PositiveFloat] = Field(None, description="k [W/(m K)]")

    @model_validator(mode="after")
    def _complete(self):
        if self.card is None:
            missing = [k for k in ("density", "specific_heat", "conductivity") if getattr(self, k) is None]
            if missing:
                raise ValueError(f"without a 'card' the material needs {', '.join(missing)} "
                                 f"(give density, specific_heat and conductivity, or card: path)")
        return self


class Layer(StrictModel):
    name: str = Field(description="layer name (unique; used by mass_scaling.layers)")
    thickness: PositiveFloat = Field(description="layer thickness [m]; layers are stacked from x = 0")
    material: LayerMaterial = Field(description="{card: path} and/or inline density, specific_heat, conductivity")


class FDMTime(TimeWindow):
    dt: PositiveFloat = Field(description="largest time step [s]; each output interval is split into equal steps <= dt")
    scheme: Literal["crank_nicolson", "backward_euler", "explicit"] = Field(
        "crank_nicolson", description="time integration; explicit is refused above its stability limit")
    startup_steps: int = Field(4, ge=0, le=100,
                               description="crank_nicolson: backward-Euler sub-steps replacing the first step (Rannacher start; 0 = off)")


class MassScaling(StrictModel):
    factor: float = Field(1.0, gt=0.0, description="density and conductivity of the chosen layers multiplied by this (diffusivity kept)")
    layers: Optional[list[str]] = Field(None, description="names of the scaled layers (default: all)")


class FDMLimits(StrictModel):
    """Cost guards checked before the grid is built (docs/reliability.md)."""

    max_nodes: PositiveFloat = Field(1e6, description="largest node count")
    max_steps: PositiveFloat = Field(1e8, description="largest number of time steps (time.end / time.dt)")
    max_node_steps: PositiveFloat = Field(1e11, description="largest nodes x steps")


class FDMConfig(StrictModel):
    name: str = Field(description="run name")
    description: Optional[str] = Field(None, description="free text")
    layers: list[Layer] = Field(description="layers from x = 0 (left) to x = L (right)")
    nodes: int = Field(ge=3, description="nodes uniformly spaced over the whole bar, ends included (paper: 151 bare, 251 insulated)")
    initial_temperature: PositiveFloat = Field(description="T0 of every free node at t = 0 [K]")
    left_temperature: PositiveFloat = Field(description="held temperature of the x = 0 node from t = 0 [K]")
    right_temperature: PositiveFloat = Field(description="held temperature of the x = L node from t = 0 [K]")
    time: FDMTime
    mass_scaling: MassScaling = Field(default_factory=MassScaling,
                                      description="mirror an SPH scene's mass scaling (k and rho times factor)")
    limits: FDMLimits = Field(default_factory=FDMLimits, description="cost guards (refused above)")

    @field_validator("layers")
    @classmethod
    def _layers(cls, v):
        if not v:
            raise ValueError("at least one layer is needed")
        check_unique_names([layer.name for layer in v], "layer names")
        return v

    @model_validator(mode="after")
    def _scaled_layers_exist(self):
        if self.mass_scaling.layers is not None:
            names = [layer.name for layer in self.layers]
            unknown = [n for n in self.mass_scaling.layers if n not in names]
            if unknown:
                raise ValueError(f"mass_scaling.layers names unknown layer(s) {', '.join(unknown)} "
                                 f"(have: {', '.join(names)})")
        return self
