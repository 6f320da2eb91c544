"""Axis labels and units of the plotted fields (kept apart from matplotlib, so a driver can
name a figure without loading it)."""

LABELS = {
    "temperature": ("temperature", "K"),
    "constrained_thermal_stress": ("fully constrained thermal stress $-3\\,K\\,\\alpha\\,(T-T_0)$", "Pa"),
    "thermal_strain": ("thermal strain $\\alpha\\,(T-T_0)$", "-"),
    "displacement": ("displacement $u_x$", "m"),
    "displacement_magnitude": ("displacement magnitude $|u|$", "m"),
    "von_mises_stress": ("von Mises stress (mechanical)", "Pa"),
}
