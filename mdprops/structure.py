"""Initial structures: the superelastic-polyimide unit (RDKit), LJ lattices/gases, data files.

Structure reading (see docs/md-stages.md): a 1,3,5-tris(4-aminophenoxy)benzene cross-linker
whose three amine N become imide N; each branch carries ``repeat_units`` PMDA-ODA repeat units
-N(CO)2C6H2(CO)2N-C6H4-O-C6H4-; the last ODA of each branch is capped with H in place of its
terminal amine N (phenoxyphenyl end). With 3 repeat units per branch: C222H108N18O48, 396 atoms.
"""
from __future__ import annotations

import itertools
from pathlib import Path
from typing import Annotated, Literal, Optional, Union

import numpy as np
from pydantic import Field, field_validator

from mdsph.artefacts import atomic_path
from mdsph.config import InputPathField, StrictModel
from mdsph.errors import ConfigError

from .units import ANGSTROM, GRAM_PER_MOL

PMDA_ODA = "N1C(=O)c2cc3c(cc2C1=O)C(=O)N(C3=O)c4ccc(cc4)Oc5ccc(cc5)"


class PolyimideStructure(StrictModel):
    kind: Literal["polyimide"] = "polyimide"
    repeat_units: int = Field(3, ge=1, description="PMDA-ODA repeat units per cross-linker branch (paper reading: 3 -> 396 atoms)")
    replicate: list[int] = Field([1, 1, 1], min_length=3, max_length=3, description="unit replicated n x n x n (paper: 8 8 8 = 202,752 atoms)")
    initial_density_kg_m3: float = Field(400.0, gt=0, description="density of the initial periodic box (upper bound: lowered until no image contact)")
    min_image_contact_m: float = Field(2.5e-10, gt=0, description="required closest distance between an atom and any periodic image atom")
    rotation_trials: int = Field(500, ge=1, description="random orientations tried to clear image contacts before lowering the density")
    seed: int = Field(20231, description="RDKit embedding and orientation seed")
    mmff_max_iterations: int = Field(2000, ge=0, description="MMFF94 relaxation iterations after ETKDG embedding")

    @field_validator("replicate")
    @classmethod
    def _pos(cls, v):
        if any(n < 1 for n in v):
            raise ValueError("replication counts must be >= 1")
        return v


class FccStructure(StrictModel):
    kind: Literal["fcc"] = "fcc"
    cells: list[int] = Field([4, 4, 4], min_length=3, max_length=3, description="fcc unit cells along x, y, z (4 atoms each)")
    reduced_density: float = Field(1.0, gt=0, description="number density in units of sigma^-3 (LJ force field)")


class RandomGasStructure(StrictModel):
    kind: Literal["gas"] = "gas"
    n_atoms: int = Field(500, ge=2)
    reduced_density: float = Field(0.01, gt=0, description="number density in units of sigma^-3")
    seed: int = 1


class DataFileStructure(StrictModel):
    kind: Literal["data"] = "data"
    path: str = InputPathField(..., description="LAMMPS data file (atom_style charge)")
    replicate: list[int] = Field([1, 1, 1], min_length=3, max_length=3)


Structure = Annotated[Union[PolyimideStructure, FccStructure, RandomGasStructure, DataFileStructure],
                      Field(discriminator="kind")]


# --------------------------------------------------------------------- polyimide
def polyimide_smiles(repeat_units: int = 3) -> str:
    branch = "Oc6ccc(cc6)" + PMDA_ODA * repeat_units
    return f"c%10({branch})cc({branch})cc({branch})c%10"


