"""Animations of the rolling barrel: the barrel rolls along the ground, its
rod(s) turn with φ and each ball sits at its position x_k along its rod.

The geometry is docs/model.md's: the barrel rolls without slipping, so its
axis is at (X, R) with X = −R φ, rod k points along θ_k = φ + α_k, and ball k
is at (X + x_k cos θ_k, R + x_k sin θ_k). A positive v_b = R φ' (the
counter-clockwise turn) therefore moves the barrel to the left on screen.

`draw_barrel_animation` draws a trajectory that is already computed;
`animate_barrel` integrates one first (the only function in
`phasejax.plotting` that runs a simulation).

Only barrels can be drawn: the drawing reads the state through the model's
`pose(ys, params)` (φ, ball positions, R, rod angles; `Barrel.pose`), which
is not one of the `AbstractModel` hooks (docs/models.md); other models get a
ValueError saying so.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from ..errors import check_value  # noqa: E402

#: What `draw_barrel_animation` can write, by suffix.
FORMATS = {".gif": "GIF (pillow)", ".mp4": "MP4 (ffmpeg)"}


class AnimationError(ValueError):
    """The animation cannot be written where asked (suffix, directory, missing ffmpeg)."""


def check_output(path) -> Path:
    """`path` as a Path if an animation can be written there, else AnimationError
    (one line, naming the path and what is allowed)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise AnimationError(f"{str(path)!r} is not allowed: it must end in "
                             + " or ".join(f"{s} ({what})" for s, what in FORMATS.items()))
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise AnimationError(f"{str(path)!r} is not allowed: writing MP4 needs ffmpeg on the PATH, "
                             "and there is none here; write a .gif instead")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise AnimationError(f"{str(path)!r} is not allowed: its directory {str(parent)!r} does not exist")
    if path.is_dir():
        raise AnimationError(f"{str(path)!r} is not allowed: it is a directory")
    existed = path.exists()
    try:  # the real test of writability: open the file for writing (removed again if it was new)
        with open(path, "ab"):
            pass
    except OSError as err:
        raise AnimationError(f"{str(path)!r} is not allowed: it cannot be written ({err.strerror})") from None
    if not existed:
        path.unlink()
    return path


def _pose(model, ys, params):
    """φ (n,), ball positions (n, K), R and the rod angles, from the barrel's `pose`."""
    pose = getattr(model, "pose", None)
    if pose is None or not model.rolls:
        raise ValueError(f"model {model.name!r} cannot be animated: the drawing is the rolling barrel's "
                         "(it needs the model's pose(ys, params), which Barrel defines)")
    return pose(ys, params)


def _write_gif(frames, path: Path, fps: float) -> None:
    """One palette for the whole clip (from the first frame), no dithering:
    the drawing has few colours, and a shared palette keeps the file small."""
    from PIL import Image

    first = Image.fromarray(frames[0][..., :3]).quantize(colors=64, method=Image.Quantize.MEDIANCUT)
    images = [first] + [Image.fromarray(f[..., :3]).quantize(palette=first, dither=Image.Dither.NONE)
                        for f in frames[1:]]
    # disposal 1 and optimize=False keep every frame a frame of its own (Pillow
    # would otherwise merge identical neighbours and change the frame count)
    images[0].save(path, save_all=True, append_images=images[1:], duration=max(1, round(1000.0 / fps)), loop=0,
                   optimize=False, disposal=1)


def _write_mp4(frames, path: Path, fps: float) -> None:
    """Pipe raw RGBA frames to ffmpeg (H.264, yuv420p: plays everywhere)."""
    import subprocess

    height, width = frames[0].shape[:2]
    command = [shutil.which("ffmpeg") or "ffmpeg", "-y", "-loglevel", "error", "-f", "rawvideo",
               "-pix_fmt", "rgba", "-s", f"{width}x{height}", "-r", f"{fps:g}", "-i", "-",
               "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-vcodec", "libx264", "-pix_fmt", "yuv420p", str(path)]
    done = subprocess.run(command, input=b"".join(f.tobytes() for f in frames), capture_output=True)
    if done.returncode != 0:
        message = done.stderr.decode(errors="replace").strip().splitlines()
        raise AnimationError(f"{str(path)!r} could not be written: ffmpeg exited with {done.returncode}"
                             + (f" ({message[-1]})" if message else ""))


