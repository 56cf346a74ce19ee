"""Stick figures drawn with Pillow: any skeleton, a ground grid, a camera that follows the root,
highlighted transition frames, side-by-side panels. GIF always; MP4 when ffmpeg is on PATH."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

BG = (250, 250, 247)
GRID = (205, 205, 200)
BONE = (40, 70, 140)
BONE_HIGHLIGHT = (200, 60, 30)
TEXT = (30, 30, 30)


@dataclass
class Panel:
    """One animated tile: positions (F, J, 3), Y up; ``highlight`` frame range [s, e)."""

    positions: np.ndarray
    parents: np.ndarray
    title: str = ""
    highlight: tuple[int, int] | None = None


def _camera(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    az, el = np.deg2rad(azimuth_deg), np.deg2rad(elevation_deg)
    right = np.array([np.cos(az), 0.0, -np.sin(az)])
    fwd = np.array([np.sin(az) * np.cos(el), -np.sin(el), np.cos(az) * np.cos(el)])
    up = np.cross(fwd, right)
    return np.stack([right, up])  # (2, 3): screen x, screen y


def _draw_panel(
    draw: ImageDraw.ImageDraw,
    box: tuple[int, int, int, int],
    panel: Panel,
    frame: int,
    proj: np.ndarray,
    scale: float,
) -> None:
    x0, y0, x1, y1 = box
    f = min(frame, len(panel.positions) - 1)
    pos = panel.positions[f]
    centre = pos[0].copy()
    centre[1] = 0.0
    cx, cy = (x0 + x1) / 2, y0 + (y1 - y0) * 0.72

    def screen(p: np.ndarray) -> np.ndarray:
        s = (p - centre) @ proj.T
        return np.stack([cx + s[..., 0] * scale, cy - s[..., 1] * scale], -1)

    # ground grid that scrolls with the root (1-unit cells in canonical space)
    step = 0.5
    base = np.floor(centre / step) * step
    for k in range(-6, 7):
        for axis in (0, 2):
            a = base.copy()
            b = base.copy()
            a[axis] += k * step
            b[axis] += k * step
            other = 2 - axis
            a[other] -= 6 * step
            b[other] += 6 * step
            a[1] = b[1] = 0.0
            pa, pb = screen(a), screen(b)
            draw.line([tuple(pa), tuple(pb)], fill=GRID, width=1)
    hl = panel.highlight is not None and panel.highlight[0] <= f < panel.highlight[1]
    colour = BONE_HIGHLIGHT if hl else BONE
    pts = screen(pos)
    for j in range(1, len(panel.parents)):
        p = int(panel.parents[j])
        draw.line([tuple(pts[p]), tuple(pts[j])], fill=colour, width=3)
    for q in pts:
        draw.ellipse([q[0] - 2, q[1] - 2, q[0] + 2, q[1] + 2], fill=colour)
    label = f"{panel.title}  {f + 1}/{len(panel.positions)}" + ("  transition" if hl else "")
    draw.text((x0 + 6, y0 + 6), label, fill=BONE_HIGHLIGHT if hl else TEXT)
    draw.rectangle([x0, y0, x1 - 1, y1 - 1], outline=BONE_HIGHLIGHT if hl else GRID, width=2)


def render_frames(
    panels: list[Panel],
    size: int = 320,
    azimuth_deg: float = 35.0,
    elevation_deg: float = 15.0,
    stride: int = 1,
) -> list[Image.Image]:
    """One image per frame (every ``stride``-th), panels side by side, a shared scale."""
    proj = _camera(azimuth_deg, elevation_deg)
    extent = max(float(np.ptp(p.positions[..., 1])) + 1e-6 for p in panels)
    spans = [np.ptp((p.positions - p.positions[:, :1]) @ proj.T, axis=(1,)) for p in panels]
    extent = max(extent, max(float(s.max()) for s in spans))
    scale = 0.6 * size / extent
    n = max(len(p.positions) for p in panels)
    frames = []
    for f in range(0, n, stride):
        img = Image.new("RGB", (size * len(panels), size), BG)
        draw = ImageDraw.Draw(img)
        for k, panel in enumerate(panels):
            _draw_panel(draw, (k * size, 0, (k + 1) * size, size), panel, f, proj, scale)
        frames.append(img)
    return frames


def transition_stills(
    positions: np.ndarray,
    parents: np.ndarray,
    transition: tuple[int, int],
    frames: int = 6,
    size: int = 200,
) -> tuple[list[Image.Image], np.ndarray]:
    """``frames`` stills spread over a blend's transition and 10 frames either side, and the
    frame indices they show (one shared scale)."""
    s, e = transition
    picks = np.linspace(max(s - 10, 0), min(e + 10, len(positions) - 1), frames)
    picks = picks.round().astype(int)
    return render_frames([Panel(positions[picks], parents)], size=size), picks


def save_animation(
    panels: list[Panel],
    path: str | Path,
    fps: float = 30.0,
    size: int = 320,
    stride: int = 1,
    mp4: bool = False,
) -> list[Path]:
    """Write a GIF at ``path`` (and ``.mp4`` beside it when ``mp4`` and ffmpeg exist)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    frames = render_frames(panels, size, stride=stride)
    tmp = path.with_name(f".{path.name}.tmp")
    frames[0].save(
        tmp,
        format="GIF",
        save_all=True,
        append_images=frames[1:],
        duration=max(int(1000 * stride / fps), 20),
        loop=0,
    )
    tmp.replace(path)
    out = [path]
    ffmpeg = shutil.which("ffmpeg")
    if mp4 and ffmpeg:
        with tempfile.TemporaryDirectory() as d:
            for i, fr in enumerate(frames):
                fr.save(Path(d) / f"{i:05d}.png")
            mp4_path = path.with_suffix(".mp4")
            subprocess.run(
                [
                    ffmpeg,
                    "-y",
                    "-loglevel",
                    "error",
                    "-framerate",
                    str(fps / stride),
                    "-i",
                    str(Path(d) / "%05d.png"),
                    "-pix_fmt",
                    "yuv420p",
                    "-vf",
                    "pad=ceil(iw/2)*2:ceil(ih/2)*2",
                    str(mp4_path),
                ],
                check=True,
            )
            out.append(mp4_path)
    return out
