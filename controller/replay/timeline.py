"""A scene's run in time, on one clock.

For each target in turn, ``settle_s`` at the trajectory's start (the regulator settles, nothing is
scored), then its trials one after another. A replay runs each target on this clock; the rig
simulator moves its stage by it and a stream with sensors scores its ticks by it, so that the rig
and the stream agree on what happens when.
"""
import math

import numpy as np


def trajectory(scene):
    """Return (times within one trial s, heights m) of a scene's trajectory."""
    traj = scene.trajectory
    if traj.points is not None:
        t = np.array([p[0] for p in traj.points])
        h = np.array([p[1] for p in traj.points]) * 1e-3
    else:
        half = traj.trial_s / 2
        t = np.array([0.0, half, 2 * half])
        a, b = traj.h_start_mm * 1e-3, traj.h_turn_mm * 1e-3
        h = np.array([a, b, a])
    return t, h


def stage_of(t_pts, h_pts, t: float):
    """Give the stage of a trial at time ``t``: unloading, loading or hold.

    "unloading" (the plate rising), "loading" (falling) or "hold" at time ``t`` within a trial.
    """
    return stages_of(t_pts, h_pts, np.array([t], dtype=float))[0]


def stages_of(t_pts, h_pts, t):
    """Give :func:`stage_of` at each of the times ``t`` (an array), as a list."""
    k = np.clip(np.searchsorted(t_pts, t, side="right") - 1, 0, len(t_pts) - 2)
    dh = np.diff(h_pts)[k]
    return np.where(dh > 0, "unloading", np.where(dh < 0, "loading", "hold")).tolist()


class SceneTimeline:
    """The ticks of a scene's whole run at its rate, every target's.

    Parameters
    ----------
    scene : Scene
        From :func:`load_scene`.

    Attributes
    ----------
    period : float
        s, one tick.
    targets : tuple of float
        N, the targets in their order.
    ticks : int
        Ticks of the whole run.
    """

    def __init__(self, scene) -> None:
        self.t_pts, self.h_pts = trajectory(scene)
        self.period = scene.run.period_s
        self.trials = scene.run.trials
        self.targets = tuple(float(f) for f in scene.targets)
        self.n_settle = int(round(scene.run.settle_s / self.period))
        # a trial's ticks: its last falls on the trajectory's end or just before
        self.n_trial = int(math.floor(self.t_pts[-1] / self.period + 1e-9)) + 1
        self.per_target = self.n_settle + self.trials * self.n_trial
        self.ticks = len(self.targets) * self.per_target

    @property
    def duration_s(self):
        """s, the whole run."""
        return self.ticks * self.period

    def tick(self, k: int):
        """(target index, trial, time within the trial s) of tick ``k``.

        Trial 0 while the target settles.
        """
        target, j = divmod(k, self.per_target)
        if j < self.n_settle:
            return target, 0, j * self.period
        trial, i = divmod(j - self.n_settle, self.n_trial)
        return target, trial + 1, i * self.period

    def height(self, t: float):
        """m, the stage's plate height ``t`` s into the run.

        The start while a target settles, the trajectory in its trials, its end after the
        last.
        """
        k = int(math.floor(t / self.period + 1e-9))
        if t < 0.0:
            return float(self.h_pts[0])
        if k >= self.ticks:
            return float(self.h_pts[-1])
        target, trial, tl = self.tick(k)
        if trial == 0:
            return float(self.h_pts[0])
        local = tl + (t - k * self.period)
        return float(np.interp(local, self.t_pts, self.h_pts))

    def stage(self, k: int):
        """Return the stage of tick ``k`` ("settle" while a target settles)."""
        _, trial, tl = self.tick(k)
        return "settle" if trial == 0 else stage_of(self.t_pts, self.h_pts, tl)
