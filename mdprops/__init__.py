"""MD property stages (LAMMPS/ReaxFF): equilibrate, tensile, bulk, conductivity, expansion.

Physics/analysis live in plain typed functions (:mod:`mdprops.analysis`,
:mod:`mdprops.structure`); LAMMPS input generation in :mod:`mdprops.scripts`; running LAMMPS in
:mod:`mdprops.engine`; the stage drivers (config -> runs -> artefacts) in :mod:`mdprops.stages`.
"""