def draw_barrel_animation(model, params, t, ys, path, *, fps: float = 20.0, title: str | None = None,
                          figsize=(6.4, 2.6), dpi: int = 80, view_width: float | None = None):
    """Write one frame per row of `ys` (shape (n, dim), sampled at times `t`)
    to `path` (.gif, or .mp4 where ffmpeg exists), played at `fps` frames/s.

    If the whole motion fits in a view `view_width` metres wide (7 R by
    default) the view stands still; otherwise it follows the barrel and the
    ground's marks (every R/2) move under it. Returns the number of frames.
    """
    path = check_output(path)
    t = np.asarray(t, dtype=float)
    ys = np.asarray(ys, dtype=float)
    if ys.ndim != 2 or ys.shape[1] != model.dim or len(t) != len(ys) or len(t) < 1:
        raise ValueError(f"ys must have shape (n, {model.dim}) with n = len(t) >= 1, not {ys.shape}")
    check_value("fps", fps)
    phi, x, R, alphas = _pose(model, ys, params)  # x: (n, K) ball positions
    K = len(alphas)
    X = -R * (phi - phi[0])  # the axis, rolling without slipping; 0 at the first frame
    v_b = np.asarray(model.velocity(ys, params))
    width = 7.0 * R if view_width is None else float(view_width)
    follow = (X.max() - X.min()) + 2.4 * R > width
    # drawn in view coordinates, world minus `camera`: the camera follows the axis, or stands still at 0
    camera = X if follow else np.zeros_like(X)
    middle = 0.0 if follow else 0.5 * (X.min() + X.max())  # the middle of the view, in view coordinates

    fig, ax = plt.subplots(figsize=figsize, dpi=dpi, constrained_layout=True)
    ax.set_aspect("equal")
    ax.set_xlim(middle - width / 2, middle + width / 2)
    ax.set_ylim(-0.35 * R, 2.25 * R)
    if follow:
        ax.set(xlabel="distance from the barrel's axis (m); the view follows the barrel", ylabel="height (m)")
    else:
        ax.set(xlabel="position along the ground from the first frame's axis (m)", ylabel="height (m)")
    ax.fill_between([middle - width, middle + width], [-0.35 * R] * 2, [0.0] * 2, color="0.85", lw=0)
    ax.axhline(0.0, color="0.3", lw=1.0)
    if title:
        ax.set_title(title, fontsize=8)
    colors = [f"C{k}" for k in range(K)]
    # the legend, from stand-ins drawn once with the background
    for k in range(K):
        ax.plot([], [], color=colors[k], lw=2.0, label=f"rod {k + 1}" if K > 1 else "rod")
        ax.plot([], [], "o", color=colors[k], mec="k", ms=7, label=f"ball {k + 1}" if K > 1 else "ball")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, borderaxespad=0.0)  # beside the view

    marks = LineCollection([], colors="0.25", lw=1.0, animated=True)
    ax.add_collection(marks)
    barrel = Circle((0.0, R), R, facecolor="#dde6f0", edgecolor="0.2", lw=1.5, animated=True)
    ax.add_patch(barrel)
    rods = [ax.plot([], [], color=colors[k], lw=2.0, solid_capstyle="round", animated=True)[0] for k in range(K)]
    ends = [ax.plot([], [], "o", color=colors[k], ms=2.5, animated=True)[0] for k in range(K)]  # the + end
    balls = [ax.plot([], [], "o", color=colors[k], mec="k", ms=9, animated=True)[0] for k in range(K)]
    hub = ax.plot([], [], "k+", ms=6, animated=True)[0]
    clock = ax.text(0.01, 0.96, "", transform=ax.transAxes, va="top", fontsize=8, family="monospace",
                    animated=True)
    dynamic = [marks, barrel, *rods, *ends, *balls, hub, clock]
    step = 0.5 * R

    def draw(i):
        cx, cy = X[i] - camera[i], R
        first = math.floor((camera[i] + middle - width) / step)
        ground = (np.arange(first, first + int(2 * width / step) + 2) * step) - camera[i]
        marks.set_segments([[(g, 0.0), (g, -0.2 * R)] for g in ground])
        barrel.center = (cx, cy)
        hub.set_data([cx], [cy])
        for k, alpha in enumerate(alphas):
            c, s = math.cos(phi[i] + alpha), math.sin(phi[i] + alpha)
            rods[k].set_data([cx - R * c, cx + R * c], [cy - R * s, cy + R * s])
            ends[k].set_data([cx + R * c], [cy + R * s])
            balls[k].set_data([cx + x[i, k] * c], [cy + x[i, k] * s])
        clock.set_text(f"t = {t[i]:7.2f} s   X = {X[i]:+7.2f} m   v_b = {v_b[i]:+6.2f} m/s")

    # blitting: the static figure (axes, ticks, labels, ground) is drawn and laid
    # out once; each frame restores it and draws only the moving artists
    canvas = fig.canvas
    canvas.draw()
    fig.set_layout_engine("none")
    background = canvas.copy_from_bbox(fig.bbox)
    frames = []
    try:
        for i in range(len(t)):
            draw(i)
            canvas.restore_region(background)
            for artist in dynamic:
                ax.draw_artist(artist)
            frames.append(np.array(canvas.buffer_rgba()))  # a copy: the buffer is reused
    finally:
        plt.close(fig)
    if path.suffix.lower() == ".mp4":
        _write_mp4(frames, path, fps)
    else:
        _write_gif(frames, path, fps)
    return len(frames)


