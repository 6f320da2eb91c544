# Paper Sec. 5 report: the four runs made by scripts/insulation_study.sh (or the demo).
name: insulation_report
bare: ../../runs/insulation/aluminium_plate
insulated: ../../runs/insulation/aluminium_polyimide_plate
fdm_bare: ../../runs/insulation/fdm_aluminium_bar_fine
fdm_insulated: ../../runs/insulation/fdm_aluminium_polyimide_bar_fine
probe: midline
times: [5.0, 10.0, 25.0, 50.0]
interface_x: 0.05
interface_band: 0.01
