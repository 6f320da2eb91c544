"""Shared stage plumbing: reading the equilibrated state, HDF5/plot writing, results base."""
from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Optional

import numpy as np
from pydantic import Field, model_validator

from mdsph.artefacts import SCHEMA_VERSIONS, atomic_path, input_record, read_artefact, sha256_file
from mdsph.config import InputPathField, StrictModel, validate
from mdsph.errors import ArtefactError


from ..forcefield import LennardJones, ReaxFF
from ..settings import RunSettings


class StageBase(StrictModel):
    name: str = Field(..., description="run name (used in plots)")
    smoke: bool = Field(False, description="reduced smoke config (results not physical)")
    input: str = InputPathField(..., description="output directory (or summary.json) of the equilibrate stage")
    timestep_s: float = Field(1e-16, gt=0, description="MD time step (paper: 0.1 fs)")
    thermo_every: int = Field(100, ge=1, description="thermo output interval (steps)")
    trajectory_every: Optional[int] = Field(
        None, ge=0, description="steps between atom-position frames of each run's trajectory (trajectories/*.h5md, "
                                "H5MD); a multiple of thermo_every; null: about 50 frames per run on the thermo "
                                "grid; 0: no trajectory. Output only: changing it never voids a run's checkpoints")
    run: RunSettings = Field(default_factory=RunSettings)

    @model_validator(mode="after")
    def _trajectory_on_thermo_grid(self):
        check_trajectory_every(self.trajectory_every, self.thermo_every)
        return self


def check_trajectory_every(every: Optional[int], thermo_every: int) -> None:
    """A trajectory frame falls on a thermo step (its box and temperature are in the thermo output)."""
    if every and every % thermo_every:
        raise ValueError(f"trajectory_every ({every}) must be a multiple of thermo_every ({thermo_every}) "
                         f"(0: no trajectory, null: the default)")


def write_trajectories(out_dir: Path, topology: Path, trajectories: dict) -> tuple[dict, list[Path]]:
    """``trajectories = {name: (pieces, every)}`` (:mod:`mdprops.trajectory`) ->
    ``out_dir/trajectories/<name>.h5md`` each; returns the summary records ``{name: {file,
    frames, first_step, last_step, every}}`` and the files written."""
    from ..trajectory import write_h5md

    recs, files = {}, []
    for name, (pieces, every) in trajectories.items():
        if not every:
            continue
        path = Path(out_dir) / "trajectories" / f"{name}.h5md"
        rec = write_h5md(topology, pieces, path, every=every)
        if rec["frames"]:
            files.append(path)
            rec = {"file": f"trajectories/{name}.h5md", **rec}
        recs[name] = rec
    return recs, files


