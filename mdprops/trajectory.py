"""MD trajectories: the LAMMPS custom dumps of a stage's runs, read with MDAnalysis (topology
from the LAMMPS data file) and written as one H5MD file with MDAnalysis' H5MD writer, which
MDAnalysis, VMD/h5md plugins and other H5MD tools read.

Each dump is one submission (part) of a segment; consecutive parts overlap at the checkpoint
step a resumed part restarts from, and consecutive segments at their shared boundary step:
every step is kept once (the first occurrence). ``step`` is the LAMMPS step (cumulative over
the segments), ``time`` the simulated time from the segments' own timesteps.
Units: MDAnalysis' native Angstrom and ps in the H5MD file (``unit`` attributes say so).
"""
from __future__ import annotations

import warnings
from pathlib import Path
from typing import Sequence

from mdsph.artefacts import atomic_path


def dumps_to_h5md(topology: Path, parts: Sequence[tuple[Path, int, float, float]], out: Path, *,
                  name: str = "mdsph", atom_style: str = "id type charge x y z") -> dict:
    """``parts``: (dump file, first step of its segment, simulated time at that step [s],
    timestep of the segment [s]) in run order. Writes ``out`` (atomically) when any frame was
    dumped; returns ``{"frames": n}``."""
    parts = [p for p in parts if Path(p[0]).is_file() and Path(p[0]).stat().st_size > 0]
    if not parts:
        return {"frames": 0}
    import MDAnalysis as mda
    from MDAnalysis.coordinates.H5MD import H5MDWriter

    from mdsph import __version__

    frames = 0
    seen: set[int] = set()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        top = mda.Universe(str(topology), format="DATA", atom_style=atom_style)
        n = top.atoms.n_atoms
        with atomic_path(out) as tmp:
            with H5MDWriter(str(tmp), n, positions=True, velocities=False, forces=False, author="mdsph",
                            creator="mdsph", creator_version=__version__, timeunit="ps",
                            lengthunit="Angstrom") as w:
                for dump, begin, t_begin_s, dt_s in parts:
                    u = mda.Universe(str(topology), str(dump), topology_format="DATA", format="LAMMPSDUMP",
                                     atom_style=atom_style)
                    for ts in u.trajectory:
                        step = int(ts.data.get("step", ts.frame))
                        if step in seen:
                            continue
                        seen.add(step)
                        ts.data["step"] = step
                        ts.time = (t_begin_s + (step - begin) * dt_s) * 1e12     # ps
                        w.write(u.atoms)
                        frames += 1
            import h5py
            import numpy as np

            with h5py.File(tmp, "a") as f:               # declare the units module its unit attributes use
                f.require_group("h5md/modules/units").attrs["version"] = np.array([1, 0], dtype=np.int32)
    return {"frames": frames}
