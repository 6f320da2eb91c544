"""Force-field configs and the LAMMPS commands that set them up (after read_data/restart).

Every stage is force-field agnostic: it asks this module for the pair setup. ReaxFF (the
paper) and Lennard-Jones (cheap, published reference values for testing the analysis) are
both run in LAMMPS ``units real`` so the SI conversion is the same for both.
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal, Optional, Union

from pydantic import Field, field_validator

from mdsph.config import InputPathField, StrictModel
from mdsph.errors import ConfigError

from .units import ANGSTROM, AVOGADRO, KCAL_PER_MOL

ELEMENT_MASS = {"C": 12.011, "H": 1.008, "O": 15.999, "N": 14.007}


#: the ReaxFF parameter file used when ``force_field.file`` is not given
DEFAULT_REAXFF = "ffield.reax.lg"


def shipped_reaxff_files() -> list[str]:
    """Names of the ReaxFF parameter files shipped in the lammps wheel's potentials folder."""
    from .lammps_env import potentials_dir

    d = potentials_dir()
    return sorted(p.name for p in d.glob("ffield.reax*")) if d.is_dir() else []


class ReaxFF(StrictModel):
    kind: Literal["reaxff"] = "reaxff"
    file: Optional[str] = InputPathField(
        None, bare_names=True,
        description="ReaxFF parameter file: a file name shipped with the lammps wheel (ffield.reax.lg: C/H/O/N with "
                    "low-gradient dispersion, the default when null; ffield.reax.rdx, ffield.reax.budzien, ...) or "
                    "your own file (e.g. a Kapton/polyimide set), recorded with its sha256 in every stage's inputs")
    elements: list[str] = Field(["C", "H", "O", "N"], description="element of each atom type, in type order")
    lgvdw: Optional[bool] = Field(None, description="low-gradient dispersion (needed by ffield.reax.lg); default: on when the file name contains '.lg'")
    qeq_cutoff_m: float = Field(10e-10, gt=0, description="QEq cutoff")
    qeq_tolerance: float = Field(1e-6, gt=0, description="QEq convergence tolerance")
    neighbor_skin_m: float = Field(2e-10, gt=0)
    safezone: float = Field(1.6, ge=1.0, description="ReaxFF memory margin for neighbour/bond lists (LAMMPS default 1.2; raise it when a run compresses the box several-fold)")
    mincap: int = Field(100, ge=1, description="ReaxFF minimum list capacity per atom (LAMMPS default 50)")

    @field_validator("elements")
    @classmethod
    def _known_elements(cls, v):
        """Checked on load, before any structure is built: the data files need each type's mass."""
        unknown = [e for e in v if e not in ELEMENT_MASS]
        if unknown:
            raise ValueError(f"unknown element(s) {', '.join(map(repr, unknown))}; allowed: "
                             f"{', '.join(ELEMENT_MASS)} (the C/H/O/N ReaxFF sets shipped with the wheel)")
        if not v:
            raise ValueError("at least one element is needed")
        return v

    def path(self) -> Path:
        """The parameter file: a path (resolved by the config's path rule), or a bare name of a
        file shipped in the wheel's potentials folder (null: ffield.reax.lg)."""
        from .lammps_env import potentials_dir

        if self.file is None:
            return potentials_dir() / DEFAULT_REAXFF
        p = Path(self.file)
        if p.name == self.file and not p.exists():
            return potentials_dir() / self.file
        return p

    def source(self) -> str:
        """'shipped' (a file of the lammps wheel) or 'user'."""
        from .lammps_env import potentials_dir

        try:
            return "shipped" if self.path().resolve().parent == potentials_dir().resolve() else "user"
        except OSError:
            return "user"

    def record(self) -> dict:
        """What the summaries record about the parameter file (the stages downstream of
        equilibrate use this path and check the sha256)."""
        from mdsph.artefacts import sha256_file

        path = self.path()
        return {"name": path.name, "path": str(path.resolve()), "sha256": sha256_file(path), "source": self.source()}

    def describe(self) -> str:
        return f"ReaxFF {self.path().name}"


