"""LAMMPS input generation (pure functions: config values in, input text out).

Everything here is in LAMMPS ``units real`` (A, fs, atm, kcal/mol, K); the callers convert from
SI. Kept free of I/O so the generated commands can be tested without running LAMMPS.
"""
from __future__ import annotations

from typing import Optional, Sequence

from .forcefield import init_commands, setup_commands

THERMO = "step temp press density vol lx ly lz pxx pyy pzz pe etotal"


def start_commands(ff, *, data: Optional[str] = None, restart: Optional[str] = None,
                   replicate: Sequence[int] = (1, 1, 1)) -> list[str]:
    if (data is None) == (restart is None):
        raise ValueError("give exactly one of data / restart")
    if data is not None:
        cmds = init_commands() + [f"read_data {data}"]
        if tuple(replicate) != (1, 1, 1):
            cmds.append("replicate {} {} {}".format(*replicate))
    else:
        cmds = [f"read_restart {restart}"]
    return cmds + setup_commands(ff)


def thermo_commands(every: int, extra: str = "") -> list[str]:
    return [f"thermo_style custom {THERMO}{(' ' + extra) if extra else ''}",
            "thermo_modify norm no flush yes lost error", f"thermo {int(every)}"]


def trajectory_commands(every: int, dump_file: str) -> list[str]:
    """Atom positions every ``every`` steps (LAMMPS custom dump sorted by id; frames on multiples
    of ``every``); output only, marked so (:data:`mdprops.chain.OUTPUT_MARK`): not part of a
    chained run's identity. ``every`` <= 0: nothing."""
    from .chain import OUTPUT_MARK

    if every <= 0:
        return []
    return [f"dump traj all custom {int(every)} {dump_file} id type x y z {OUTPUT_MARK}",
            f"dump_modify traj sort id {OUTPUT_MARK}"]


def info_command(path: str) -> str:
    return f'print "natoms $(atoms) mass $(mass(all)) vol $(vol) lx $(lx) ly $(ly) lz $(lz) step $(step)" file {path} screen no'


def velocity_command(temperature: float, seed: int) -> str:
    return f"velocity all create {temperature:g} {int(seed)} dist gaussian mom yes rot yes"


def ensemble_fix(ensemble: str, t0: float, t1: float, tdamp: float, p0: Optional[float], p1: Optional[float],
                 pdamp: Optional[float], couple: str = "iso", fix_id: str = "ens") -> str:
    if ensemble == "nve":
        return f"fix {fix_id} all nve"
    if ensemble == "nvt":
        return f"fix {fix_id} all nvt temp {t0:g} {t1:g} {tdamp:g}"
    if ensemble == "npt":
        return f"fix {fix_id} all npt temp {t0:g} {t1:g} {tdamp:g} {couple} {p0:g} {p1:g} {pdamp:g}"
    raise ValueError(f"unknown ensemble {ensemble!r}")


def minimize_script(ff, data: str, replicate: Sequence[int], etol: float, ftol: float, maxiter: int,
                    maxeval: int, box_relax_atm: Optional[float], out_restart: str, out_data: str,
                    info: str, thermo_every: int) -> str:
    cmds = start_commands(ff, data=data, replicate=replicate)
    cmds += thermo_commands(thermo_every)
    cmds += ["min_style cg"]
    if box_relax_atm is not None:
        cmds.append(f"fix relax all box/relax iso {box_relax_atm:g} vmax 0.001")
    cmds += [f"minimize {etol:g} {ftol:g} {int(maxiter)} {int(maxeval)}"]
    if box_relax_atm is not None:
        cmds.append("unfix relax")
    cmds += ["reset_timestep 0", f"write_restart {out_restart}", f"write_data {out_data} nocoeff", info_command(info)]
    return "\n".join(cmds) + "\n"


