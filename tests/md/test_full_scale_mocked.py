"""Full-scale (paper) configs through the real stage drivers with LAMMPS mocked: the generated
input commands must carry the paper's numbers (a real run takes months on this machine).

The fake LAMMPS executes the file-producing commands of a script (write_restart/write_data/
print file/ave/chunk file) and writes a log whose thermo block follows the script's
``thermo_style`` so the drivers' parsing and artefact writing run unchanged.
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from .conftest import CONFIGS, run_stage

L_BOX = 133.4       # A: 8x8x8 units at 1.36 g/cm^3 (paper's L(300 K) = 133.0 A)
COLS = {"step": "Step", "temp": "Temp", "press": "Press", "density": "Density", "vol": "Volume", "lx": "Lx",
        "ly": "Ly", "lz": "Lz", "pxx": "Pxx", "pyy": "Pyy", "pzz": "Pzz", "pe": "PotEng", "etotal": "TotEng",
        "f_mp": "f_mp"}


class FakeLammps:
    def __init__(self):
        self.scripts: list[str] = []

    def __call__(self, script, workdir, name, settings, threads, on_step=None):
        workdir = Path(workdir)
        workdir.mkdir(parents=True, exist_ok=True)
        self.scripts.append(script)
        (workdir / f"{name}.in").write_text(script)
        step, cols, every, out = 0, ["Step"], 100, []
        erate, dt, temp = 0.0, 1.0, 300.0
        for line in script.splitlines():
            w = line.split()
            if not w:
                continue
            if w[0] == "read_restart":
                step = int((workdir / w[1]).read_text().split()[0])
            elif w[0] == "reset_timestep":
                step = int(w[1])
            elif w[0] == "thermo_style":
                cols = [COLS[c] for c in w[2:]]
            elif w[0] == "thermo":
                every = int(w[1])
            elif w[0] == "timestep":
                dt = float(w[1])
            elif w[0] == "fix" and w[3] == "deform":
                erate = float(w[7])
            elif w[0] == "fix" and len(w) > 6 and w[3] in ("nvt", "npt") and w[4] == "temp":
                temp = float(w[6])        # thermostatted: the thermo reaches the target (MD thermo check)
            elif w[0] in ("run", "minimize"):
                n = int(w[1]) if w[0] == "run" else 10
                end = n if "upto" in w else step + n
                out.append(self._block(cols, step, end, every, erate * dt, temp))
                step = end
            elif w[0] == "write_restart":
                (workdir / w[1]).parent.mkdir(parents=True, exist_ok=True)
                (workdir / w[1]).write_text(f"{step}\n")
            elif w[0] == "write_data":
                (workdir / w[1]).write_text(
                    f"fake\n\n202752 atoms\n4 atom types\n\n0 {L_BOX} xlo xhi\n0 {L_BOX} ylo yhi\n0 {L_BOX} zlo zhi\n\nMasses\n")
            elif w[0] == "print" and "file" in w and w[1] == '"step':
                (workdir / w[w.index("file") + 1]).write_text(f"step {step}\n")
            elif w[0] == "print" and "file" in w:
                path = w[w.index("file") + 1]
                (workdir / path).write_text(f"natoms 202752 mass 1943193.6 vol {L_BOX ** 3} lx {L_BOX} ly {L_BOX} "
                                            f"lz {L_BOX} step {step}\n")
            elif w[0] == "fix" and w[3] == "ave/chunk":
                nfreq = int(w[6])
                nb = int(re.search(r"thermal/conductivity \d+ z (\d+)", script).group(1))
                lines = ["# Chunk-averaged data for fix prof and group all", "# Timestep Number-of-chunks Total-count",
                         "# Chunk Coord1 Ncount v_tatom"]
                total = int(script.split("\nrun ")[-1].split()[0])      # production run length
                for s in range(nfreq, total + 1, nfreq):
                    lines.append(f"{s} {nb} 202752")
                    for i in range(nb):
                        z = (i + 0.5) / nb
                        lines.append(f"{i + 1} {z} {202752 / nb} {250 + 100 * (1 - abs(2 * z - 1))}")
                (workdir / w[-1]).write_text("\n".join(lines) + "\n")
        (workdir / f"{name}.log").write_text("LAMMPS (fake)\n" + "".join(out))
        return workdir / f"{name}.log"

    @staticmethod
    def _block(cols, begin, end, every, erate, temp=300.0):  # erate per step
        rows = sorted({begin, end, begin + (end - begin) // 2 // every * every})
        text = "   " + " ".join(cols) + "\n"
        for s in rows:
            vals = {"Step": s, "Temp": temp, "Press": 1.0 - 1e4 * erate * s, "Density": 1.36,
                    "Lx": L_BOX * (1 + erate * (s - begin)), "Ly": L_BOX, "Lz": L_BOX, "Pxx": -5e5 * erate * s,
                    "Pyy": 1.0, "Pzz": 1.0, "PotEng": -1e6, "TotEng": -9e5, "f_mp": 1e-3 * s}
            vals["Volume"] = vals["Lx"] * L_BOX * L_BOX
            text += " ".join(f"{vals[c]:.10g}" for c in cols) + "\n"
        return text + f"Loop time of 1.0 on 1 procs for {end - begin} steps with 202752 atoms\n"


@pytest.fixture(scope="module")
def mocked(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    fake = FakeLammps()
    import mdprops.chain as ch
    import mdprops.stages.deform as d
    import mdprops.stages.equilibrate as e

    for mod in (ch, e):
        mp.setattr(mod, "run_input", fake)

    def fake_structure(st, ff, path, quiet=True):
        Path(path).write_text("fake structure\n")
        return {"kind": "polyimide", "formula": "C222H108N18O48", "unit_atoms": 396, "replicate": st.replicate}

    mp.setattr(e, "build_structure", fake_structure)
    try:
        root = tmp_path_factory.mktemp("full_mocked")
        out = {"root": root, "fake": fake}
        n0 = 0
        serial = "run.executor.kind=serial"
        for stage, cfg in [("equilibrate", "equilibrate_full"), ("tensile", "tensile_full"), ("bulk", "bulk_full"),
                           ("conductivity", "conductivity_full"), ("expansion", "expansion_full")]:
            sets = [] if stage == "equilibrate" else [f"input={root / 'equilibrate'}", serial]
            out[stage] = run_stage(stage, CONFIGS / f"{cfg}.yaml", root / stage, *sets)
            out[f"{stage}_scripts"] = fake.scripts[n0:]
            n0 = len(fake.scripts)
        yield out
    finally:
        mp.undo()


def test_equilibrate_full_scale_commands(mocked):
    mn, *segs = mocked["equilibrate_scripts"]
    assert "replicate 8 8 8" in mn and "min_style cg" in mn and "minimize 1e-06" in mn
    assert "pair_style reaxff NULL checkqeq yes lgvdw yes" in mn and "ffield.reax.lg C H O N" in mn
    assert "fix qeq all qeq/reaxff 1 0.0 10 1e-06 reaxff" in mn
    assert len(segs) == 4
    assert all("timestep 0.1\n" in s for s in segs)
    assert "fix ens all nvt temp 500 500 10\n" in segs[0] and "run 100000\n" in segs[0]
    assert "velocity all create 500 " in segs[0] and "dist gaussian" in segs[0]
    assert "fix ens all npt temp 500 500 10 iso 1500 1500 100\n" in segs[1] and "run 100000\n" in segs[1]
    assert "fix ens all npt temp 500 300 10 iso 1500 1 100\n" in segs[2] and "run 100000\n" in segs[2]
    assert "fix ens all npt temp 300 300 10 iso 1 1 100\n" in segs[3] and "run 500000\n" in segs[3]
    assert "restart 10000 ckpt/seg3.*.restart" in segs[3]
    assert mocked["equilibrate"]["results"]["n_atoms"] == 202752
    assert mocked["equilibrate"]["results"]["total_steps"] == 800000


def test_tensile_full_scale_commands(mocked):
    scripts = mocked["tensile_scripts"]
    assert len(scripts) == 8
    seeds = sorted(int(re.search(r"velocity all create 300 (\d+) dist gaussian", s).group(1)) for s in scripts)
    assert seeds == [101, 202, 303, 404, 505, 606, 707, 808]
    for s in scripts:
        assert "fix ens all nve\n" in s and "fix def all deform 1 x erate 5e-06 remap x\n" in s
        assert "run 100000\n" in s and "timestep 0.1\n" in s and "nvt" not in s
    assert mocked["tensile"]["results"]["max_strain"] == pytest.approx(5e-6 * 0.1 * 100000, rel=1e-3)


def test_bulk_full_scale_commands(mocked):
    scripts = mocked["bulk_scripts"]
    assert len(scripts) == 8
    # (1 + 5e-7 n)^3 = 1.025  ->  n = 16530 steps of 0.1 fs, +1 because the stress of step n is
    # evaluated on the box of step n-1
    for s in scripts:
        assert "fix def all deform 1 x erate 5e-06 y erate 5e-06 z erate 5e-06 remap x\n" in s
        assert "run 16531\n" in s
    assert mocked["bulk"]["results"]["steps"] == 16531


def test_conductivity_full_scale_commands(mocked):
    npt, equil, s = mocked["conductivity_scripts"]
    # the paper's "equilibrated at 300 K and 1 atm": NPT first, new velocities there
    assert "fix npt all npt temp 300 300 10 iso 1 1 100\n" in npt and "run 100000\n" in npt
    assert "velocity all create 300" in npt and "write_restart final.restart" in npt
    assert "npt/final.restart" in equil and "reset_timestep 0" in equil and "velocity" not in equil
    assert "fix eq all nvt temp 300 300 10\n" in equil and "run 100000\n" in equil
    assert "write_restart final.restart" in equil
    # 133.4 A / 4 A slabs -> 34 bins (even)
    assert "fix mp all thermal/conductivity 100 z 34 swap 1\n" in s
    assert "equil/final.restart" in s and "reset_timestep 0" in s and "run 1000000\n" in s
    assert "compute layers all chunk/atom bin/1d z lower" in s and "thermo_style custom" in s and "f_mp" in s
    assert "restart 100000 ckpt/run.*.restart" in s          # production checkpoints on block boundaries
    r = mocked["conductivity"]["results"]
    assert r["n_slabs"] == 34 and r["area_m2"] == pytest.approx((L_BOX * 1e-10) ** 2)
    assert r["npt"]["enabled"] and r["npt"]["steps"] == 100000 and r["npt"]["pressure_target_Pa"] == 101325.0
    assert r["kappa_blocks_used"] == 7 and r["kappa_sem_W_mK"] is not None


def test_expansion_full_scale_commands(mocked):
    ref, *targets = mocked["expansion_scripts"]
    assert "fix hold all npt temp 300 300 10 iso 1 1 100\n" in ref and "run 100000\n" in ref
    assert "write_data reference.data nocoeff" in ref
    # each target: a chained ramp run, then a chained hold run from the ramp's final restart
    assert len(targets) == 20
    for T, ramp, hold in zip(range(310, 401, 10), targets[0::2], targets[1::2]):
        assert f"fix ramp all npt temp 300 {T} 10 iso 1 1 100\n" in ramp and "run 20000\n" in ramp
        assert "write_restart final.restart" in ramp
        assert f"fix hold all npt temp {T} {T} 10 iso 1 1 100\n" in hold and "run 80000\n" in hold
        assert f"T_{T}/ramp/final.restart" in hold
    assert mocked["expansion"]["results"]["n_points"] == 11
