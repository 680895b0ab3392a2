"""A scene turned into the objects that run it, in one place.

The membrane, the table and its controller (checked to cover the scene), the regulator's profile
and the effects that act on it, the setpoint chain, the random effects by the stage of the loop
they act at, the plant, and one control law per target with its gains. A replay (``run.py``), a
scene streamed over the wire (``scene_on_rig.py``), the rig simulator (``rig.py``), campaigns and
the command line all build what they need here; the default gains and the effects' wiring exist
once.
"""
from __future__ import annotations

import dataclasses
import os

from membrane import load_table

from ..control.datasheet import K8P
from ..control.interpolant import ForceController
from ..control.law import ClosedLoop, OpenLoop, default_gains
from ..control.setpoints import DeviceRange, SafetyCeiling, SetpointChain
from ..errors import SceneError
from ..plant.effects import EFFECTS, effect_rng, regulator_figures
from ..plant.friction import FrictionlessPlant, PlateHeightPlant

CEILING_PA = 20e3  # the replay's safety ceiling, as streaming's default


def scene_table(scene, membrane, table=None):
    """Return the controller's table.

    ``table`` (a path) if given, else the scene's ``[membrane] table``; loaded for the scene's
    membrane (rescaled or refused).

    Parameters
    ----------
    scene : Scene
        The scene.
    membrane : Membrane
        The sheet the table is for.
    table : str or os.PathLike, optional
        A table's path, in place of the scene's.

    Returns
    -------
    membrane.Table
    """
    path = table or scene.membrane.table
    if path is None:
        raise SceneError("membrane.table: the scene names no table and the replay was given "
                         "none (the command line gives the shipped default table)")
    if not os.path.exists(path):
        raise FileNotFoundError(f"membrane.table: {path!r} does not exist")
    return load_table(path, membrane=membrane)


def scene_controller(scene, membrane, table=None):
    """Return the table's ForceController for the scene's heights.

    Return the table's ForceController for the scene's heights (what a height means:
    ``[control] height``), checked to reach every target.
    """
    fc = ForceController(scene_table(scene, membrane, table), height=scene.control.height)
    check_targets(scene, fc)
    return fc


def check_targets(scene, fc):
    """Targets inside the table's forces, or one line saying what table to make."""
    lo, hi = fc.f_range
    for k, force in enumerate(scene.targets):
        if not lo <= force <= hi:
            name = scene.membrane.table or "the default table"
            raise SceneError(
                f"targets.force_n[{k}] = {force!r} N: outside {name}'s forces [{lo:g}, "
                f"{hi:g}] N; make a table that reaches it (membrane-actuator table --f-max-n "
                f"{force:g} --out to-{force:g}n.parquet, with the scene's membrane options) and "
                "name it in [membrane] table")


def check_trajectory(scene, fc, h_pts):
    """Check the plate's path lies inside the heights the table answers for.

    Return the plate's path inside the heights the table answers for (as stream refuses heights
    outside it); sensor noise past an edge is clamped there.
    """
    lo, hi = fc.query_range
    low, high = float(min(h_pts)), float(max(h_pts))
    slack = 1e-9 * max(hi, 1e-3)
    if low < lo - slack or high > hi + slack:
        name = scene.membrane.table or "the default table"
        raise SceneError(
            f"trajectory: the plate moves over {low * 1e3:g}-{high * 1e3:g} mm, outside "
            f"{name}'s {lo * 1e3:g}-{hi * 1e3:g} mm (the controller would be clamped to the "
            "edge): keep h_start_mm, h_turn_mm and points inside it, or make a table that "
            "reaches them (membrane-actuator table --h-max-mm ...)")


def regulator_of(scene, base=K8P):
    """Return the regulator's profile with the scene's regulator effects, and their names.

    Return (the regulator's profile with the scene's regulator effects' values, the names of
    those effects).
    """
    profile = base
    effects = []
    for name, params in scene.effects.items():
        cls = EFFECTS[name]
        if cls.stage == "regulator":
            field, param = cls.profile_field
            profile = dataclasses.replace(profile, **{field: params[param]})
            effects.append(name)
    return profile, tuple(effects)


