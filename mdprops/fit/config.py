"""Config model of ``mdsph fit`` (unknown keys rejected; all quantities SI)."""
from __future__ import annotations

from pathlib import Path
from typing import Literal, Optional

from pydantic import Field, PositiveFloat, model_validator

from mdsph.config import InputPathField, StrictModel

#: the quoting temperature of the single alpha: the T (with T0 = 300 K) at which the paper's
#: L(T) gives its tabulated 4.723e-5 /K (docs/fit.md, "Which T the paper's alpha belongs to")
PAPER_ALPHA_TEMPERATURE = 389.0


class Inputs(StrictModel):
    equilibrate: Path = InputPathField(description="equilibrate run directory (or its summary.json)")
    tensile: Path = InputPathField(description="tensile run directory (or its summary.json)")
    bulk: Path = InputPathField(description="bulk run directory (or its summary.json)")
    conductivity: Path = InputPathField(description="conductivity run directory (or its summary.json)")
    expansion: Path = InputPathField(description="expansion run directory (or its summary.json)")


class Window(StrictModel):
    lower: Optional[float] = Field(None, description="smallest x used in the fit (strain, dV/V or T); none: no bound")
    upper: Optional[float] = Field(None, description="largest x used in the fit; none: no bound")
    trim_start: float = Field(0.0, ge=0.0, lt=0.5, description="fraction of the windowed points dropped at the low-x end")
    trim_end: float = Field(0.0, ge=0.0, lt=0.5, description="fraction of the windowed points dropped at the high-x end")

    @model_validator(mode="after")
    def _ordered(self):
        if self.lower is not None and self.upper is not None and self.upper <= self.lower:
            raise ValueError(f"upper {self.upper} must exceed lower {self.lower}")
        return self


class DensityFit(StrictModel):
    tail_fraction: float = Field(0.2, gt=0.0, le=1.0,
                                 description="last fraction of the equilibrate density trace averaged (mean +- std)")


class TensileFit(StrictModel):
    window: Window = Field(default_factory=Window, description="strain window of the sigma(eps) fits")
    degree: Literal[1, 2] = Field(2, description="polynomial of sigma_xx(eps): 2 (paper: sigma = a eps^2 + b eps + c, "
                                                 "E0 = b) or 1 (a straight line, a = 0: at eps -> 0 the quadratic's b "
                                                 "has ~4x the standard error of a line's slope, which matters when the "
                                                 "stress noise dominates, as in short small-box runs)")
    min_points: int = Field(6, ge=4, description="fewest points in the window for a fit")


class BulkFit(StrictModel):
    window: Window = Field(default_factory=lambda: Window(trim_start=0.05, trim_end=0.05),
                           description="dV/V window of the linear p_r fit (default drops 5 % at each end: "
                                       "the paper fits 'except for the endpoints')")
    min_points: int = Field(6, ge=3, description="fewest points in the window for a fit")


class ExpansionFit(StrictModel):
    length: Literal["length", "length_x", "length_y", "length_z"] = Field(
        "length", description="which /series length dataset is L(T)")
    temperature: Literal["temperature", "target_temperature"] = Field(
        "temperature", description="measured mean temperature or the thermostat target as T")
    reference_temperature: Optional[PositiveFloat] = Field(
        None, description="T0 of alpha(T) [K]; none: the artefact's reference_temperature attribute")
    alpha_temperature: PositiveFloat = Field(
        PAPER_ALPHA_TEMPERATURE, description="T [K] at which the single alpha of the card is quoted "
                                             "(389 K reproduces the paper's 4.723e-5 /K from its L(T))")
    window: Window = Field(default_factory=Window, description="temperature window of the L(T) fits")
    degree: Literal[1, 2] = Field(2, description="polynomial of L(T): 2 (paper; alpha(T) linear in T) or 1 (a "
                                                 "straight line: one alpha for the range, for few and noisy points)")
    min_points: int = Field(4, ge=4, description="fewest points in the window for the L(T) fit")
    weighted: bool = Field(True, description="weight each point by its standard error (series/<length>_error, "
                                             "written by the expansion stage since 2026-12-21) where the artefact "
                                             "has it; the covariance is then scaled by max(1, chi^2/dof)")


class SpecificHeat(StrictModel):
    value: PositiveFloat = Field(1090.0, description="c [J/(kg K)]; an input, MD does not give it here")
    uncertainty: Optional[float] = Field(None, ge=0.0, description="its uncertainty [J/(kg K)], none: unknown")
    source: str = Field("paper, Sec. 5 (1090 J/kgK); not computed by MD", description="where the value comes from")


class FitConfig(StrictModel):
    name: str = Field("polyimide_md", min_length=1, description="material card name")
    description: str = Field("", description="free text copied into the card")
    inputs: Inputs = Field(description="the five MD artefacts read")
    density: DensityFit = Field(default_factory=DensityFit)
    tensile: TensileFit = Field(default_factory=TensileFit)
    bulk: BulkFit = Field(default_factory=BulkFit)
    expansion: ExpansionFit = Field(default_factory=ExpansionFit)
    specific_heat: SpecificHeat = Field(default_factory=SpecificHeat)
    plots: bool = Field(True, description="write plots/*.png")
    reference_card: Optional[Path] = InputPathField(
        None, description="a card to compare with (e.g. ../materials/polyimide_paper.json): the card's "
                          "'comparison' gives each property's difference from it, relative and in units of "
                          "the MD uncertainty; none: no comparison")
    omit_unphysical: list[Literal["youngs_modulus", "bulk_modulus", "poisson_ratio", "thermal_expansion"]] = Field(
        default_factory=list,
        description="properties left out of the card, and named with their fitted value in its flags, when their "
                    "fit is unphysical (E or K <= 0, nu outside (-1, 0.5), alpha < 0) instead of failing the fit: "
                    "for runs too short to resolve them (smoke inputs always do this); empty: such a fit is an error")
    allow_mixed_provenance: bool = Field(
        False, description="accept MD inputs that do not all descend from the equilibrate input's final.data "
                           "(sha256 recorded in each stage's summary inputs); the card is then flagged "
                           "'mixed_provenance'. Default: refuse them")
