"""The paper's figures from the model, and docs/validation.md.

The paper's figures from the model, and docs/validation.md beside the paper's numbers (`python
cli.py figures`).
"""
import os

import numpy as np

from membrane import PAPER_GRAVITY, Membrane
from membrane.io import atomic_write

from ..plots.figure import save_figure
from membrane.applications.stack import Stack

PAPER_P_MIN_KPA = {(10, 100): 2.98, (15, 100): 1.41, (10, 200): 5.34, (15, 200): 2.56}
PAPER_STACK_TOP_P_MIN_KPA = 3.23
PAPER_STACK_HEIGHT_MM = 51.23
STACK_MASSES_G = (200, 220, 240)


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def fig3c(out, n: int = 61):
    """h0 against p, 0 to 15 kPa, r0 = 10 and 15 mm, 100 g and 200 g."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    pressures = np.linspace(0, 15e3, n)
    rows = {}
    for r0_mm, style in ((10, "--"), (15, "-")):
        m = Membrane(radius=r0_mm * 1e-3)
        for mass_g in (100, 200):
            F = mass_g * 1e-3 * PAPER_GRAVITY
            h = [m.solve(p, F).height * 1e3 for p in pressures]
            rows[(r0_mm, mass_g)] = (m.p_min(F), h)
            line, = ax.plot(pressures / 1e3, h, style, label=f"r0 = {r0_mm} mm, {mass_g} g")
            ax.axvline(m.p_min(F) / 1e3, color=line.get_color(), lw=0.6, ls=":")
    ax.set(xlabel="pressure p0 (kPa)", ylabel="height h0 (mm)",
           title="Height against pressure (cf. Fig. 3c); dotted: p_min")
    ax.legend(fontsize=8)
    save_figure(fig, os.path.join(out, "fig3c_height_pressure.png"))
    return rows


def fig3b(out) -> None:
    """Profiles of the 15 mm membrane under 100 g at 2, 4, 6, 8, 10 kPa."""
    plt = _plt()
    m = Membrane()
    F = 0.1 * PAPER_GRAVITY
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for p_kpa in (2, 4, 6, 8, 10):
        eq = m.solve(p_kpa * 1e3, F)
        pr = eq.profile(201)
        line, = ax.plot(pr.rho * 1e3, pr.eta * 1e3, label=f"{p_kpa} kPa")
        ax.plot(-pr.rho * 1e3, pr.eta * 1e3, color=line.get_color())
        if eq.lifted:
            ax.plot([eq.contact_radius_deformed * 1e3], [eq.height * 1e3], "o", color="red", ms=4)
    ax.set(xlabel="rho (mm)", ylabel="eta (mm)", aspect="equal",
           title="Profiles, 15 mm membrane under 100 g (cf. Fig. 3b); red: contact edge")
    ax.legend(fontsize=8)
    save_figure(fig, os.path.join(out, "fig3b_profiles.png"))


def fig6b(out, n_p: int = 61, n_f: int = 41) -> None:
    """Return the (p0, F) -> h0 surface, F 0 to 4 N, p 0 to 15 kPa."""
    from membrane.tables import generate
    plt = _plt()
    frame = generate(Membrane(), kind="forward", p_max=15e3, p_count=n_p, f_max=4.0,
                     f_count=n_f, progress=False)[0]
    P = frame.pressure_pa.to_numpy().reshape(n_f, n_p) / 1e3
    F = frame.force_n.to_numpy().reshape(n_f, n_p)
    H = frame.height_m.to_numpy().reshape(n_f, n_p) * 1e3
    fig = plt.figure(figsize=(6.5, 5))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(P, F, H, cmap="viridis", linewidth=0)
    ax.set(xlabel="p0 (kPa)", ylabel="F (N)", zlabel="h0 (mm)",
           title="Height over pressure and force (cf. Fig. 6b)")
    save_figure(fig, os.path.join(out, "fig6b_surface.png"))


def fig6c(out, n: int = 61):
    """Total height of the three-actuator stack against pressure."""
    plt = _plt()
    stack = Stack.from_masses([g * 1e-3 for g in STACK_MASSES_G], gravity=PAPER_GRAVITY)
    pressures = np.linspace(0, 15e3, n)
    states = [stack.solve(p) for p in pressures]
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.plot(pressures / 1e3, [s.total_height * 1e3 for s in states], "k-", label="total")
    for k, g in enumerate(STACK_MASSES_G):
        ax.plot(pressures / 1e3, [s.heights[k] * 1e3 for s in states], "--", lw=0.8,
                label=f"stage {k + 1} ({g} g)")
    ax.axvline(stack.p_min() / 1e3, color="gray", lw=0.6, ls=":")
    ax.set(xlabel="pressure p0 (kPa)", ylabel="height (mm)",
           title="Stack of three actuators (cf. Fig. 6c)")
    ax.legend(fontsize=8)
    save_figure(fig, os.path.join(out, "fig6c_stack.png"))
    return stack, stack.solve(15e3)


MISPRINTS = [
    ("(9), omega'", "the sign of the T2/T1 term; and the omega = rho' form has the flat "
     "contact state as a fixed point, so a solution never leaves the plate",
     "the angle form: rho' = l1 cos(theta), eta' = -l1 sin(theta), theta' = "
     "l1 (p - T2 sin(theta)/rho) / T1, (rho T1)' = T2 rho'"),
    ("(10)", "integral limits r0 to r0", "h0 = integral over [xG, r0] of l1 sin(theta) dx"),
    ("(11)", "a factor 2 pi", "V = integral of pi rho^2 d(eta)"),
    ("(13)", "lambda2 = rho / r", "lambda2 = rho / x"),
    ("(16)", "omega = lambda1' at xG", "l1, l2 continuous and theta = 0 at xG"),
    ("(15), (18)", "contact area pi xG^2 with the reference radius",
     "F = p pi rhoG^2 with the deformed radius rhoG = l0 xG"),
]


VALIDITY_CSV = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                            "docs", "validity_map.csv")


def _percent(x):
    x = 100.0 * x
    return f"{x:+.0f} %" if abs(x) >= 10 else f"{x:+.2f} %"


def validity_markdown(figures_rel):
    """Return the solid FE map's section of docs/validation.md.

    Return the solid FE map's section, from docs/validity_map.csv (made by python -m
    membrane_actuator.studies.validity_map, which needs felupe; read here without it).
    """
    import pandas as pd
    from membrane.validity import RELIABLE_ERROR, RING_SCALE
    lines = ["", "## Where membrane theory fails: the solid FE map", ""]
    if not os.path.exists(VALIDITY_CSV):
        return lines + ["(docs/validity_map.csv is missing: run `python -m "
                        "membrane_actuator.studies.validity_map`.)"]
    d = pd.read_csv(VALIDITY_CSV)
    from membrane_actuator.studies.validity_map import measured_ring_scale
    lines += [
        "Membrane theory against an axisymmetric solid FE model of the same sheet "
        "(`python cli.py crosscheck`; felupe, nearly incompressible Mooney-Rivlin, quad9 "
        "u-p-J elements, 4 through the thickness on sheets of 1.5 mm and more, 2 on "
        "thinner ones; a frictionless rigid plate). The load and the pressure scale with "
        "the thickness, F = m g (h / 2 mm), p = p_min (1 + s), so every row of one column "
        "is the same non-dimensional membrane state and only h/r0 differs. Cells: "
        "(membrane - FE) / FE of the mid-surface height h0, and of the plate height in "
        "brackets; r0 = 15 mm, the paper's Ecoflex. Regenerated by "
        "`python -m membrane_actuator.studies.validity_map` (about 5 minutes).", ""]
    for m_g, group in d.groupby("mass_g_at_2mm"):
        above = sorted(group.above_p_min.unique())
        p_min = Membrane().p_min(m_g * 1e-3 * PAPER_GRAVITY)
        lines += [f"**{m_g:g} g at h = 2 mm** (p_min {p_min / 1e3:.3g} kPa there; s = "
                  "p / p_min - 1)", "",
                  "| h/r0 | " + " | ".join(f"s = {s:g}" for s in above) + " |",
                  "|---|" + "---|" * len(above)]
        for h, rows in group.groupby("h_over_r0"):
            cells = []
            for s in above:
                r = rows[rows.above_p_min == s].iloc[0]
                if not r.fe_ok:
                    cells.append("FE failed")
                else:
                    cells.append(f"{_percent(r.rel_diff_mid)} ({_percent(r.rel_diff_plate)})")
            lines.append(f"| {h:.3g} | " + " | ".join(cells) + " |")
        lines.append("")
    bad = d.rel_diff_mid.abs() > RELIABLE_ERROR
    warned = d.ring_over_sqrt_hr0 < RING_SCALE
    top = d[(d.mass_g_at_2mm == d.mass_g_at_2mm.max()) & (d.above_p_min == d.above_p_min.max())]
    corner = top.loc[top.h_over_r0.idxmax()]
    paper = Membrane().solve(8e3, 0.1 * PAPER_GRAVITY)
    paper_ring = paper.membrane.radius - paper.contact_radius_deformed
    lines += [
        f"Near p_min membrane theory is wrong by up to a factor "
        f"{1 + d.rel_diff_mid.max():.3g}: the free ring between the contact edge and the "
        "clamp is narrow there and the sheet's bending carries load the theory ignores. "
        "In sheet thicknesses the ring at which the two first agree to "
        f"{100 * RELIABLE_ERROR:g} % varies from about 9 h (h/r0 = 0.02) to 2.3 h "
        "(h/r0 = 0.2); in sqrt(h r0), the width of a shell's bending edge layer, it does "
        f"not: every case off by more than {100 * RELIABLE_ERROR:g} % has a ring below "
        f"{measured_ring_scale(d):.3g} sqrt(h r0). So every Equilibrium whose free ring is "
        f"narrower than {RING_SCALE:g} sqrt(h r0) carries a warning "
        "(`Equilibrium.warnings`, `solve --json` `warnings`), and a table's metadata "
        "records the share of its nodes there (`thick_sheet`). On this map the warning "
        f"covers all {int(bad.sum())} unreliable cases and fires on "
        f"{int((warned & ~bad).sum())} of the {int((~bad).sum())} reliable ones. The "
        "paper's sheet (h/r0 = 0.133) warns below a ring of "
        f"{RING_SCALE * (0.002 * 0.015) ** 0.5 * 1e3:.2g} mm; at 8 kPa, 100 g its ring is "
        f"{paper_ring * 1e3:.2g} mm wide.", "",
        "Where the ring is wide the mid-surfaces agree to about 1 % (the FE's own mesh "
        f"change on halving is {100 * d.mesh_change_mid[~bad].median():.2g} % at the median), "
        "and the plate heights as closely: the thinning offset is what separates a "
        "plate from its mid-surface. One trend stays under the line: at the largest "
        "stretches (200 g, s = 5, heights of 1.7 r0) the membrane's height exceeds the "
        "solid's by a share that grows with h/r0, to "
        f"{100 * d[(d.mass_g_at_2mm == 200) & (d.above_p_min == d.above_p_min.max())].rel_diff_mid.max():.2g} "
        "% at h/r0 = 0.2. The solid model resolves it (its mesh change at h/r0 = 0.2 is "
        f"{100 * corner.mesh_change_mid:.2g} %); it is not traced further, and it does not "
        "warn.", ""]
    for title, rel in figures_rel:
        if rel.endswith("validity_map.png"):
            lines.append(f"![{title}]({rel})")
    return lines


def closed_loop_markdown(replay_summary):
    """Open and closed loop on the same effects, side by side."""
    open_, closed = replay_summary.get("exp2_paper"), replay_summary.get("exp2_closed_loop")
    if open_ is None or closed is None:
        return []
    lines = ["### Open and closed loop on the same effects", "",
             "`scenes/exp2_closed_loop.toml` is `exp2_paper.toml` (the same effects and seed) "
             "with `[control] mode = \"closed-loop\"`: the table's feed-forward plus a PI "
             "correction on the measured force, gains derived at the operating point "
             "(docs/control.md, Closed loop). Errors of the force the membrane exerts and of "
             "the force the sensor measures, over all trials:", "",
             "| target | loop | exerted mean | exerted max | exerted hysteresis | measured mean "
             "| measured max | measured hysteresis |", "|---|---|---|---|---|---|---|---|"]
    for a, b in zip(open_["targets"], closed["targets"]):
        for label, t in (("open", a), ("closed", b)):
            lines.append(f"| {t['force_n']:g} N | {label} | {t['exerted_mean_rel_error'] * 100:.2f} % | "
                         f"{t['exerted_max_rel_error'] * 100:.2f} % | "
                         f"{t['exerted_hysteresis'] * 100:.2f} % | {t['mean_rel_error'] * 100:.2f} % | "
                         f"{t['max_rel_error'] * 100:.2f} % | {t['hysteresis'] * 100:.2f} % |")
    ratios = [(b["exerted_max_rel_error"] / a["exerted_max_rel_error"],
               b["exerted_hysteresis"] / a["exerted_hysteresis"])
              for a, b in zip(open_["targets"], closed["targets"])]
    lines += ["", "Closed over open: exerted max error " + ", ".join(
        f"{r[0]:.2f} at {t['force_n']:g} N" for r, t in zip(ratios, open_["targets"]))
        + "; exerted hysteresis " + ", ".join(
        f"{r[1]:.2f} at {t['force_n']:g} N" for r, t in zip(ratios, open_["targets"]))
        + " (the target: at most 0.33 for both). What limits the closed loop is in "
        "docs/control.md (Closed loop): the pressure noise the scene adds after the "
        "regulator, which no feedback at 20 Hz through a 0.3 s lag can follow.", ""]
    return lines


def validation_markdown(p_rows, stack, stack_state, replay_summary, figures_rel):
    """Give docs/validation.md from the study's rows.

    ``p_rows``, ``stack``, ``stack_state``, ``replay_summary`` and ``figures_rel`` (the figures' folder).
    """
    lines = ["# Validation against the source paper", "",
             "Generated by `python cli.py figures` (do not edit by hand). The model is the "
             "corrected formulation of docs/physics.md; the paper's figures are compared as "
             "PNGs in `docs/figures/`.", "",
             "## p_min, the pressure at which the load is lifted", "",
             "p_min = F / (pi r0^2), F = m g, g = 9.81 m/s^2.", "",
             "| case | model p_min | paper quotes | paper vs model |", "|---|---|---|---|"]
    for (r0, g), (p_min, _) in sorted(p_rows.items()):
        q = PAPER_P_MIN_KPA[(r0, g)]
        lines.append(f"| r0 = {r0} mm, {g} g | {p_min / 1e3:.2f} kPa | {q:.2f} kPa | "
                     f"{(q / (p_min / 1e3) - 1) * 100:+.1f} % |")
    top = stack.p_min() / 1e3
    lines += [f"| stack, top actuator (200 g) | {top:.2f} kPa | "
              f"{PAPER_STACK_TOP_P_MIN_KPA:.2f} kPa | "
              f"{(PAPER_STACK_TOP_P_MIN_KPA / top - 1) * 100:+.1f} % |", "",
              "The quoted values do not follow from the paper's own formula; this package "
              "uses the formula.", "",
              "## Experiment 3: the stack at 15 kPa", "",
              "| | model | paper |", "|---|---|---|"]
    for k, (g, h) in enumerate(zip(STACK_MASSES_G, stack_state.heights), 1):
        lines.append(f"| stage {k} ({g} g) | {h * 1e3:.2f} mm | |")
    total = stack_state.total_height * 1e3
    plate = stack_state.total_plate_height * 1e3
    lines += [f"| total height | {total:.2f} mm | {PAPER_STACK_HEIGHT_MM:.2f} mm "
              f"({(PAPER_STACK_HEIGHT_MM / total - 1) * 100:+.1f} % against the model) |",
              f"| total plate height | {plate:.2f} mm | {PAPER_STACK_HEIGHT_MM:.2f} mm "
              f"({(PAPER_STACK_HEIGHT_MM / plate - 1) * 100:+.1f} % against the model) |", "",
              "The heights above are the sheets' mid-surfaces (what membrane theory solves); "
              "the plate heights put each plate on its sheet's top surface, thinned under "
              "the plate (docs/physics.md, The plate height), which is what the experiment's "
              "stack of plates measured. The paper reports the experiment deviating from its "
              "model above 10 kPa (friction on the rods, adhesion to the case); the "
              "quasi-static model here has neither.", "",
              "## Experiment 2: open-loop force control", "",
              "Paper: force within +-15 % of the target; largest errors 14.3 % (1 N) and "
              "12.2 % (2 N); hysteresis 12.84 % (1 N) and 22.47 % (2 N).", "",
              "| scene | target | mean error | max error | hysteresis |", "|---|---|---|---|---|"]
    for name, summary in replay_summary.items():
        for t in summary["targets"]:
            lines.append(f"| {name} | {t['force_n']:g} N | {t['mean_rel_error'] * 100:.3g} % | "
                         f"{t['max_rel_error'] * 100:.3g} % | {t['hysteresis'] * 100:.3g} % |")
    lines += ["", "The ideal scene's error is the interpolant's alone; the paper-like "
              "scene's effects are assumptions chosen to give a spread like the paper's "
              "(docs/replay.md).", ""]
    lines += closed_loop_markdown(replay_summary)
    lines += ["",
              "## Misprints in the paper's equations", "",
              "| equation | misprint | used here |", "|---|---|---|"]
    for eq, bad, good in MISPRINTS:
        lines.append(f"| {eq} | {bad} | {good} |")
    lines += validity_markdown(figures_rel)
    lines += ["", "## Figures", ""]
    for title, rel in figures_rel:
        lines.append(f"- {title}: `{rel}`")
    return "\n".join(lines) + "\n"


FIGURES = ("fig3c_height_pressure.png", "fig3b_profiles.png", "fig6b_surface.png",
           "fig6c_stack.png")


def make_figures(out_dir, docs_path, replay_summaries, quick: bool = False):
    """Make the figures into ``out_dir`` and write ``docs_path``.

    ``replay_summaries``: the replays' summaries; ``quick``: fewer points.
    """
    os.makedirs(out_dir, exist_ok=True)
    n = 16 if quick else 61
    p_rows = fig3c(out_dir, n=n)
    fig3b(out_dir)
    fig6b(out_dir, n_p=16 if quick else 61, n_f=9 if quick else 41)
    stack, state = fig6c(out_dir, n=n)
    rel = os.path.relpath(out_dir, os.path.dirname(os.path.abspath(docs_path)))
    figures = [("Fig. 3c, height against pressure", f"{rel}/fig3c_height_pressure.png"),
               ("Fig. 3b, profiles", f"{rel}/fig3b_profiles.png"),
               ("Fig. 6b, height over pressure and force", f"{rel}/fig6b_surface.png"),
               ("Fig. 6c, the stack", f"{rel}/fig6c_stack.png"),
               ("The solid FE validity map (python -m membrane_actuator.studies.validity_map)",
                f"{rel}/validity_map.png")]
    text = validation_markdown(p_rows, stack, state, replay_summaries, figures)

    def write(tmp) -> None:
        with open(tmp, "w") as fh:
            fh.write(text)
    atomic_write(docs_path, write)
    return text