def replay_chain(scene, profile):
    """Return the setpoint chain of a replay.

    The ceiling, the device's range, and the scene's command-stage effects (dead band,
    resolution).
    """
    stages = [SafetyCeiling(CEILING_PA), DeviceRange(0.0, profile.full_scale_pa)]
    for name, params in scene.effects.items():
        if EFFECTS[name].stage == "command":
            stages.append(EFFECTS[name].chain_stage(params, CEILING_PA))
    return SetpointChain(stages)


@dataclasses.dataclass
class StageEffects:
    """The scene's random effects, each where it acts.

    A draw at the height sensor, the force sensor, the supply, the link (None where off).
    """

    height_sensor: object = None
    force_sensor: object = None
    supply: object = None
    link: object = None


def build_effects(scene):
    """{name: instance} of the scene's random effects only.

    Each with its own generator (seeded from the scene's seed and its name): an effect that
    draws nothing makes no generator.
    """
    return {name: EFFECTS[name](params, effect_rng(scene.run.seed, name))
            for name, params in scene.effects.items() if "__init__" in EFFECTS[name].__dict__}


def stage_effects(scene):
    """Return the scene's random effects by the stage they act at."""
    out = StageEffects()
    for name, effect in build_effects(scene).items():
        setattr(out, EFFECTS[name].stage, effect)
    return out


def scene_plant(scene, membrane):
    """Return a fresh plant as the scene's effects call for it.

    The membrane as it is, or with friction at the plate (plate_friction); driven by the
    plate's height with ``[control] height = "plate"``.
    """
    if scene.control.height == "plate":  # (the scene refuses it with plate_friction)
        return PlateHeightPlant(membrane)
    for name, params in scene.effects.items():
        if EFFECTS[name].stage == "plant":
            return EFFECTS[name].plant(params, membrane)
    return FrictionlessPlant(membrane)


def feed_forward(scene, membrane, fc, log=print):
    """Return the law's feed-forward.

    The table, or with ``[control] friction_feedforward`` the friction-aware one.
    """
    if not scene.control.friction_feedforward:
        return fc
    from ..control.friction_feedforward import FrictionFeedForward
    return FrictionFeedForward(membrane, scene.effect("plate_friction")["mu"], fc, log)


def operating_height(fc, h_pts):
    """m, where the default gains are derived: the trajectory's middle height, inside the table."""
    lo, hi = fc.query_range
    return min(max(0.5 * (float(min(h_pts)) + float(max(h_pts))), lo), hi)


def closed_loop_gains(fc, height_m: float, force_n: float, lag_s: float, period_s: float,
                      kp: float | None = None, ki: float | None = None):
    """(kp Pa/N, ki Pa/(N s)).

    Those given, the others derived at the operating point from the table's slope, the
    regulator's lag and one tick of measurement delay (law.default_gains).
    """
    if kp is None or ki is None:
        kp_d, ki_d = default_gains(fc, height_m, force_n, lag_s, period_s)
        kp = kp_d if kp is None else kp
        ki = ki_d if ki is None else ki
    return kp, ki


def scene_law(scene, feed, fc, chain, force_n: float, profile, h_pts, period: float):
    """Return the scene's control law for one target.

    Open loop, or closed loop with the scene's gains or ones derived at the operating point
    (the trajectory's middle height, the target force).
    """
    c = scene.control
    if c.mode == "open-loop":
        return OpenLoop(feed, chain, force_n)
    kp, ki = closed_loop_gains(fc, operating_height(fc, h_pts), force_n,
                               profile.response_time_s, period, c.kp_pa_per_n, c.ki_pa_per_n_s)
    return ClosedLoop(feed, chain, force_n, kp, ki, c.force_filter_hz)


def scene_pneumatics(scene, volume, fc, force_n: float, h_pts, profile, reg_effects):
    """Return the pneumatic plant of the scene and the profile for the default gains.

    Return (a fresh Pneumatics plant of effects.pneumatics into ``volume``, the membrane's over
    the trajectory's heights, and the profile whose response time is the plant's linear time
    constant at the operating point, for the default gains).
    """
    from ..plant.pneumatics import PneumaticParameters, Pneumatics
    plant = Pneumatics(PneumaticParameters(**scene.effect("pneumatics")), volume)
    plant.dead_band_pa = regulator_figures(profile, reg_effects)["dead_band_pa"]
    h_op = operating_height(fc, h_pts)
    tau = plant.time_constant(fc.pressure(h_op, force_n), h_op)
    return plant, dataclasses.replace(profile, response_time_s=tau)