class EquilibratedState:
    """The equilibrate artefact a downstream stage starts from (checked on load)."""

    def __init__(self, path: str | Path):
        doc = read_artefact(path, "mdsph.equilibrate")
        root = Path(path)
        root = root if root.is_dir() else root.parent
        self.dir = root
        self.summary = doc
        files = {f["path"]: f["sha256"] for f in doc.get("files", [])}
        self.data = root / "final.data"
        if not self.data.is_file():
            raise ArtefactError(f"{self.data}: missing from the equilibrate artefact {root} (re-run equilibrate)")
        self.sha256 = sha256_file(self.data)
        if "final.data" in files and self.sha256 != files["final.data"]:
            raise ArtefactError(f"{self.data}: changed since the equilibrate run wrote it (sha256 mismatch); "
                                f"re-run equilibrate")
        ff_cfg = doc.get("config", {}).get("force_field")
        if not isinstance(ff_cfg, dict) or "kind" not in ff_cfg:
            raise ArtefactError(f"{root / 'summary.json'}: no force_field in its config")
        model = ReaxFF if ff_cfg["kind"] == "reaxff" else LennardJones
        res = doc.get("results", {})
        rec = res.get("force_field_file")
        if model is ReaxFF and isinstance(rec, dict) and rec.get("path"):
            # the parameter file equilibrate used (its config holds the path as written, relative
            # to that config file): the same file, unchanged, for every downstream stage
            ff_cfg = dict(ff_cfg, file=rec["path"])
            if not Path(rec["path"]).is_file():
                raise ArtefactError(f"{rec['path']}: the ReaxFF parameter file of the equilibrate artefact {root} "
                                    f"is missing")
            if rec.get("sha256") and sha256_file(rec["path"]) != rec["sha256"]:
                raise ArtefactError(f"{rec['path']}: the ReaxFF parameter file changed since the equilibrate run "
                                    f"{root} used it (sha256 mismatch); restore it or re-run equilibrate")
        self.force_field = validate(model, ff_cfg, f"{root / 'summary.json'} (config.force_field)")
        self.n_atoms = int(res.get("n_atoms", 0))
        self.mass_kg = float(res.get("mass_kg", float("nan")))
        self.smoke = bool(res.get("smoke", False))

    def header(self) -> str:
        """First line of every input made from this state (LAMMPS comment): ties a finished run
        in the work dir to the exact equilibrated state, so resume never reuses a stale run."""
        return f"# mdsph: from {Path(os.path.normpath(self.data))} sha256 {self.sha256}\n"

    def inputs(self) -> list[dict]:
        recs = [input_record(self.dir / "summary.json", "mdsph.equilibrate",
                             self.summary.get("schema_version", SCHEMA_VERSIONS["mdsph.equilibrate"])),
                input_record(self.data)]
        if isinstance(self.force_field, ReaxFF):
            recs.append(dict(input_record(self.force_field.path()), schema="reaxff.parameter_file"))
        return recs


def reset_work(out_dir: Path, force: bool) -> Path:
    work = Path(out_dir) / "work"
    if force and work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True, exist_ok=True)
    return work


def write_h5(path: Path, datasets: dict[str, tuple[np.ndarray, str]], attrs: Optional[dict[str, dict]] = None) -> Path:
    """Write ``{"/group/name": (array, unit)}`` atomically; ``attrs = {"/group": {key: value}}``."""
    import h5py

    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as h5:
            for name, (arr, unit) in datasets.items():
                ds = h5.create_dataset(name, data=np.asarray(arr))
                ds.attrs["unit"] = unit
            for name, a in (attrs or {}).items():
                obj = h5.require_group(name) if name not in h5 else h5[name]
                for k, v in a.items():
                    obj.attrs[k] = v
    return Path(path)


def save_figure(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def figure():
    import matplotlib

    matplotlib.use("Agg")
    matplotlib.rcParams["axes.formatter.useoffset"] = False   # absolute tick labels, no "+2.471e1" offset
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=(6.4, 4.2))


def info_complete(path: Path) -> bool:
    """An info file our scripts ``print ... file``: present and whole (LAMMPS writes it in place;
    a kill mid-write leaves it empty or cut, without its final newline)."""
    try:
        text = Path(path).read_text()
    except OSError:
        return False
    return text.endswith("\n") and "step" in text.split()


def read_info(path: Path) -> dict[str, float]:
    """The ``print ... file`` info line written by our scripts."""
    parts = Path(path).read_text().split()
    return {parts[i]: float(parts[i + 1]) for i in range(0, len(parts) - 1, 2)}


def data_box(path: Path) -> tuple[float, float, float]:
    """Box edge lengths (A) from a LAMMPS data file header."""
    lengths = {}
    with open(path) as fh:
        for line in fh:
            parts = line.split()
            if len(parts) >= 4 and parts[2] in ("xlo", "ylo", "zlo"):
                lengths[parts[2][0]] = float(parts[1]) - float(parts[0])
            if line.strip() in ("Atoms", "Masses") or line.startswith("Atoms"):
                break
    if len(lengths) != 3:
        raise ArtefactError(f"{path}: no box in the data file header")
    return lengths["x"], lengths["y"], lengths["z"]