@dataclass(frozen=True)
class AnimationResult:
    """What `animate_barrel` wrote: the file, its frames and their times, and
    the mode it shows (⟨v_b⟩ over the clip)."""

    path: Path
    frames: int
    fps: float
    duration: float  # playing time, frames / fps (s)
    t_start: float  # model time of the first frame (s)
    t_end: float  # model time of the last frame (s)
    mean_velocity: float  # ⟨v_b⟩ over the clip (m/s)
    status: str


def animate_barrel(model, params, y0, t1: float, path, *, fps: float = 20.0, frames: int | None = None,
                   settle: float = 0.0, solver=None, title: str | None = None, **draw_options) -> AnimationResult:
    """Integrate the barrel from `y0` for `settle` seconds (a transient, not
    drawn), then draw the next `t1` seconds as an animation at `path`.

    `frames` (default round(t1 · fps) + 1, so the clip plays in model time)
    frames are evenly spaced over the clip and played at `fps` frames/s (a
    GIF stores each frame's delay in whole hundredths of a second: 20, 25 or
    50 fps play exactly, 15 fps plays at 1/0.06 s ≈ 16.7). The
    solver is tsit5 with tolerances 1e-8, like `phasejax simulate`, unless
    `solver` is given. Raises AnimationError for a path that cannot be
    written, before any integration.
    """
    from .. import flow

    if not model.rolls or getattr(model, "pose", None) is None:
        raise ValueError(f"model {model.name!r} cannot be animated: only the barrels can (see the module docstring)")
    path = check_output(path)
    check_value("t1", t1)
    check_value("settle", settle, ">=0")
    check_value("fps", fps)
    frames = int(round(t1 * fps)) + 1 if frames is None else int(frames)
    if frames < 2:
        raise ValueError(f"frames = {frames!r} is not allowed: it must be >= 2")
    solver = flow.Solver(method="tsit5", rtol=1e-8, atol=1e-8) if solver is None else solver
    params = params.validate()
    result = flow.integrate(model, params, y0, settle + t1, window=t1, save_dt=t1 / (frames - 1), solver=solver)
    status = flow.Status(int(result.status)).label
    if status != "ok":
        raise ValueError(f"the trajectory from y0 = {list(np.asarray(y0, float))} stopped at "
                         f"t = {float(result.t_final):.4g} s ({status}); nothing was animated")
    t, ys = np.asarray(result.window_t), np.asarray(result.window)
    mean_v = float(model.mean_velocity(ys[0], ys[-1], t[-1] - t[0], params))
    if title is None:
        title = (f"{model.name}: a = {float(params.a):g}, ε = {float(params.eps):g}, "
                 f"⟨v_b⟩ = {mean_v:+.3f} m/s over t ∈ [{t[0]:.4g}, {t[-1]:.4g}] s")
    n = draw_barrel_animation(model, params, t, ys, path, fps=fps, title=title, **draw_options)
    return AnimationResult(path=path, frames=n, fps=float(fps), duration=n / fps, t_start=float(t[0]),
                           t_end=float(t[-1]), mean_velocity=mean_v, status=status)
