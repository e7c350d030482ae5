"""An animation of the UAV and its swinging payload in the y-z plane from the bag's true state."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, writers  # noqa: E402
from PIL import Image  # noqa: E402

from .analysis import setpoints_in_force  # noqa: E402

UAV_HALF_SPAN_M = 0.3
DPI = 80


def animate(topics: dict, path: Path, *, link_length_m: float = 0.8, fps: int = 10, speed: float | None = None,
            max_frames: int = 300) -> dict:
    """Write a GIF (and an MP4 next to it where ffmpeg is available) of the run; returns
    {'path', 'frames', 'fps', 'speed', 'mp4'}. speed: simulated seconds per real second (None: 1, or
    faster if the run needs more than max_frames at that speed)."""
    frame_times, speed, (y, z, phi, py, pz), sp_yz = _frame_samples(topics, link_length_m, fps, speed, max_frames)
    n_frames = len(frame_times)
    all_y = np.concatenate([y, py, sp_yz[:, 0][np.isfinite(sp_yz[:, 0])]])
    all_z = np.concatenate([z, pz, sp_yz[:, 1][np.isfinite(sp_yz[:, 1])]])
    margin = UAV_HALF_SPAN_M + 0.3
    fig, ax = plt.subplots(figsize=(6.0, 4.5))
    ax.set_xlim(all_y.min() - margin, all_y.max() + margin)
    ax.set_ylim(all_z.min() - margin, all_z.max() + margin)
    ax.set_aspect('equal', adjustable='box')
    ax.set_xlabel('y [m]')
    ax.set_ylabel('z [m]')
    ax.grid(alpha=0.3)
    trail, = ax.plot([], [], color='tab:blue', lw=0.6, alpha=0.5)
    body, = ax.plot([], [], color='k', lw=3)
    link, = ax.plot([], [], color='tab:grey', lw=1.2)
    payload, = ax.plot([], [], 'o', color='tab:orange', ms=9)
    target, = ax.plot([], [], 'rx', ms=10, mew=2, label='setpoint')
    clock = ax.text(0.02, 0.95, '', transform=ax.transAxes, va='top')
    ax.legend(loc='upper right', fontsize=8)
    ax.set_title(f'UAV and payload, {speed:.2g}x speed')  # 2.9x, not 2.94537x

    def draw(i: int):
        c, s = math.cos(phi[i]), math.sin(phi[i])
        body.set_data([y[i] - UAV_HALF_SPAN_M * c, y[i] + UAV_HALF_SPAN_M * c],
                      [z[i] - UAV_HALF_SPAN_M * s, z[i] + UAV_HALF_SPAN_M * s])
        link.set_data([y[i], py[i]], [z[i], pz[i]])
        payload.set_data([py[i]], [pz[i]])
        target.set_data([sp_yz[i, 0]], [sp_yz[i, 1]])
        start = max(0, i - 5 * fps)
        trail.set_data(y[start:i + 1], z[start:i + 1])
        clock.set_text(f't = {frame_times[i]:6.2f} s')
        return body, link, payload, target, trail, clock

    mp4 = _write(fig, draw, n_frames, path, fps)
    plt.close(fig)
    return {'path': str(path), 'frames': n_frames, 'fps': fps, 'speed': speed, 'mp4': str(mp4) if mp4 else None}


def _frame_samples(topics: dict, link_length_m: float, fps: int, speed: float | None, max_frames: int):
    """The frames' times (s from the first state), the speed, the UAV's y, z, phi and the payload's
    y, z at each, and the setpoint in force (n, 2; NaN before the first)."""
    state = topics.get('state')
    if state is None or len(state.log_s) < 2:
        raise ValueError('no state to animate')
    t = state.log_s - state.log_s[0]
    duration = float(t[-1])
    if speed is None:
        speed = max(1.0, duration * fps / max_frames)
    n_frames = max(2, min(max_frames, int(duration * fps / speed) + 1))
    frame_times = np.linspace(0.0, duration, n_frames)
    idx = np.clip(np.searchsorted(t, frame_times), 0, len(t) - 1)
    y, z, theta, phi = (state.position[idx, k] for k in range(4))
    py, pz = y + link_length_m * np.sin(theta), z - link_length_m * np.cos(theta)
    sp = setpoints_in_force(topics)
    if sp is not None and len(sp.log_s):
        sp_idx = np.searchsorted(sp.log_s - state.log_s[0], frame_times, side='right') - 1
        sp_yz = np.where(sp_idx[:, None] >= 0, sp.yz[np.clip(sp_idx, 0, None)], np.nan)
    else:
        sp_yz = np.full((n_frames, 2), np.nan)
    return frame_times, speed, (y, z, phi, py, pz), sp_yz


def _write(fig, draw, n_frames: int, path: Path, fps: int) -> Path | None:
    """The GIF of the frames draw(i) makes on fig, and an MP4 beside it where ffmpeg is available (its path)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.set_dpi(DPI)
    frames = []
    palette = None
    for i in range(n_frames):
        draw(i)
        fig.canvas.draw()
        rgb = Image.frombuffer('RGBA', fig.canvas.get_width_height(), fig.canvas.buffer_rgba()).convert('RGB')
        # one palette for all frames: the colours do not change, and per-frame quantising is slow
        if palette is None:
            palette = rgb.quantize(colors=64, dither=Image.Dither.NONE)
        frames.append(rgb.quantize(palette=palette, dither=Image.Dither.NONE))
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=int(round(1000 / fps)), loop=0)
    mp4 = None
    if writers.is_available('ffmpeg'):
        mp4 = path.with_suffix('.mp4')
        FuncAnimation(fig, draw, frames=n_frames, blit=False).save(mp4, writer=writers['ffmpeg'](fps=fps), dpi=DPI)
    return mp4
