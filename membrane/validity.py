"""Where membrane theory is unreliable on a thick sheet, said at the point of use.

Membrane theory carries the load by in-plane tension alone. Near p_min the
free ring between the contact edge and the clamp is narrow, and there the
sheet's bending stiffness carries much of the load: the solid FE map
(``python -m membrane_actuator.studies.validity_map``, docs/validity_map.csv, the validity map
in docs/validation.md) finds the membrane's height wrong by up to a factor
of 25. How narrow is too narrow does not scale with the thickness alone: in
thicknesses, the ring that first agrees to 5 % is about 9.5 h on a sheet
of h/r0 = 0.02 and 2.3 h at h/r0 = 0.2. It does scale as sqrt(h r0), the
width of a shell's bending edge layer (sqrt(h R), with the curvature
radius R of order r0): every mapped case off by more than RELIABLE_ERROR
has a ring below 1.31 sqrt(h r0), at every h/r0 mapped. RING_SCALE is that
measured 1.31 rounded up; tests/test_validity.py re-checks it against the
map's CSV.
"""
import math

# a state is called reliable when membrane and solid FE mid-surface heights
# agree to this (a few times the FE's own mesh change, 0.1 to 1 %)
RELIABLE_ERROR = 0.05
# measured: the widest ring, in sqrt(h r0), of a mapped case off by more
# than RELIABLE_ERROR is 1.31 (h/r0 = 0.05, p = 2 p_min, 5.1 %); the map's
# pressures are 0.1 to 5 p_min above p_min, so the boundary is known to
# about one step of that grid
RING_SCALE = 1.35


def ring_limit(radius: float, thickness: float):
    """Return the narrowest reliable free ring (m) on this sheet: RING_SCALE sqrt(h r0)."""
    return RING_SCALE * math.sqrt(thickness * radius)


def ring_width_in_thicknesses(eq):
    """Return the free ring between the contact edge and the clamp, (r0 - rhoG) / h.

    For a lifted state in contact; inf where the whole sheet is free.
    """
    m = eq.membrane
    if not eq.in_contact:
        return math.inf
    return (m.radius - eq.contact_radius_deformed) / m.thickness


def warnings_for(eq):
    """Return the reasons, if any, not to trust this state's height on this sheet."""
    if not eq.lifted:
        return ()  # flat on its stop: no membrane theory involved
    m = eq.membrane
    ring = ring_width_in_thicknesses(eq)
    limit = ring_limit(m.radius, m.thickness) / m.thickness
    if ring < limit:
        return (f"thick sheet: the free ring between the contact edge and the clamp is "
                f"{ring:.2g} sheet thicknesses wide, narrower than {limit:.2g} "
                f"({RING_SCALE:g} sqrt(h r0)): bending, which membrane theory ignores, "
                f"carries load there, and on the solid FE map rings this narrow can be off "
                f"by more than {100 * RELIABLE_ERROR:g} % (check this state against a solid "
                "model: membrane-actuator crosscheck with the same options)",)
    return ()


def table_summary(frame, radius: float, thickness: float, nondim):
    """Return the share of a table's solved nodes in the unreliable region.

    For its metadata (the same test as warnings_for, on the columns).
    """
    names = frame.columns
    scale = 1.0 if nondim else radius
    ok = (frame["status"].astype(str) == "ok").to_numpy()
    lifted = ok & (frame[names[0]].to_numpy() > 0.0) & (frame[names[1]].to_numpy() > 0.0)
    rho_g = frame[names[5]].to_numpy() / scale  # contact_radius_deformed, / r0
    ring = (1.0 - rho_g) * radius
    unreliable = lifted & (ring < ring_limit(radius, thickness))
    solved = int(ok.sum())
    return {"criterion": f"free ring r0 - rhoG < {RING_SCALE:g} sqrt(h r0) "
                         f"= {ring_limit(radius, thickness) * 1e3:.4g} mm",
            "ring_scale": RING_SCALE,
            "source": "membrane.validity: the solid FE map (docs/validation.md)",
            "unreliable_nodes": int(unreliable.sum()), "solved_nodes": solved,
            "fraction_unreliable": float(unreliable.sum() / solved) if solved else 0.0}
