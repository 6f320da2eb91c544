# Full scale, paper: x at 5e-6 /fs (5e9 /s), NVE, 100,000 steps of 0.1 fs (5% strain), 8 seeds.
name: tensile_full
smoke: false
input: ../../runs/equilibrate/equilibrate_full
seeds: [101, 202, 303, 404, 505, 606, 707, 808]
temperature_K: 300
strain_rate_per_s: 5.0e9
steps: 100000
timestep_s: 1.0e-16
thermo_every: 100
run:
  threads: auto
  restart_every: 10000     # checkpoints ~14 min apart at 2,470 katom-step/s (docs/cluster.md)
  executor: {kind: process, workers: auto}   # cluster: {kind: dask, dask: {cluster: slurm, nodes: 4, cores: 128}} (docs/cluster.md)
