"""``quadlaw animate``: a saved flight in 3-D, as an MP4 (ffmpeg) or a GIF (Pillow).

Each panel shows one flight: the reference path (black, dashed), the trail flown so far, the
vehicle's arms (an X or a + in the body frame, enlarged as in :mod:`.flight`) and its thrust
vector along b3. Several flights are drawn side by side, on one clock and one scale.
Rendering is headless (matplotlib's Agg canvas).
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._files import atomic_path
from ..errors import ParameterError
from .colors import REFERENCE_COLOR, controller_color
from .flight import _extent, flight_of

if TYPE_CHECKING:
    from ..sim.result import SimResult

__all__ = ["FORMATS", "animate", "ffmpeg_available"]

FORMATS = (".mp4", ".gif")
MAX_PANELS = 4


def ffmpeg_available() -> bool:
    """Whether matplotlib can write MP4 here (an ``ffmpeg`` on the PATH)."""
    from matplotlib import animation as mpl_animation

    return shutil.which("ffmpeg") is not None and mpl_animation.writers.is_available("ffmpeg")


def animate(
    flights: Sequence[tuple[str, SimResult, int]],
    path: str | Path,
    *,
    fps: int = 20,
    speed: float = 1.0,
    dpi: int = 90,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Render ``flights`` (label, result, vehicle index), side by side, into ``path``.

    path : ``.mp4`` (needs ffmpeg) or ``.gif`` (Pillow). fps : frames per second of the file;
    speed : simulated seconds per second of video. progress : called ``(frame, n_frames)``
    after each frame. Returns the path (written atomically).
    """
    from matplotlib import animation as mpl_animation
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ParameterError(f"out must end in {' or '.join(FORMATS)}, got {path.name!r}")
    if not flights:
        raise ParameterError("flights must hold at least one (label, result, vehicle), got none")
    if len(flights) > MAX_PANELS:
        raise ParameterError(f"at most {MAX_PANELS} flights side by side, got {len(flights)}")
    if isinstance(fps, bool) or not isinstance(fps, int) or not 1 <= fps <= 120:
        raise ParameterError(f"fps must be an int in [1, 120], got {fps!r}")
    if not (isinstance(speed, (int, float)) and 0 < speed < float("inf")):
        raise ParameterError(f"speed must be a number > 0, got {speed!r}")
    mp4 = path.suffix.lower() == ".mp4"
    if mp4 and not ffmpeg_available():
        raise ParameterError("writing .mp4 needs ffmpeg, which is not on the PATH; write a .gif instead (Pillow)")

    geo = [flight_of(r, v) for _, r, v in flights]
    extent = _extent(*[g.position for g in geo], *[g.reference for g in geo if g.reference is not None])
    geo = [flight_of(r, v, extent=extent) for _, r, v in flights]
    every = np.concatenate([g.position for g in geo] + [g.reference for g in geo if g.reference is not None])
    with np.errstate(invalid="ignore"):
        lo, hi = np.nan_to_num(np.nanmin(every, axis=0)), np.nan_to_num(np.nanmax(every, axis=0))
    centre = (lo + hi) / 2
    half = float(np.max(hi - lo)) / 2 + 2.5 * max(g.arm_drawn for g in geo)
    t_end = max(float(g.t[-1]) for g in geo)
    n_frames = max(2, int(round(t_end / speed * fps)) + 1)
    times = np.linspace(0.0, t_end, n_frames)

    k = len(flights)
    fig = Figure(figsize=(4.6 * k, 4.8))
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.9, wspace=0.0)
    clock = fig.suptitle("", fontsize="medium")
    artists = []
    for j, ((label, r, _v), g) in enumerate(zip(flights, geo)):
        ax = fig.add_subplot(1, k, j + 1, projection="3d")
        color = controller_color(str(r.config.get("controller", label)))
        if g.reference is not None:
            ax.plot(*g.reference.T, color=REFERENCE_COLOR, linestyle="--", linewidth=0.9, label="reference")
        trail, = ax.plot([], [], [], color=color, linewidth=1.2, alpha=0.6, label="trail")
        arms, = ax.plot([], [], [], color=color, linewidth=2.5, marker="o", markersize=3, label=label)
        thrust, = ax.plot([], [], [], color="#444444", linewidth=1.6, label="thrust")
        for a, name in enumerate("xyz"):
            getattr(ax, f"set_{name}lim")(centre[a] - half, centre[a] + half)
            getattr(ax, f"set_{name}label")(f"{name} (m)", fontsize="small")
        ax.set_box_aspect((1, 1, 1))
        ax.tick_params(labelsize="x-small")
        title = ax.set_title(label, fontsize="medium")
        ax.legend(loc="upper left", fontsize="x-small", frameon=False)
        artists.append((g, trail, arms, thrust, title, label, float(r.t_diverged[_v])))

    def draw(f: int):
        t = times[f]
        clock.set_text(f"t = {t:.2f} s")
        for g, trail, arms, thrust, title, label, td in artists:
            if np.isfinite(td) and t >= td:
                title.set_text(f"{label}: diverged at {td:.2f} s")
                title.set_color("#c62828")
            s = int(min(np.searchsorted(g.t, t - 1e-9), len(g.t) - 1))
            trail.set_data_3d(*g.position[: s + 1].T)
            c, h = g.position[s], g.rotors[s]
            body = np.array([h[0], c, h[2], [np.nan] * 3, h[1], c, h[3]])
            arms.set_data_3d(*body.T)
            thrust.set_data_3d(*np.array([c, g.thrust_tip[s]]).T)
        return []

    anim = mpl_animation.FuncAnimation(fig, draw, frames=n_frames, blit=False)
    writer = mpl_animation.FFMpegWriter(fps=fps, bitrate=1800) if mp4 else mpl_animation.PillowWriter(fps=fps)
    # written under a temporary name with the same suffix (the writers go by it), then renamed
    with atomic_path(path) as tmp:
        anim.save(tmp, writer=writer, dpi=dpi,
                  progress_callback=None if progress is None else (lambda i, n: progress(i + 1, n)))
    return path