class LennardJones(StrictModel):
    kind: Literal["lj"] = "lj"
    epsilon_J: float = Field(1.654e-21, gt=0, description="well depth (argon: 1.654e-21 J = 119.8 K kB)")
    sigma_m: float = Field(3.405e-10, gt=0, description="size (argon: 3.405 A)")
    mass_kg: float = Field(39.948e-3 / AVOGADRO, gt=0, description="atomic mass (argon)")
    cutoff_sigma: float = Field(2.5, gt=1, description="cutoff in units of sigma")
    tail: bool = Field(False, description="analytic long-range tail correction to energy and pressure")
    shift: bool = Field(False, description="shift the potential to zero at the cutoff")

    def describe(self) -> str:
        return f"Lennard-Jones rc={self.cutoff_sigma:g} sigma"

    # reduced-unit helpers
    @property
    def eps_kcal(self) -> float:
        return self.epsilon_J / KCAL_PER_MOL

    @property
    def sigma_A(self) -> float:
        return self.sigma_m / ANGSTROM

    @property
    def mass_gmol(self) -> float:
        return self.mass_kg * AVOGADRO * 1e3


ForceField = Annotated[Union[ReaxFF, LennardJones], Field(discriminator="kind")]


def init_commands() -> list[str]:
    return ["units real", "atom_style charge", "boundary p p p", "atom_modify map array"]


def setup_commands(ff: ReaxFF | LennardJones) -> list[str]:
    """Pair style, coefficients, charge equilibration and neighbour settings."""
    if isinstance(ff, ReaxFF):
        path = ff.path()
        if not path.is_file():
            shipped = ", ".join(shipped_reaxff_files()) or "none found"
            raise ConfigError(f"force_field.file: {ff.file!r} -> {path} not found (ReaxFF parameter file: a path "
                              f"relative to the config file, or one of the wheel's files: {shipped})")
        lg = ff.lgvdw if ff.lgvdw is not None else ".lg" in path.name
        return [
            # safezone/mincap above LAMMPS's 1.2/50: a 396-atom unit compressed at 30 katm ran out of
            # far-neighbour space ('ran out of space on far_nbrs') with the defaults
            f"pair_style reaxff NULL checkqeq yes{' lgvdw yes' if lg else ''} safezone {ff.safezone:g} mincap {ff.mincap:d}",
            f"pair_coeff * * {path} {' '.join(ff.elements)}",
            f"neighbor {ff.neighbor_skin_m / ANGSTROM:g} bin",
            "neigh_modify every 1 delay 0 check yes",
            f"fix qeq all qeq/reaxff 1 0.0 {ff.qeq_cutoff_m / ANGSTROM:g} {ff.qeq_tolerance:g} reaxff",
        ]
    rc = ff.cutoff_sigma * ff.sigma_A
    return [
        f"pair_style lj/cut {rc:.6f}",
        f"pair_coeff * * {ff.eps_kcal:.8g} {ff.sigma_A:.8g}",
        f"pair_modify shift {'yes' if ff.shift else 'no'} tail {'yes' if ff.tail else 'no'}",
        f"neighbor {0.3 * ff.sigma_A:.4f} bin",
        "neigh_modify every 1 delay 0 check yes",
    ]


def type_masses(ff: ReaxFF | LennardJones) -> list[float]:
    """g/mol per atom type (for data files written by us)."""
    if isinstance(ff, ReaxFF):
        try:
            return [ELEMENT_MASS[e] for e in ff.elements]
        except KeyError as exc:
            raise ConfigError(f"force_field.elements: no mass known for element {exc.args[0]!r}") from None
    return [ff.mass_gmol]


#: ReaxFF list-memory margins: they change no physics, so resuming with other values is allowed
MEMORY_KEYS = {"safezone", "mincap"}
