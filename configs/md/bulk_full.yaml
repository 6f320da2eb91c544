# Full scale, paper: x, y, z at 5e-6 /fs up to +2.5% volume (16,530 steps of 0.1 fs), 8 seeds.
name: bulk_full
smoke: false
input: ../../runs/equilibrate/equilibrate_full
seeds: [101, 202, 303, 404, 505, 606, 707, 808]
temperature_K: 300
strain_rate_per_s: 5.0e9
max_volumetric_strain: 0.025
timestep_s: 1.0e-16
thermo_every: 100
run: {threads: auto, restart_every: 10000}   # checkpoints ~14 min apart at 2,470 katom-step/s (docs/cluster.md)