def segment_script(ff, *, restart: str, timestep_fs: float, ensemble_cmd: str, steps_total: int,
                   step_begin: int, step_end: int, resume: bool, velocity: Optional[str],
                   thermo_every: int, restart_every: int, ckpt_pattern: str, out_restart: str,
                   out_data: Optional[str], info: str, dump_every: int = 0, dump_file: Optional[str] = None) -> str:
    """One equilibration segment from a restart; ``resume`` continues a partly done segment;
    ``dump_every`` > 0 writes atom positions to ``dump_file`` (LAMMPS custom dump, sorted by id)."""
    cmds = start_commands(ff, restart=restart)
    cmds += [f"timestep {timestep_fs:g}"] + thermo_commands(thermo_every)
    if velocity and not resume:
        cmds.append(velocity)
    cmds.append(ensemble_cmd)
    if restart_every > 0:
        cmds.append(f"restart {int(restart_every)} {ckpt_pattern}")
    if dump_every > 0 and dump_file:
        cmds += [f"dump traj all custom {int(dump_every)} {dump_file} id type x y z",
                 "dump_modify traj sort id"]
    from .chain import TIMER_MARK

    cmds.append(TIMER_MARK)           # a wall-time budget (timer timeout) goes here, or nothing
    if resume:
        cmds.append(f"run {int(step_end)} upto start {int(step_begin)} stop {int(step_end)}")
    else:
        cmds.append(f"run {int(steps_total)}")
    # stopped at the budget: a checkpoint at this step, and not the segment's outputs
    cmds.append(f'if "$(step) < {int(step_end)}" then "write_restart {ckpt_pattern}" "jump SELF unfinished"')
    cmds.append(f"write_restart {out_restart}")
    if out_data:
        cmds.append(f"write_data {out_data} nocoeff")
    cmds.append(info_command(info))
    cmds.append("label unfinished")
    return "\n".join(cmds) + "\n"


def lateral_barostat_fix(kind: str, *, p_atm: float, pdamp_fs: float, temperature: float, tdamp_fs: float,
                         thermostat: bool, modulus_atm: float) -> list[str]:
    """The time integration of uniaxial-stress tension: y and z barostatted at ``p_atm`` each
    (``couple none``), x left to ``fix deform``. ``nose_hoover``: ``fix nph`` (or ``fix npt``
    with ``thermostat``) on y and z; ``berendsen``: ``fix nve`` + ``fix press/berendsen`` (first-order
    relaxation of the lateral box with time constant ~ pdamp; works at T -> 0, where the
    Nose-Hoover barostat mass (N+1) kB T pdamp^2 vanishes and the box runs away)."""
    lat = f"y {p_atm:.10g} {p_atm:.10g} {pdamp_fs:g} z {p_atm:.10g} {p_atm:.10g} {pdamp_fs:g} couple none"
    if kind == "nose_hoover":
        if thermostat:
            return [f"fix ens all npt temp {temperature:g} {temperature:g} {tdamp_fs:g} {lat}"]
        return [f"fix ens all nph {lat}"]
    if kind == "berendsen":
        return ["fix ens all nve", f"fix bar all press/berendsen {lat} modulus {modulus_atm:.10g} dilate all"]
    raise ValueError(f"unknown lateral barostat {kind!r}")


def deform_chain_scripts(ff, *, data: str, timestep_fs: float, temperature: float, seed: int, axes: str,
                         erate_per_fs: float, steps: int, thermo_every: int, restart_every: int,
                         name: str = "run", pre_steps: int = 0, pre_tdamp_fs: float = 100.0,
                         pre_ensemble: str = "nvt", pre_p_atm: float = 1.0, pre_pdamp_fs: float = 250.0,
                         ensemble: Optional[Sequence[str]] = None, dump_every: int = 0) -> tuple[str, str]:
    """(fresh, resume) inputs of one chained tensile/bulk run (:mod:`mdprops.chain`): the
    production run starts at step 0, writes ``ckpt/NAME.<step>.restart`` every ``restart_every``
    steps, may stop at a wall-time budget (``timer timeout``, inserted at the marker line) and
    then writes a restart; ``resume`` continues from ``{RESTART}`` with
    ``run N upto start 0 stop N`` and the same ``fix deform`` (whose start box LAMMPS keeps
    in the restart file), so the box follows the uninterrupted run exactly. ``ensemble``: the
    integration fixes (default ``fix nve``; uniaxial stress: :func:`lateral_barostat_fix`).
    ``dump_every`` > 0: atom positions of the production run to ``traj.{PART}.dump``.
    ``pre_steps`` > 0: a pre-equilibration before step 0 (not checkpointed: a kill during it
    restarts it), ``pre_ensemble`` ``nvt``, or ``npt`` (``aniso`` at ``pre_p_atm``: relaxes the box
    shape, so that a barostatted production run does not start with a deviatoric pre-stress)."""
    from .chain import PART_MARK, RESTART_MARK, TIMER_MARK, checkpoint_commands, finish_commands

    spec = " ".join(f"{a} erate {erate_per_fs:.10g}" for a in axes)
    ens = list(ensemble) if ensemble else ["fix ens all nve"]
    prod = ens + [f"fix def all deform 1 {spec} remap x"] + checkpoint_commands(name, restart_every)
    prod += trajectory_commands(dump_every, f"traj.{PART_MARK}.dump")
    cmds = start_commands(ff, data=data)
    cmds += [f"timestep {timestep_fs:g}", velocity_command(temperature, seed)]
    if pre_steps > 0:
        cmds += thermo_commands(thermo_every)
        if pre_ensemble == "nvt":
            pre = f"fix pre all nvt temp {temperature:g} {temperature:g} {pre_tdamp_fs:g}"
        elif pre_ensemble == "npt":
            pre = (f"fix pre all npt temp {temperature:g} {temperature:g} {pre_tdamp_fs:g} "
                   f"aniso {pre_p_atm:.10g} {pre_p_atm:.10g} {pre_pdamp_fs:g}")
        else:
            raise ValueError(f"unknown pre-equilibration ensemble {pre_ensemble!r}")
        cmds += [pre, f"run {int(pre_steps)}", "unfix pre"]
    cmds += ["reset_timestep 0"] + thermo_commands(thermo_every) + prod
    cmds += [TIMER_MARK, f"run {int(steps)}"] + finish_commands(name, steps)
    res = start_commands(ff, restart=RESTART_MARK)
    res += [f"timestep {timestep_fs:g}"] + thermo_commands(thermo_every) + prod
    res += [TIMER_MARK, f"run {int(steps)} upto start 0 stop {int(steps)}"] + finish_commands(name, steps)
    return "\n".join(cmds) + "\n", "\n".join(res) + "\n"


