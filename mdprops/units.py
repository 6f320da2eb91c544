"""LAMMPS ``units real`` <-> SI. Configs and artefacts are SI; only LAMMPS inputs are 'real'."""
from __future__ import annotations

AVOGADRO = 6.02214076e23
KCAL_PER_MOL = 4184.0 / AVOGADRO     # J per (kcal/mol)
ANGSTROM = 1e-10                     # m
FS = 1e-15                           # s
ATM = 101325.0                       # Pa
GRAM_PER_MOL = 1e-3 / AVOGADRO       # kg per (g/mol)
G_PER_CM3 = 1000.0                   # kg/m^3
KB_SI = 1.380649e-23                # J/K (exact since SI 2019)
KB_REAL = 0.0019872067               # kcal/(mol K) (LAMMPS force->boltz in real units)

