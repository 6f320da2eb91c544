"""``mdsph plan STAGE CONFIG``: the LAMMPS inputs, the batch job script and the projected cost of
an MD stage, without running anything.

Rates are projections from ``run.cost`` (default: the dense 3,168-atom ReaxFF polyimide state
measured on this project's 2-core VM, 12.06 katom-step/s on 2 cores = 6.03 per core, assumed
per cluster core, times ``parallel_efficiency``); nothing here is measured on a cluster.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from mdsph.errors import ConfigError

from .structure import structure_atoms
from .cluster import JobPlan, is_batch, job_script, plan_job, task_settings
from .settings import RunSettings, format_hms

#: the paper's box at 1.36 g/cm^3 for 202,752 atoms [A], scaled as N^(1/3) when no input exists yet
PAPER_BOX_A = 133.4
PAPER_ATOMS = 202752


@dataclass
class PlannedTask:
    label: str
    atoms: int
    steps: int
    inputs: list[tuple[str, str]]       # (name, LAMMPS input text)
    job: Optional[JobPlan] = None


@dataclass
class StagePlan:
    stage: str
    run: RunSettings
    tasks: list[PlannedTask]
    notes: list[str] = field(default_factory=list)
    concurrent: bool = True             # tasks are independent (else: one after the other)

    @property
    def atom_steps(self) -> float:
        return sum(t.atoms * t.steps for t in self.tasks)


class _PlaceholderState:
    """Stands in for the equilibrate artefact when it does not exist yet."""

    def __init__(self, input_dir: str, atoms: int, force_field):
        self.data = Path(input_dir) / "final.data"
        self.n_atoms = atoms
        self.force_field = force_field
        self.sha256 = "(not yet run)"

    def header(self) -> str:
        return f"# mdsph: from {Path(os.path.normpath(self.data))} sha256 {self.sha256}\n"


def _state(cfg, atoms: Optional[int], notes: list[str]):
    from .forcefield import ReaxFF
    from .stages.common import EquilibratedState

    summary = Path(cfg.input)
    summary = summary / "summary.json" if summary.suffix != ".json" else summary
    if summary.exists():
        st = EquilibratedState(cfg.input)
        if atoms and atoms != st.n_atoms:
            notes.append(f"--atoms {atoms} ignored: the input {cfg.input} has {st.n_atoms} atoms")
        return st
    if not atoms:
        raise ConfigError(f"input: {cfg.input} does not exist yet; give the atom count with --atoms "
                          f"(full scale: {PAPER_ATOMS})")
    notes.append(f"input {cfg.input} does not exist yet: inputs shown with its future path, ReaxFF, {atoms} atoms")
    return _PlaceholderState(cfg.input, atoms, ReaxFF())


def _box_A(state, atoms: int) -> float:
    from .stages.common import data_box

    if Path(state.data).exists():
        return data_box(state.data)[2]
    return PAPER_BOX_A * (atoms / PAPER_ATOMS) ** (1 / 3)


def plan_stage(stage: str, cfg, atoms: Optional[int] = None) -> StagePlan:
    notes: list[str] = []
    run = cfg.run
    if stage == "equilibrate":
        from .stages.equilibrate import minimize_input, segment_input

        n = atoms or structure_atoms(cfg.structure)
        tasks = [PlannedTask("minimise", n, cfg.minimize.maxiter if cfg.minimize.enabled else 0,
                             [("min", minimize_input(cfg))])]
        begin, prev = 0, "min.restart"
        for k, seg in enumerate(cfg.segments):
            tasks.append(PlannedTask(f"segment {k} {seg.name}", n, seg.steps,
                                     [(f"seg{k}", segment_input(cfg, k, begin, prev, False))]))
            begin += seg.steps
            prev = f"seg{k}.restart"
        notes.append("minimisation counted as maxiter force evaluations (an upper bound)")
        notes.append("segments run one after another; each resumes from its newest checkpoint "
                     "(run.restart_every) after a kill")
        return StagePlan(stage, run, tasks, notes, concurrent=False)
    state = _state(cfg, atoms, notes)
    n = state.n_atoms
    work = Path("<out>/work")
    if stage in ("tensile", "bulk"):
        from .stages.deform import build_seed_runs

        steps = cfg.steps if stage == "tensile" else cfg.n_steps()
        runs = build_seed_runs(cfg, state, work, "x" if stage == "tensile" else "xyz", steps, 1)
        tasks = [PlannedTask(f"seed {seed}", n, steps + cfg.pre_equilibration_steps,
                             [(f"seed_{seed} (first submission)", r.script),
                              (f"seed_{seed} (resubmission)", r.resume)])
                 for seed, r in zip(cfg.seeds, runs)]
        notes.append("each seed is one independent task (one batch job at a time); a task that reaches its "
                     "wall-time budget writes a restart and is resubmitted")
        return StagePlan(stage, run, tasks, notes)
    if stage == "conductivity":
        from .stages.conductivity import build_runs
        from .units import ANGSTROM

        lz = _box_A(state, n)
        nbins = cfg.n_slabs or max(4, int(round(lz * ANGSTROM / cfg.slab_width_m / 2)) * 2)
        runs = build_runs(cfg, state, work, nbins, 1)
        tasks = [PlannedTask(f"{r.info['phase']}", n, r.end - r.begin,
                             [(f"{r.info['phase']} (first submission)", r.script),
                              (f"{r.info['phase']} (resubmission)", r.resume)]) for r in runs]
        notes.append(f"{nbins} slabs from lz = {lz:.1f} A" + ("" if Path(state.data).exists() else
                     " (the paper's 133.4 A scaled to the atom count: the input does not exist yet)"))
        notes.append("equilibration, then production in one task (sequence); production checkpoints and resumes on "
                     "block boundaries (block_steps)")
        return StagePlan(stage, run, tasks, notes, concurrent=False)
    if stage == "expansion":
        from .stages.expansion import build_runs

        ref, seqs = build_runs(cfg, state, work, 1, 1)
        tasks = [PlannedTask("reference T0", n, cfg.reference_steps,
                             [("reference (first submission)", ref.script),
                              ("reference (resubmission)", ref.resume)])]
        for T, seq in zip(cfg.temperatures_K, seqs):
            inputs = []
            for r in seq.runs:
                inputs += [(f"T_{T:g}/{r.info['phase']} (first submission)", r.script)]
                if r.info["phase"] == "hold":
                    inputs += [(f"T_{T:g}/hold (resubmission)", r.resume)]
            tasks.append(PlannedTask(f"T {T:g} K", n, cfg.ramp_steps + cfg.hold_steps, inputs))
        notes.append("expansion: the reference run first, then the target temperatures as independent tasks "
                     "(each a chained ramp, then a chained hold)")
        return StagePlan(stage, run, tasks, notes)
    raise ConfigError(f"stage '{stage}': plan knows equilibrate, tensile, bulk, conductivity, expansion")


def _cores(run: RunSettings) -> int:
    if is_batch(run):
        return run.executor.dask.nodes * run.executor.dask.cores
    threads = run.threads if run.threads != "auto" else 1
    return max(1, run.mpi_ranks()) * int(threads)


def cost_rows(plan: StagePlan) -> list[dict]:
    rows = []
    for t in plan.tasks:
        t.job = plan_job(plan.run, t.atoms, max(1, t.steps), ranks=_cores(plan.run))
        rows.append({"task": t.label, "atoms": t.atoms, "steps": t.steps, "atom_steps": t.atoms * t.steps,
                     "cores": t.job.ranks, "katom_steps_per_s": t.job.katom_steps_per_s, "task_s": t.job.task_s,
                     "core_hours": t.job.core_hours, "jobs": t.job.jobs_per_task, "walltime": t.job.walltime,
                     "memory_per_node_GB": t.job.memory_per_node / 1024 ** 3})
    return rows


def _hms(s: float) -> str:
    return format_hms(s) if s < 360000 else f"{s / 86400:.1f} d"


def render(plan: StagePlan, show_inputs: bool = True) -> str:
    rows = cost_rows(plan)
    c = plan.run.cost
    out = [f"# mdsph plan: {plan.stage}", ""]
    if show_inputs:
        for t in plan.tasks:
            for name, text in t.inputs:
                out += [f"## LAMMPS input: {name}", "```", text.rstrip("\n"), "```", ""]
    batch = is_batch(plan.run)
    if batch:
        big = max(plan.tasks, key=lambda t: t.atoms * t.steps)
        ts = task_settings(plan.run)
        out += [f"## job script ({plan.run.executor.dask.cluster}; one per task submission, sized for "
                f"'{big.label}')", "```", job_script(plan.run, big.job, name=plan.stage).rstrip("\n"), "```", "",
                "each task then launches: `" + " ".join(ts.launcher) + " python -m mdprops.lammps_run IN LOG 1 1`", ""]
    out += ["## projected cost", "",
            f"rate model: {c.katom_steps_per_core_s:g} katom-step/s per core (measured: dense 3,168-atom ReaxFF "
            f"polyimide, 12.06 katom-step/s on this project's 2 cores; assumed equal per cluster core) x "
            f"{c.parallel_efficiency:g} parallel efficiency (assumed) x cores", ""]
    out += ["| task | atoms | steps | atom-steps | cores | katom-step/s | LAMMPS time | core-hours | jobs | "
            "wall time per job | memory per node |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['task']} | {r['atoms']:,} | {r['steps']:,} | {r['atom_steps']:.3g} | {r['cores']} | "
                   f"{r['katom_steps_per_s']:.4g} | {_hms(r['task_s'])} | {r['core_hours']:.4g} | "
                   f"{r['jobs'] if batch else '-'} | {r['walltime'] if batch else '-'} | "
                   f"{r['memory_per_node_GB']:.0f} GB |")
    total_s = [r["task_s"] for r in rows]
    if plan.stage == "expansion":      # the reference run first, then the targets at once
        wall = total_s[0] + max(total_s[1:], default=0.0)
    else:
        wall = max(total_s) if plan.concurrent else sum(total_s)
    out += ["", f"total: {plan.atom_steps:.3g} atom-steps, {sum(r['core_hours'] for r in rows):.4g} core-hours; "
            f"wall time {_hms(wall)} with " + ("all tasks at once" if plan.concurrent else "the tasks in sequence")]
    if plan.run.restart_every > 0 and rows:
        r0 = max(rows, key=lambda r: r["atom_steps"])
        every_s = plan.run.restart_every * r0["atoms"] / (r0["katom_steps_per_s"] * 1e3)
        plan.notes.append(f"checkpoints every run.restart_every = {plan.run.restart_every} steps (rounded up to the "
                          f"thermo grid) = {_hms(every_s)} of projected wall time for '{r0['task']}'; at a job's end "
                          f"the run stops run.chain.margin_s = {plan.run.chain.margin_s} s early and writes a restart")
    out += [""] + [f"note: {n}" for n in plan.notes]
    return "\n".join(out) + "\n"