def build_polyimide(repeat_units: int = 3, seed: int = 20231, mmff_max_iterations: int = 2000):
    """3D coordinates of the unit: ETKDG embedding (random start) + MMFF94 relaxation.

    Returns ``(symbols, coords_angstrom, formula)``."""
    from rdkit import Chem, RDLogger
    from rdkit.Chem import AllChem, rdMolDescriptors

    RDLogger.DisableLog("rdApp.*")
    mol = Chem.AddHs(Chem.MolFromSmiles(polyimide_smiles(repeat_units)))
    params = AllChem.ETKDGv3()
    params.randomSeed = int(seed)
    params.useRandomCoords = True
    params.maxIterations = 2000
    if AllChem.EmbedMolecule(mol, params) != 0:
        raise ConfigError(f"structure.seed: RDKit could not embed the polyimide unit with seed {seed}; try another seed")
    if mmff_max_iterations:
        AllChem.MMFFOptimizeMolecule(mol, maxIters=int(mmff_max_iterations))
    symbols = [a.GetSymbol() for a in mol.GetAtoms()]
    coords = np.asarray(mol.GetConformer().GetPositions(), dtype=float)
    return symbols, coords, rdMolDescriptors.CalcMolFormula(mol)


def closest_image_contact(coords: np.ndarray, box: float) -> float:
    """Smallest distance between an atom and any atom of a periodic image of the molecule
    (cubic box of edge ``box``; unwrapped molecule coordinates)."""
    from scipy.spatial import cKDTree

    tree = cKDTree(coords)
    extent = float(np.max(coords.max(0) - coords.min(0)))
    nmax = int(np.ceil(extent / box)) + 1
    best = np.inf
    for shift in itertools.product(range(-nmax, nmax + 1), repeat=3):
        if shift == (0, 0, 0):
            continue
        s = np.array(shift, dtype=float) * box
        # skip shifts that cannot bring anything within the current best distance
        if np.min(np.abs(s)) - extent > best and np.count_nonzero(shift) == 3:
            continue
        d, _ = tree.query(coords + s, k=1, distance_upper_bound=best)
        m = float(np.min(d))
        if m < best:
            best = m
    return best


