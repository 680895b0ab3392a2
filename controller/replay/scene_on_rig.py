"""A scene over the wire (issue 27, item 3).

What ``stream --sensors --scene`` takes from a scene, and the summary it writes.

The scene gives the targets, in turn, and the timing: the stream runs the
replay's clock (timeline.SceneTimeline), as the rig simulator's stage does,
and scores each target's trials as a replay does (the settling ticks are
logged with trial 0 and not scored; the closed loop sees no force there, as
in a replay). Each target has its own law, the replay's (scene_law: the
same feed-forward, gains and anti-windup), started fresh at its first tick.
"""
from .assembly import check_targets, check_trajectory, feed_forward, regulator_of, scene_law
from .summary import summarise
from .timeline import SceneTimeline


class SceneSchedule:
    """A scene's run as a stream's schedule.

    ``ticks``, ``targets`` and ``at(k) -> (target index, trial, stage)``.

    Parameters
    ----------
    scene : dict
        From :func:`load_scene`.
    """

    def __init__(self, scene) -> None:
        self.timeline = SceneTimeline(scene)
        self.targets, self.ticks = self.timeline.targets, self.timeline.ticks

    def at(self, k: int):
        """(target index, trial, stage) of tick ``k``; trial 0 while settling."""
        target, trial, _ = self.timeline.tick(k)
        return target, trial, self.timeline.stage(k)


class PerTarget:
    """One law per target, each asked on its own target's ticks.

    Parameters
    ----------
    laws : list of ControlLaw
        One per target, in the scene's order (they share one setpoint chain).
    timeline : SceneTimeline
        Which tick belongs to which target.
    """

    def __init__(self, laws, timeline) -> None:
        self.laws, self.timeline = laws, timeline
        self.chain = laws[0].chain

    def command(self, t: float, height_m: float, force_measured_n=float("nan")):
        """Return the command of the law whose target tick ``t`` (s) belongs to."""
        k = int(round(t / self.timeline.period))
        law = self.laws[min(k // self.timeline.per_target, len(self.laws) - 1)]
        return law.command(t, height_m, force_measured_n)

    def reset(self) -> None:
        """Start again from the first target: every law's integrator and filter, and the chain."""
        for law in self.laws:
            law.reset()

    def limited(self):
        """How many commands each stage of the (shared) chain changed."""
        return self.chain.limited()


def scene_over_wire(scene, mode=None, kp: float | None = None, ki: float | None = None):
    """Return the scene as a stream takes it.

    A copy with the control mode and gains given (None: the scene's), and the regulator profile
    its effects describe (the lag the default gains are derived from).
    """
    changes = {key: value for key, value in (("mode", mode), ("kp_pa_per_n", kp),
                                             ("ki_pa_per_n_s", ki)) if value is not None}
    scene = scene.replace(control=changes) if changes else scene
    profile, _ = regulator_of(scene)
    return scene, profile


def check_scene_table(scene, controller) -> None:
    """Return the scene's targets and trajectory inside the table (SceneError otherwise).

    As a replay checks them.
    """
    check_targets(scene, controller)
    check_trajectory(scene, controller, SceneTimeline(scene).h_pts)


def scene_laws(scene, controller, chain, profile, log=print):
    """Return the laws of a scene over the wire, one per target, and its schedule.

    (PerTarget law, {target: law}, SceneSchedule) for a scene over the wire: the replay's law
    for each target, its feed-forward with friction where the scene asks for it.
    """
    schedule = SceneSchedule(scene)
    tl = schedule.timeline
    feed = feed_forward(scene, scene.membrane.membrane(), controller, log)
    laws = [scene_law(scene, feed, controller, chain, F, profile, tl.h_pts, tl.period)
            for F in tl.targets]
    return PerTarget(laws, tl), dict(zip(tl.targets, laws)), schedule


def wire_summary(log, scene, control):
    """Return the replay summary's figures for a stream's log (the measured force).

    Per target ``force_n``, ``max_rel_error``, ``mean_rel_error``, ``hysteresis``, ``stages``,
    from the scored ticks (trial >= 1).

    The hysteresis compares the two stages at equal displacement, as a
    replay's does: the stage's height on the scene's clock at each tick (the
    trajectory's, which the replay bins by), not the height sensor's
    reading, whose noise would thin the end bins to a few ticks and pose as
    hysteresis there.
    """
    import numpy as np
    scored = log[log.trial >= 1]
    tl = SceneTimeline(scene)
    ticks = np.rint(scored.t_s.to_numpy() / tl.period).astype(int)
    local = np.array([tl.tick(k)[2] for k in ticks])
    frame = scored.rename(columns={"force_n": "force_measured_n",
                                   "pressure_readback_pa": "pressure_pa",
                                   "height_m": "height_measured_m"})
    frame = frame.assign(height_m=np.interp(local, tl.t_pts, tl.h_pts))
    summary = summarise(frame, scene, control)
    summary["source"] = "stream --sensors (the measured force over the wire)"
    return summary