def chained_npt_scripts(ff, *, start_data: Optional[str] = None, start_restart: Optional[str] = None,
                        timestep_fs: float, t0: float, t1: float, p_atm: float, tdamp_fs: float, pdamp_fs: float,
                        couple: str, fix_id: str, begin: int, steps: int, thermo_every: int, restart_every: int,
                        name: str = "run", seed: Optional[int] = None, final: Sequence[str] = (),
                        dump_every: int = 0) -> tuple[str, str]:
    """(fresh, resume) inputs of one chained NPT run (expansion): temperature t0 -> t1 over
    ``steps`` (a ramp, or a hold when t0 == t1), global steps ``begin`` ... ``begin + steps``;
    ``final`` runs once the run is done (write_data / write_restart for the next run);
    ``dump_every`` > 0: atom positions to ``traj.{PART}.dump``."""
    from .chain import PART_MARK, RESTART_MARK, TIMER_MARK, checkpoint_commands, finish_commands

    end = begin + steps
    body = thermo_commands(thermo_every) + [ensemble_fix("npt", t0, t1, tdamp_fs, p_atm, p_atm, pdamp_fs, couple, fix_id)]
    body += checkpoint_commands(name, restart_every) + trajectory_commands(dump_every, f"traj.{PART_MARK}.dump")
    fresh = start_commands(ff, data=start_data, restart=start_restart) + [f"timestep {timestep_fs:g}"]
    if seed is not None:
        fresh.append(velocity_command(t0, seed))
    fresh += body + [TIMER_MARK, f"run {int(steps)}"] + finish_commands(name, end, final)
    res = start_commands(ff, restart=RESTART_MARK) + [f"timestep {timestep_fs:g}"] + body
    res += [TIMER_MARK, f"run {int(end)} upto start {int(begin)} stop {int(end)}"] + finish_commands(name, end, final)
    return "\n".join(fresh) + "\n", "\n".join(res) + "\n"


