"""Gait plots: joint angles and torques over one step, a stick-figure strip, an animated GIF."""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402
from PIL import Image  # noqa: E402

from ..io.atomic import atomic_path  # noqa: E402
from ..model.kinematics import Biped, points  # noqa: E402
from ..sim.step import Trajectory  # noqa: E402

ANGLE_LABELS = [r"$\theta_0$ torso", r"$\theta_1$ stance thigh", r"$\theta_2$ swing thigh",
                r"$\theta_3$ stance knee", r"$\theta_4$ swing knee"]
TORQUE_LABELS = [r"$\tau_1$", r"$\tau_2$", r"$\tau_3$", r"$\tau_4$"]


def save_figure(fig: plt.Figure, path: str | Path, dpi: int = 120) -> Path:
    """Save atomically and close."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".") or "png", bbox_inches="tight")
    plt.close(fig)
    return path


def plot_joints(traj: Trajectory, path: str | Path, title: str = "") -> Path:
    """Joint angles, rates and torques over one step; the dashed line marks foot-strike."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    t_fs = traj.t[np.argmax(traj.phase == 1)] if np.any(traj.phase == 1) else None
    for i in range(5):
        axes[0].plot(traj.t, traj.th[:, i], label=ANGLE_LABELS[i])
        axes[1].plot(traj.t, traj.thd[:, i], label=ANGLE_LABELS[i])
    for i in range(4):
        axes[2].plot(traj.t, traj.torque[:, i], label=TORQUE_LABELS[i])
    axes[0].set_ylabel("angle (rad)")
    axes[1].set_ylabel("rate (rad/s)")
    axes[2].set_ylabel("torque (N m)")
    axes[2].set_xlabel("time since mid-stance (s)")
    for ax in axes:
        if t_fs is not None:
            ax.axvline(t_fs, color="k", ls="--", lw=0.8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best", ncol=2)
    axes[0].set_title(title or "one step, mid-stance to mid-stance (legs swap at foot-strike)")
    return save_figure(fig, path)


def _segments(bp: Biped, stance_x: float, th: np.ndarray,
              stance_y: float = 0.0) -> dict[str, np.ndarray]:
    """The stick figure's segments with the stance foot at (``stance_x``, ``stance_y``)."""
    pts = points(bp, np.concatenate([[stance_x, stance_y], th]))
    return {
        "stance": np.array([pts["stance_foot"], pts["stance_knee"], pts["hip"]]),
        "torso": np.array([pts["hip"], pts["torso_top"]]),
        "swing": np.array([pts["hip"], pts["swing_knee"], pts["swing_foot"]]),
    }


#: how each segment of the stick figure is drawn, in drawing order (stance leg blue, swing orange)
_STYLES = {
    "stance": ("-o", dict(color="tab:blue", lw=3, ms=3)),
    "swing": ("-o", dict(color="tab:orange", lw=3, ms=3)),
    "torso": ("-", dict(color="0.25", lw=4)),
}


def _draw(ax: plt.Axes, segs: dict[str, np.ndarray], alpha: float = 1.0) -> list:
    """One line artist per segment of :data:`_STYLES`, in its order."""
    return [ax.plot(*segs[name].T, fmt, alpha=alpha, **kw)[0] for name, (fmt, kw) in _STYLES.items()]


def plot_strip(bp: Biped, traj: Trajectory, path: str | Path, frames: int = 9,
               spread: float = 0.6) -> Path:
    """Stick figures of one step at equal time intervals, each shifted right by ``spread`` m so
    they do not overlap (stance leg blue, swing leg orange, legs swap at foot-strike)."""
    fig, ax = plt.subplots(figsize=(12, 3.4))
    idx = np.linspace(0, len(traj.t) - 1, frames).astype(int)
    for k, i in enumerate(idx):
        _draw(ax, _segments(bp, traj.stance_x[i] + k * spread, traj.th[i]))
        ax.text(traj.stance_x[i] + k * spread, -0.12, f"{traj.t[i]:.2f} s", ha="center", fontsize=8)
    ax.axhline(0, color="k", lw=1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("one step, mid-stance to mid-stance")
    return save_figure(fig, path)


def ground_profile(footholds: np.ndarray, riser: float, before: float = 1.0,
                   after: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The staircase under a walk on ``footholds`` ((n+1, 2) world (x, h)): tread h_i from the
    riser behind foothold i to ``riser`` m ahead of it, then vertical to h_{i+1}; level h_0 from
    ``before`` m behind the first foothold, level h_n to ``after`` m past the last."""
    f = np.asarray(footholds, dtype=float).reshape(-1, 2)
    if len(f) == 0:
        raise ValueError("ground_profile: need at least one foothold")
    edges = f[:-1, 0] + riser  # the riser ahead of each foothold but the last
    xs = np.concatenate([[f[0, 0] - before], np.repeat(edges, 2), [f[-1, 0] + after]])
    ys = np.repeat(f[:, 1], 2)
    return xs, ys


def animate_steps(bp: Biped, trajs: Sequence[Trajectory], path: str | Path, fps: int = 25,
                  title: str = "", footholds: np.ndarray | None = None,
                  riser: float | None = None) -> list[Path]:
    """Animated GIF (and MP4 where ffmpeg exists) of consecutive steps in the world frame.

    Each trajectory's stance-foot position is offset by the distance covered by the steps before.
    ``footholds`` ((len(trajs)+1, 2) world (x, h)) draws uneven ground: step i's stance foot
    stands at h_i in phase A and h_{i+1} in phase B, on :func:`ground_profile` with ``riser``
    (default half the mean step). Without it the ground is flat at 0.
    """
    if footholds is not None:
        footholds = np.asarray(footholds, dtype=float).reshape(-1, 2)
        if len(footholds) < len(trajs) + 1:
            raise ValueError(f"animate_steps: {len(footholds)} footholds for {len(trajs)} steps, "
                             f"need {len(trajs) + 1}")
        if riser is None:
            riser = 0.5 * float(np.mean(np.diff(footholds[:, 0]))) if len(footholds) > 1 else 0.5
    frames = []
    x0 = 0.0
    for k, tr in enumerate(trajs):
        h = (0.0, 0.0) if footholds is None else (footholds[k, 1], footholds[k + 1, 1])
        t_grid = np.arange(tr.t[0], tr.t[-1], 1.0 / fps)
        for t in t_grid:
            i = min(int(np.searchsorted(tr.t, t)), len(tr.t) - 1)
            frames.append((x0 + tr.stance_x[i], float(h[int(tr.phase[i] != 0)]), tr.th[i]))
        x0 += tr.stance_x[-1]
    xmax = x0 + 1.0
    fig, ax = plt.subplots(figsize=(8, 3.2))
    if footholds is None:
        ax.axhline(0, color="k", lw=1)
        ax.set_ylim(-0.1, 2.1)
    else:
        xs, ys = ground_profile(footholds, riser)
        lo = float(footholds[:, 1].min()) - 0.1
        ax.fill_between(xs, ys, lo, color="0.85", lw=0)
        ax.plot(xs, ys, color="k", lw=1)
        ax.set_ylim(lo, float(footholds[:, 1].max()) + 2.1)
    ax.set_xlim(-0.8, xmax)
    ax.set_aspect("equal")
    ax.set_title(title or "deadbeat: periodic gait")
    # the figure is drawn once; each frame restores that background and draws only the biped
    artists = _draw(ax, _segments(bp, frames[0][0], frames[0][2], frames[0][1]))
    for a in artists:
        a.set_animated(True)

    def update(k: int) -> list:
        sx, sy, th = frames[k]
        segs = _segments(bp, sx, th, sy)
        for a, name in zip(artists, _STYLES, strict=True):
            a.set_data(*segs[name].T)
        return artists

    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    # frames rendered straight to PIL images: no writer whose clean-up could mask a Ctrl-C
    images = []
    for k in range(len(frames)):
        update(k)
        fig.canvas.restore_region(background)
        for a in artists:
            ax.draw_artist(a)
        rgb = Image.fromarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])
        # one adaptive palette (the frames share their colours), then a plain nearest-colour map
        images.append(rgb.convert("P", palette=Image.Palette.ADAPTIVE) if not images
                      else rgb.quantize(palette=images[0], dither=Image.Dither.NONE))
    for a in artists:  # drawn normally again for the MP4 writer below
        a.set_animated(False)
    out = [Path(path)]
    with atomic_path(path) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=int(1000 / fps), loop=0)
    if shutil.which("ffmpeg"):
        anim = animation.FuncAnimation(fig, update, frames=len(frames), blit=False)
        mp4 = Path(path).with_suffix(".mp4")
        with atomic_path(mp4) as tmp:
            anim.save(str(tmp), writer=animation.FFMpegWriter(fps=fps))
        out.append(mp4)
    plt.close(fig)
    return out
