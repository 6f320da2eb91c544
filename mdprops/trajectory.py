"""MD trajectories: the LAMMPS custom dumps (``id type x y z``, sorted by id) of a stage's runs,
written as one H5MD 1.1 file per trajectory with MDAnalysis' H5MD writer (topology from the
LAMMPS data file), which MDAnalysis, VMD/h5md plugins and other H5MD tools read.

A trajectory is a list of pieces, each a dump with the step window it may contribute. For a
chained run (:mod:`mdprops.chain`) each submission (part K) dumps to ``traj.K.dump`` and
contributes its frames from its start step up to the next part's start (as
:func:`~mdprops.chain.chained_thermo` does with the thermo rows); consecutive pieces overlap
at a restart step, and consecutive runs (a ramp, then a hold) at their shared boundary step:
every step is kept once (the first occurrence, the one computed inside the uninterrupted time
loop). A part that dumped nothing (a run started before trajectories were asked for, resumed
with one) contributes nothing: the trajectory then starts at the resume step. A frame cut off
by a kill is dropped. ``step`` is the LAMMPS integration step, ``time`` the simulated time.
Units: MDAnalysis' native Angstrom and ps in the H5MD file (``unit`` attributes say so).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Optional, Sequence

import numpy as np

from mdsph.artefacts import atomic_path

ATOM_STYLE = "id type charge x y z"      # atom_style charge data files (every stage's topology)


#: frames per run of the default interval (``trajectory_every: null``)
DEFAULT_FRAMES = 50


def interval(setting: Optional[int], thermo_every: int, steps: int) -> int:
    """Steps between the frames of a run of ``steps`` steps: ``setting`` when given (0: no
    trajectory), else about :data:`DEFAULT_FRAMES` frames on the thermo grid."""
    if setting is not None:
        return int(setting)
    every = int(thermo_every)
    return max(every, -(-int(steps) // DEFAULT_FRAMES // every) * every)


@dataclass
class Piece:
    """Frames of ``dump`` with ``lo <= step <= hi`` (None: unbounded); time of a frame =
    ``t0_s + (step - step0) * dt_s``."""
    dump: Path
    lo: Optional[int]
    hi: Optional[int]
    step0: int
    t0_s: float
    dt_s: float


def read_dump(path: Path) -> Iterator[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
    """(step, box lo (3,), box hi (3,), positions (N, 3) sorted by atom id) of every complete
    frame of an orthogonal-box LAMMPS custom dump with columns id ... x y z."""
    with open(path) as fh:
        lines = fh.read().splitlines()
    i, n_lines = 0, len(lines)
    while i < n_lines:
        if lines[i].strip() != "ITEM: TIMESTEP":
            i += 1
            continue
        try:
            step = int(lines[i + 1])
            n = int(lines[i + 3])
            bounds = np.array([[float(v) for v in lines[i + 5 + k].split()[:2]] for k in range(3)])
            head = lines[i + 8].split()[2:]
            rows = lines[i + 9:i + 9 + n]
            if len(rows) < n:
                return                                       # cut off by a kill
            data = np.array([r.split() for r in rows], dtype=float)
        except (IndexError, ValueError):
            return
        if data.shape != (n, len(head)):
            return
        ids = data[:, head.index("id")]
        pos = data[:, [head.index(c) for c in ("x", "y", "z")]][np.argsort(ids, kind="stable")]
        yield step, bounds[:, 0], bounds[:, 1], pos
        i += 9 + n


def chain_pieces(workdir: Path, dt_s: float, step0: int = 0, t0_s: float = 0.0) -> list[Piece]:
    """The pieces of one chained run: part K's ``traj.K.dump`` from its start step to the next
    part's start."""
    from .chain import chain_windows

    wd = Path(workdir)
    return [Piece(wd / f"traj.{part}.dump", start, nxt, step0, t0_s, dt_s) for part, start, nxt in chain_windows(wd)]


def write_h5md(topology: Path, pieces: Sequence[Piece], out: Path, *, every: Optional[int] = None) -> dict:
    """Write the frames of ``pieces`` (each step once) to ``out`` (atomically) when there is
    any; returns ``{"frames", "first_step", "last_step"[, "every"]}`` (steps None without frames)."""
    pieces = [p for p in pieces if Path(p.dump).is_file() and Path(p.dump).stat().st_size > 0]
    frames: list[tuple[int, float, np.ndarray, np.ndarray]] = []
    seen: set[int] = set()
    for p in pieces:
        for step, lo, hi, pos in read_dump(p.dump):
            if step in seen or (p.lo is not None and step < p.lo) or (p.hi is not None and step > p.hi):
                continue
            seen.add(step)
            frames.append((step, (p.t0_s + (step - p.step0) * p.dt_s) * 1e12, hi - lo, pos - lo))
    frames.sort(key=lambda f: f[0])
    rec = {"frames": len(frames), "first_step": frames[0][0] if frames else None,
           "last_step": frames[-1][0] if frames else None}
    if every is not None:
        rec["every"] = int(every)
    if not frames:
        return rec
    import MDAnalysis as mda
    from MDAnalysis.coordinates.H5MD import H5MDWriter

    from mdsph import __version__

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        u = mda.Universe(str(topology), format="DATA", atom_style=ATOM_STYLE)
        n = u.atoms.n_atoms
        if frames[0][3].shape != (n, 3):
            from mdsph.errors import ArtefactError

            raise ArtefactError(f"{pieces[0].dump}: {frames[0][3].shape[0]} atoms per frame, the topology "
                                f"{topology} has {n}")
        order = np.argsort(u.atoms.ids, kind="stable")      # dump rows are sorted by id
        ts = u.trajectory.ts
        with atomic_path(out) as tmp:
            with H5MDWriter(str(tmp), n, positions=True, velocities=False, forces=False, author="mdsph",
                            creator="mdsph", creator_version=__version__, timeunit="ps",
                            lengthunit="Angstrom") as w:
                for step, t_ps, edges, pos in frames:
                    xyz = np.empty((n, 3), dtype=np.float32)
                    xyz[order] = pos
                    ts.positions = xyz
                    ts.dimensions = [*edges, 90.0, 90.0, 90.0]
                    ts.data["step"] = int(step)
                    ts.time = t_ps
                    w.write(u.atoms)
            import h5py

            with h5py.File(tmp, "a") as f:               # declare the units module its unit attributes use
                f.require_group("h5md/modules/units").attrs["version"] = np.array([1, 0], dtype=np.int32)
    return rec


def dumps_to_h5md(topology: Path, parts: Sequence[tuple], out: Path, *,
                  name: str = "mdsph", atom_style: str = ATOM_STYLE) -> dict:
    """Equilibrate's segments: ``parts`` = (dump file, first step of its segment, simulated time
    at that step [s], timestep of the segment [s][, first step, last step of the part's window])
    in run order, every step kept once (the window: a killed part's frames after the step the
    next part resumed from are not the run's)."""
    return write_h5md(topology, [Piece(Path(d), *(tuple(w) + (None, None))[:2], b, t, dt)
                                 for d, b, t, dt, *w in parts], out)
