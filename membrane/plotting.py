"""A picture of one equilibrium.

The deformed sheet in section, the plate on it and the clamp, to scale (millimetres), with the
plate's height marked. matplotlib is imported when a figure is drawn, never by a solve.
"""
import numpy as np

SHEET = "#d98c3f"  # silicone
STEEL = "#6b6f76"  # the clamp
PLATE = "#4a78b0"


def plot_profile(eq, ax=None, n: int = 201):
    """Draw eq (an Equilibrium) on ax (a new figure's if None); returns ax.

    The sheet is drawn in section across both halves, its local thickness
    h / (l1 l2) (incompressible) about the mid-surface; the plate rests on
    the sheet's thinned top surface, at ``eq.plate_height`` above the
    undeformed top surface, which the arrow marks.
    """
    if ax is None:
        import matplotlib.pyplot as plt
        _, ax = plt.subplots(figsize=(6.4, 2.6))
    m = eq.membrane
    r0, h = m.radius * 1e3, m.thickness * 1e3
    pr = eq.profile(n)
    rho, eta = pr.rho.to_numpy() * 1e3, pr.eta.to_numpy() * 1e3
    half = h / (pr.l1.to_numpy() * pr.l2.to_numpy()) / 2.0
    nx, nz = np.sin(pr.theta.to_numpy()), np.cos(pr.theta.to_numpy())  # the section's normal
    for side in (1.0, -1.0):
        top_x, top_z = side * (rho + nx * half), eta + nz * half
        bot_x, bot_z = side * (rho - nx * half), eta - nz * half
        ax.fill(np.concatenate((top_x, bot_x[::-1])), np.concatenate((top_z, bot_z[::-1])),
                color=SHEET, lw=0, label="sheet" if side > 0 else None)
        ax.add_patch(_rectangle(ax, side * r0 if side > 0 else -1.25 * r0, -h / 2,
                                0.25 * r0, h, STEEL, "clamp" if side > 0 else None))
    top = h / 2.0  # the undeformed top surface, above the clamp plane's mid-surface
    if eq.in_contact:
        z_plate = top + eq.plate_height * 1e3
        span = max(eq.contact_radius_deformed * 1e3 * 1.25, 0.5 * r0)
        ax.add_patch(_rectangle(ax, -span, z_plate, 2 * span, 0.08 * r0, PLATE, "plate"))
        ax.annotate("", xy=(0.9 * r0, z_plate), xytext=(0.9 * r0, top),
                    arrowprops=dict(arrowstyle="<->", lw=0.8))
        ax.text(0.93 * r0, (top + z_plate) / 2, f"plate {eq.plate_height * 1e3:.3g} mm",
                va="center", fontsize=8)
    ax.axhline(top, color="0.6", lw=0.6, ls=":")
    ax.set_aspect("equal")
    ax.set_xlim(-1.3 * r0, 1.55 * r0)
    ax.set_xlabel("radius (mm)")
    ax.set_ylabel("height (mm)")
    ax.set_title(f"p = {eq.pressure * 1e-3:.4g} kPa, F = {eq.force:.4g} N, "
                 f"h0 = {eq.height * 1e3:.4g} mm", fontsize=9)
    ax.legend(loc="upper left", fontsize=8, frameon=False)
    ax.figure.tight_layout()
    return ax


def _rectangle(ax, x, z, width, height, color, label):
    from matplotlib.patches import Rectangle
    return Rectangle((x, z), width, height, color=color, lw=0, label=label)