def place_in_box(coords: np.ndarray, mass_gmol: float, density_kg_m3: float, min_contact_A: float,
                 trials: int, seed: int) -> tuple[np.ndarray, float, float, float]:
    """Orient the molecule in a cubic box at ``density`` clearing image contacts; if no
    orientation works, lower the density by 5% steps. Returns (coords, box_A, contact_A, rho)."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    x0 = coords - coords.mean(0)
    rho = density_kg_m3
    for _ in range(60):
        box = (mass_gmol * GRAM_PER_MOL / rho) ** (1 / 3) / ANGSTROM
        best = (-1.0, x0)
        for _k in range(trials):
            y = Rotation.random(random_state=rng.integers(2**31)).apply(x0)
            c = closest_image_contact(y, box)
            if c > best[0]:
                best = (c, y)
            if c >= min_contact_A:
                return y + box / 2, box, c, rho
        rho *= 0.95
    c, y = best
    return y + box / 2, box, c, rho


# --------------------------------------------------------------------- data files
def write_data_file(path: Path, box_A: np.ndarray, types: np.ndarray, coords_A: np.ndarray,
                    masses_gmol: list[float], charges: Optional[np.ndarray] = None, title: str = "mdsph") -> Path:
    """LAMMPS data file, atom_style charge, with image flags so molecules stay whole on replicate."""
    box_A = np.broadcast_to(np.asarray(box_A, float), (3,))
    n = len(types)
    q = np.zeros(n) if charges is None else charges
    img = np.floor(coords_A / box_A).astype(int)
    wrapped = coords_A - img * box_A
    lines = [f"{title}", "", f"{n} atoms", f"{len(masses_gmol)} atom types", "",
             f"0.0 {box_A[0]:.8f} xlo xhi", f"0.0 {box_A[1]:.8f} ylo yhi", f"0.0 {box_A[2]:.8f} zlo zhi",
             "", "Masses", ""]
    lines += [f"{i + 1} {m:.6f}" for i, m in enumerate(masses_gmol)]
    lines += ["", "Atoms # charge", ""]
    for i in range(n):
        x, y, z = wrapped[i]
        lines.append(f"{i + 1} {int(types[i])} {q[i]:.6f} {x:.8f} {y:.8f} {z:.8f} {img[i, 0]} {img[i, 1]} {img[i, 2]}")
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return Path(path)


def fcc_positions(cells: list[int], a: float) -> np.ndarray:
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    grid = np.array(list(itertools.product(*(range(c) for c in cells))), dtype=float)
    return ((grid[:, None, :] + basis[None, :, :]).reshape(-1, 3)) * a


def build_structure(st, ff, path: Path, quiet: bool = True) -> dict:
    """Write the initial data file for ``st``; returns a description for the summary."""
    from .forcefield import LennardJones, ReaxFF, type_masses

    path = Path(path)
    if isinstance(st, DataFileStructure):
        src = Path(st.path)
        if not src.is_file():
            raise ConfigError(f"structure.path: {src} not found (LAMMPS data file)")
        path.write_bytes(src.read_bytes())
        return {"kind": "data", "source": str(src), "replicate": st.replicate}
    if isinstance(st, PolyimideStructure):
        if not isinstance(ff, ReaxFF):
            raise ConfigError("structure.kind: 'polyimide' needs force_field.kind: reaxff")
        symbols, coords, formula = build_polyimide(st.repeat_units, st.seed, st.mmff_max_iterations)
        try:
            types = np.array([ff.elements.index(s) + 1 for s in symbols])
        except ValueError as exc:
            raise ConfigError(f"force_field.elements: {ff.elements} lacks an element of the unit ({exc})") from None
        masses = type_masses(ff)
        mass = float(sum(masses[t - 1] for t in types))
        x, box, contact, rho = place_in_box(coords, mass, st.initial_density_kg_m3, st.min_image_contact_m / ANGSTROM,
                                            st.rotation_trials, st.seed)
        write_data_file(path, np.array([box] * 3), types, x, masses, title=f"mdsph polyimide unit {formula}")
        n = len(types)
        return {"kind": "polyimide", "smiles": polyimide_smiles(st.repeat_units), "formula": formula,
                "unit_atoms": n, "replicate": st.replicate, "unit_mass_kg": mass * GRAM_PER_MOL,
                "unit_box_m": box * ANGSTROM, "initial_density_kg_m3": rho,
                "closest_image_contact_m": contact * ANGSTROM,
                "image_contact_ok": bool(contact >= st.min_image_contact_m / ANGSTROM)}
    if not isinstance(ff, LennardJones):
        raise ConfigError(f"structure.kind: '{st.kind}' is a Lennard-Jones test system; use force_field.kind: lj")
    if isinstance(st, FccStructure):
        a = (4.0 / st.reduced_density) ** (1 / 3) * ff.sigma_A
        x = fcc_positions(st.cells, a) + 0.25 * a * 0.0
        box = np.array(st.cells, float) * a
        write_data_file(path, box, np.ones(len(x), int), x + 1e-6, type_masses(ff), title="mdsph LJ fcc")
        return {"kind": "fcc", "lattice_constant_m": a * ANGSTROM, "cells": st.cells, "replicate": [1, 1, 1]}
    rng = np.random.default_rng(st.seed)
    L = (st.n_atoms / st.reduced_density) ** (1 / 3) * ff.sigma_A
    pts: list[np.ndarray] = []
    while len(pts) < st.n_atoms:
        p = rng.random(3) * L
        if pts:
            d = np.asarray(pts) - p
            d -= L * np.round(d / L)
            if np.min(np.einsum("ij,ij->i", d, d)) < (0.9 * ff.sigma_A) ** 2:
                continue
        pts.append(p)
    write_data_file(path, np.array([L] * 3), np.ones(st.n_atoms, int), np.asarray(pts), type_masses(ff), title="mdsph LJ gas")
    return {"kind": "gas", "box_m": L * ANGSTROM, "replicate": [1, 1, 1]}


def replicate_of(st) -> list[int]:
    return list(getattr(st, "replicate", [1, 1, 1]))


def structure_atoms(structure) -> int:
    """Atom count of a structure config without building it (ConfigError for a data file)."""
    import math

    if structure.kind == "polyimide":
        return 396 * math.prod(structure.replicate)
    if structure.kind == "fcc":
        return 4 * math.prod(structure.cells)
    if structure.kind == "gas":
        return structure.n_atoms
    raise ConfigError("structure.kind: 'data': give the atom count with --atoms")
