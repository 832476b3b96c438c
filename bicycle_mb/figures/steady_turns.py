"""The figure of a family of steady turns: steer angle and steer torque (or speed, hands-free)
against lean, each branch in its own colour, stable parts solid and unstable parts dashed."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .eigenvalues import _output_path  # noqa: E402

__all__ = ["plot_turn_family"]


def _runs(points):
    """Split a branch's points ``(s, lean, steer, other, verdict)``, in order along it, into runs of
    one verdict (True stable, False unstable).  A located stability change (verdict None) ends one
    run and starts the next; a verdict that changes between neighbouring points without one (its
    location failed) splits the run at the later point."""
    runs, current, verdict = [], [], None
    for p in points:
        current.append(p)
        if p[4] is None or (verdict is not None and p[4] != verdict):
            runs.append((verdict, current))
            current, verdict = [p], p[4]
        elif verdict is None:
            verdict = p[4]
    runs.append((verdict, current))
    return [(v, r) for v, r in runs if len(r) > 1]


def plot_turn_family(family, path, *, mode: str, title: str | None = None) -> Path:
    """Write the figure of a :class:`bicycle_mb.motion.turn_family.TurnFamily`.

    Parameters
    ----------
    family : TurnFamily
    path : str or Path
        Image file; the format from the extension.
    mode : {"constant-speed", "constant-energy"}
        The linearization whose verdict draws a part solid (stable) or dashed (unstable).
    title : str, optional
    """
    path = _output_path(path)
    hands_free = family.speed is None
    fig, (ax_steer, ax_other) = plt.subplots(2, 1, figsize=(6.4, 6.4), sharex=True, constrained_layout=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    by_branch: dict[int, list] = {}
    for turn, branch, s in zip(family.turns, family.branches, family.arclength):
        other = turn.speed if hands_free else turn.steer_torque
        stable = turn.linearization[mode].stable if turn.linearization else True
        by_branch.setdefault(branch, []).append((s, turn.lean, turn.steer, other, stable))
    for change in family.stability_changes:
        if change["mode"] == mode and change["branch"] in by_branch:
            other = change["speed"] if hands_free else change["steer_torque"]
            by_branch[change["branch"]].append((change["arclength"], change["lean"], change["steer"], other, None))
    for fold in family.folds:
        if fold["branch"] in by_branch:
            other = fold["speed"] if hands_free else fold["steer_torque"]
            by_branch[fold["branch"]].append((fold["arclength"], fold["lean"], fold["steer"], other, "fold"))
    for branch, points in sorted(by_branch.items()):
        points.sort(key=lambda p: p[0])
        for k, p in enumerate(points):  # a fold takes the verdict of its neighbours
            if p[4] == "fold":
                near = [q[4] for q in points[k - 1::-1] + points[k + 1:] if q[4] in (True, False)] if k else \
                    [q[4] for q in points[1:] if q[4] in (True, False)]
                points[k] = p[:4] + (near[0] if near else False,)
        colour = colours[branch % len(colours)]
        for verdict, run in _runs(points):
            style = "-" if verdict else "--"
            lean = [p[1] for p in run]
            ax_steer.plot(lean, [p[2] for p in run], style, color=colour)
            ax_other.plot(lean, [p[3] for p in run], style, color=colour)
        ax_steer.plot([], [], "-", color=colour, label=f"branch {branch}")
    for fold in family.folds:
        other = fold["speed"] if hands_free else fold["steer_torque"]
        ax_steer.plot(fold["lean"], fold["steer"], "k^", ms=5)
        ax_other.plot(fold["lean"], other, "k^", ms=5)
    for change in family.stability_changes:
        if change["mode"] == mode:
            other = change["speed"] if hands_free else change["steer_torque"]
            ax_steer.plot(change["lean"], change["steer"], "ko", ms=4, mfc="none")
            ax_other.plot(change["lean"], other, "ko", ms=4, mfc="none")
    ax_steer.plot([], [], "k-", label=f"stable ({mode})")
    ax_steer.plot([], [], "k--", label="unstable")
    ax_steer.plot([], [], "k^", ls="none", label="fold")
    ax_steer.plot([], [], "ko", mfc="none", ls="none", label="stability change")
    ax_steer.set_ylabel(r"steer angle $\delta$ (rad)")
    if hands_free:
        ax_other.set_ylabel(r"speed $v$ (m/s)")
    else:
        ax_other.set_ylabel(r"steer torque $T_\delta$ (N m)")
        values = [abs(t.steer_torque) for t in family.turns]
        if values and max(values) > 100 * max(1.0, float(np.median(values))):
            ax_other.set_yscale("symlog", linthresh=1.0)
    ax_other.set_xlabel(r"lean angle $\phi$ (rad)")
    for ax in (ax_steer, ax_other):
        ax.grid(True, lw=0.3)
        ax.axhline(0.0, color="0.5", lw=0.5)
    ax_steer.legend(fontsize=7, loc="best")
    what = "hands-free steady turns" if hands_free else f"steady turns at v = {family.speed:g} m/s"
    fig.suptitle(title or what)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