def conductivity_chain_scripts(ff, *, data: str, timestep_fs: float, temperature: float, seed: int,
                               equil_steps: int, tdamp_fs: float, exchange_every: int, nbins: int, swaps: int,
                               production_steps: int, sample_every: int, block_steps: int, thermo_every: int,
                               restart_every: int, kb: float, equil_final: str = "final.restart",
                               equil_restart: Optional[str] = None, npt_steps: int = 0, p_atm: float = 1.0,
                               pdamp_fs: float = 1000.0, npt_tdamp_fs: Optional[float] = None,
                               npt_restart: Optional[str] = None,
                               dump_every: Optional[dict[str, int]] = None) -> dict[str, tuple[str, str]]:
    """Chained inputs of the conductivity stage: ``npt`` (NPT at ``temperature`` / ``p_atm``,
    steps 0 ... N, ends with ``final.restart``: the paper's "equilibrated at 300 K and 1 atm"),
    ``equil`` (NVT at the NPT's final box, steps 0 ... E, ends with a restart) and ``production``
    (NVE + Muller-Plathe, steps 0 ... P after ``reset_timestep 0``), each as (fresh, resume);
    the first phase present creates the velocities. Production checkpoints fall on block
    boundaries (``block_steps``), the profile of each submission goes to ``profile.{PART}.txt``
    and ``f_mp`` restarts at 0 in each submission (``chain.chained_thermo(cumulative=["f_mp"])``
    adds the running totals). ``dump_every``: per phase, atom positions every so many steps to
    ``traj.{PART}.dump`` (output only)."""
    from .chain import PART_MARK, RESTART_MARK, TIMER_MARK, checkpoint_commands, finish_commands

    dump_every = dump_every or {}
    traj = {k: trajectory_commands(dump_every.get(k, 0), f"traj.{PART_MARK}.dump") for k in ("npt", "equil", "production")}
    out = {}
    if npt_steps > 0:
        if npt_restart is None:
            raise ValueError("an NPT phase needs npt_restart (the restart the next phase starts from)")
        out["npt"] = chained_npt_scripts(
            ff, start_data=data, timestep_fs=timestep_fs, t0=temperature, t1=temperature, p_atm=p_atm,
            tdamp_fs=npt_tdamp_fs or tdamp_fs, pdamp_fs=pdamp_fs, couple="iso", fix_id="npt", begin=0,
            steps=npt_steps, thermo_every=thermo_every, restart_every=restart_every, seed=seed,
            final=["write_restart final.restart"], dump_every=dump_every.get("npt", 0))

    def start(kind_restart: Optional[str]) -> list[str]:
        """The start of a phase's fresh input: the previous phase's restart, or the data file
        with new velocities when it is the first phase."""
        if kind_restart is not None:
            return start_commands(ff, restart=kind_restart) + [f"timestep {timestep_fs:g}"]
        return start_commands(ff, data=data) + [f"timestep {timestep_fs:g}", velocity_command(temperature, seed)]

    before_equil = npt_restart if npt_steps > 0 else None
    if equil_steps > 0:
        body = thermo_commands(thermo_every) + [f"fix eq all nvt temp {temperature:g} {temperature:g} {tdamp_fs:g}"]
        body += checkpoint_commands("run", restart_every) + traj["equil"]
        fin = finish_commands("run", equil_steps, [f"write_restart {equil_final}"])
        fresh = start(before_equil) + (["reset_timestep 0"] if before_equil else [])
        fresh += body + [TIMER_MARK, f"run {int(equil_steps)}"] + fin
        res = start_commands(ff, restart=RESTART_MARK) + [f"timestep {timestep_fs:g}"] + body
        res += [TIMER_MARK, f"run {int(equil_steps)} upto start 0 stop {int(equil_steps)}"] + fin
        out["equil"] = ("\n".join(fresh) + "\n", "\n".join(res) + "\n")
    prod = ["fix ens all nve",
            f"fix mp all thermal/conductivity {int(exchange_every)} z {int(nbins)} swap {int(swaps)}",
            "compute ke all ke/atom", f"variable tatom atom c_ke/(1.5*{kb:.10g})",
            f"compute layers all chunk/atom bin/1d z lower {1.0 / nbins:.12g} units reduced",
            f"fix prof all ave/chunk {int(sample_every)} {int(block_steps // sample_every)} {int(block_steps)} "
            f"layers v_tatom file profile.{PART_MARK}.txt"]
    prod += thermo_commands(thermo_every, extra="f_mp")
    prod += checkpoint_commands("run", block_steps if restart_every > 0 else 0) + traj["production"]
    fin = finish_commands("run", production_steps)
    fresh = start(equil_restart if equil_steps > 0 else before_equil)
    fresh += ["reset_timestep 0"] + prod + [TIMER_MARK, f"run {int(production_steps)}"] + fin
    res = start_commands(ff, restart=RESTART_MARK) + [f"timestep {timestep_fs:g}"] + prod
    res += [TIMER_MARK, f"run {int(production_steps)} upto start 0 stop {int(production_steps)}"] + fin
    out["production"] = ("\n".join(fresh) + "\n", "\n".join(res) + "\n")
    return out