def structure_check(data: Path, cutoff_m: float = 1.5e-10) -> dict:
    """Read a LAMMPS data file with MDAnalysis: atom count, density from its masses and box, and
    the closest interatomic distance (minimum image; None when no pair is within ``cutoff_m``)."""
    import warnings

    import MDAnalysis as mda
    from MDAnalysis.lib.distances import self_capped_distance

    from ..units import ANGSTROM, AVOGADRO

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            u = mda.Universe(str(data), format="DATA", atom_style="id type charge x y z")
    except (ValueError, OSError) as exc:
        return {"error": f"MDAnalysis could not read {Path(data).name}: {exc}"}
    box = u.dimensions
    _, d = self_capped_distance(u.atoms.positions, max_cutoff=cutoff_m / ANGSTROM, box=box)
    vol = float(np.prod(box[:3])) * ANGSTROM ** 3
    return {"n_atoms": int(u.atoms.n_atoms),
            "density_kg_m3": float(u.atoms.masses.sum()) * 1e-3 / AVOGADRO / vol,
            "closest_pair_m": float(d.min()) * ANGSTROM if len(d) else None}


#: element of each atomic mass (g/mol) that the polyimide and LJ data files use
_ELEMENT_BY_MASS = {12.011: "C", 1.008: "H", 15.999: "O", 14.007: "N"}


def _bond_graph(data: Path, replicate=(1, 1, 1)):
    """(elements, bonds as a set of sorted index pairs, n_fragments) of a LAMMPS data file, with
    bonds guessed by MDAnalysis from distances (minimum image; vdW radii x 0.55, MDAnalysis'
    default rule). ``replicate``: the data file holds one unit that the run replicated."""
    import warnings

    import MDAnalysis as mda
    from MDAnalysis.topology.guessers import guess_bonds

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        u = mda.Universe(str(data), format="DATA", atom_style="id type charge x y z")
    masses = np.round(u.atoms.masses, 3)
    try:
        elements = np.array([_ELEMENT_BY_MASS[float(m)] for m in masses])
    except KeyError as exc:
        raise ArtefactError(f"{data}: atom mass {exc.args[0]} is not C, H, N or O (chemistry check)") from None
    pos = u.atoms.positions
    box = u.dimensions
    radius = {"C": 1.7, "H": 1.1, "O": 1.52, "N": 1.55}
    by_type = {str(t): radius[e] for t, e in zip(u.atoms.types, elements)}
    bonds = guess_bonds(u.atoms, pos, box=box, vdwradii=by_type)
    n = len(elements)
    pairs = {tuple(sorted((int(a), int(b)))) for a, b in bonds}
    # connected components (union-find)
    parent = list(range(n))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for a, b in pairs:
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[ra] = rb
    fragments = len({find(a) for a in range(n)})
    return elements, pairs, fragments


def chemistry_check(reference: Path, final: Path, units: int | None) -> dict:
    """The polyimide's chemistry after a run, against the minimised start (``reference``): the
    formula, the bonds guessed from distances (none broken or formed) and the connected
    fragments (one cross-linked network per unit: ``units`` fragments). ``ok`` is all three."""
    try:
        el0, b0, f0 = _bond_graph(reference)
        el1, b1, f1 = _bond_graph(final)
    except (ValueError, OSError) as exc:      # a data file MDAnalysis cannot parse: no verdict
        return {"ok": None, "error": f"MDAnalysis could not read the data files: {exc}"}
    units = f0 if units is None else units      # a data-file start: as many fragments as it had
    formula = {e: int(np.count_nonzero(el1 == e)) for e in ("C", "H", "N", "O")}
    same_formula = len(el0) == len(el1) and bool(np.all(el0 == el1))
    broken = sorted(b0 - b1)
    formed = sorted(b1 - b0)
    ok = same_formula and not broken and not formed and f1 == units
    return {"ok": bool(ok), "formula": formula, "same_formula_as_start": same_formula,
            "bonds_start": len(b0), "bonds_final": len(b1), "bonds_broken": len(broken), "bonds_formed": len(formed),
            "examples_broken": [[int(a) + 1, int(b) + 1] for a, b in broken[:5]],
            "examples_formed": [[int(a) + 1, int(b) + 1] for a, b in formed[:5]],
            "fragments_start": f0, "fragments_final": f1, "units": units,
            "rule": "bonds guessed by MDAnalysis (d < 0.55 (r_i + r_j), vdW radii C 1.7, H 1.1, O 1.52, N 1.55 A)"}
