# Longer triaxial run at 3,168 atoms from the committed dense state (2026-12-21, second session;
# docs/results/md/README.md, "Tension to 5 % and bulk to +5 % volume"). Differences from
# bulk_dense.yaml, and why: +5 % volume instead of +2.5 % (6,559 steps at 1e10 /s per axis; the
# slope error falls as D^-1.5 at a fixed rate), a thermo row every 10 steps instead of 20.
# Checkpoints every 1000 steps: a re-run resumes.
name: bulk_dense_5pct
smoke: false
input: ../../docs/results/md/dense_2x2x2_cycle2   # the committed dense state
seeds: [101]
temperature_K: 300
strain_rate_per_s: 1.0e10
max_volumetric_strain: 0.05
timestep_s: 2.5e-16
thermo_every: 10
run: {threads: 1, restart_every: 1000, executor: {kind: serial}}
