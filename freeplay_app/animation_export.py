"""Export of the motion (:mod:`freeplay_app.core.motion`) as an animated GIF for slides.

Pillow draws each frame (no browser, no plotting library): the views side by
side at equal scale inside each view, the roles as :data:`~freeplay_app.core.motion.ROLES`
says, and a caption (time, slow motion, deflection scale).  Pillow comes with
the ``animation`` extra (``pip install freeplay-lco[animation]``; matplotlib,
in the ``docs`` extra, also installs it); without it the export says so in
one line.  MP4 is not offered: it needs an FFmpeg binary that no well-kept
pure-Python wheel in this environment provides.

``write_gif(motion, target)`` is what the app's "Download GIF" button and
``freeplay lco ... --animation out.gif`` call.
"""
from __future__ import annotations

import io
import math
import os

import numpy as np

from .core.case import check_output_path
from .core.motion import ROLES, motion_of
from .core.rules import check

__all__ = ["MAX_GIF_FRAMES", "PILLOW_MISSING", "gif_plan", "write_gif", "gif_bytes", "check_animation_args",
           "export_run"]

#: the most frames of one GIF (a longer plan is thinned, its frame duration lengthened to keep the speed)
MAX_GIF_FRAMES = 600
#: the one-line message when Pillow is not installed
PILLOW_MISSING = ("GIF export needs Pillow: pip install 'freeplay-lco[animation]' (or pip install pillow)")
#: GIF frame durations are whole hundredths of a second; browsers show faster frames at 0.1 s
MIN_FRAME_MS = 20


def _pil():
    try:
        from PIL import Image, ImageDraw
    except ImportError:                 # pragma: no cover - Pillow is installed where the tests run
        raise RuntimeError(PILLOW_MISSING) from None
    return Image, ImageDraw


def gif_plan(motion, max_frames: int = MAX_GIF_FRAMES) -> tuple[np.ndarray, int]:
    """``(frames, duration_ms)``: the frames of ``motion`` that the GIF shows and each one's duration.

    Every frame of the motion's plan while there are at most ``max_frames`` and each lasts at
    least :data:`MIN_FRAME_MS`; otherwise every k-th frame, with k·interval per frame (so the
    playback speed stays the slow-motion factor, within the GIF's 10 ms resolution).
    """
    n = motion.n_frames
    interval = motion.plan.interval_ms
    k = max(1, math.ceil(n / max_frames), math.ceil(MIN_FRAME_MS / max(interval, 1e-9)))
    frames = np.arange(0, n, k)
    return frames, int(round(k * interval / 10.0)) * 10 or 10


def _palette() -> tuple[list, dict]:
    """A fixed GIF palette: white, black, greys, and per role its outline and its fill blended over white
    (drawing in palette mode costs no colour quantisation per frame)."""
    colours = [(255, 255, 255), (0, 0, 0), (80, 80, 80), (220, 220, 220)]
    index = {}
    for role, (_kind, colour, alpha, _w, _d) in ROLES.items():
        h = colour.lstrip("#")
        rgb = tuple(int(h[i:i + 2], 16) for i in (0, 2, 4))
        fill = tuple(int(round(alpha * c + (1 - alpha) * 255)) for c in rgb)
        index[role] = (len(colours), len(colours) + 1)
        colours += [rgb, fill]
    flat = [c for rgb in colours for c in rgb]
    return flat + [0] * (768 - len(flat)), index


def _layout(extents: dict, rows: list, width: int, margin: int, caption_h: int) -> tuple[dict, tuple]:
    """Panels in ``rows`` (lists of view names) fitted to ``width`` px: in each row the views share one
    height and each keeps its aspect ratio (equal scale in x and y).

    Returns ``({view: (x0, y0, w, h, px per m, xmin, ymax)}, (width, height))``.
    """
    out, y = {}, caption_h
    for row in rows:
        ext = [extents[v] for v in row]
        aspects = [(e[1] - e[0]) / max(e[3] - e[2], 1e-12) for e in ext]
        h = (width - margin * (len(row) + 1)) / sum(aspects)
        x = margin
        for v, e, asp in zip(row, ext, aspects):
            w = asp * h
            out[v] = (x, y, w, h, h / max(e[3] - e[2], 1e-12), e[0], e[3])
            x += w + margin
        y += h + margin
    return out, (int(width), int(math.ceil(y)))


def _render(motion, k: int, layout: dict, size: tuple, palette):
    Image, ImageDraw = _pil()
    flat, index = palette
    img = Image.new("P", size, 0)
    img.putpalette(flat)
    draw = ImageDraw.Draw(img)
    geometry = motion.frame(k)
    for v, (x0, y0, w, h, s, xmin, ymax) in layout.items():
        draw.rectangle([x0, y0, x0 + w, y0 + h], outline=3)
        draw.text((x0 + 4, y0 + 2), motion.views[v][0], fill=2)
        faint = []
        for role, arrs in geometry[v].items():
            kind, _colour, alpha, width, _dash = ROLES[role]
            line, fill = index[role]
            for a in arrs:
                if len(a) < 2:
                    continue
                px = [(x0 + (p[0] - xmin) * s, y0 + (ymax - p[1]) * s) for p in a]
                if kind == "polygon":
                    draw.polygon(px, fill=fill, outline=line)
                    if alpha < 0.5:          # a see-through band: its outline again over what covers it
                        faint.append((px, line))
                else:
                    draw.line(px, fill=line, width=max(1, int(round(width))))
        for px, line in faint:
            draw.line(px + px[:1], fill=line, width=1)
    draw.text((6, 4), motion.caption(k).replace("×", "x"), fill=1)     # the default bitmap font is ASCII
    return img


def write_gif(motion, target, width: int = 900, max_frames: int = MAX_GIF_FRAMES) -> int:
    """Write ``motion`` as an animated GIF to ``target`` (a path or a binary file); return the frame count.

    Parameters
    ----------
    motion : AirfoilMotion or AircraftMotion
    target : str, os.PathLike or binary file
    width : int
        Image width [px], 200 … 2400 (the height follows from the views' extents).
    max_frames : int
        See :func:`gif_plan`.

    Raises
    ------
    RuntimeError
        Pillow is not installed (:data:`PILLOW_MISSING`).
    ValueError
        ``width`` out of range.
    """
    if not (isinstance(width, (int, np.integer)) and 200 <= width <= 2400):
        raise ValueError(f"width must be a whole number of pixels in 200..2400, got {width!r}")
    _pil()
    frames, duration = gif_plan(motion, max_frames)
    layout, size = _layout(motion.extents(), motion.layout, width, margin=8, caption_h=18)
    palette = _palette()
    images = [_render(motion, int(k), layout, size, palette) for k in frames]
    close = False
    if isinstance(target, (str, os.PathLike)):
        target, close = open(target, "wb"), True
    try:
        images[0].save(target, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0,
                       optimize=False, disposal=1)
    finally:
        if close:
            target.close()
    return len(images)


def gif_bytes(motion, **kw) -> io.BytesIO:
    """The GIF of ``motion`` in memory (for a download button)."""
    buf = io.BytesIO()
    write_gif(motion, buf, **kw)
    buf.seek(0)
    return buf


def check_animation_args(path, slow_motion: float, deflection_scale: float | None,
                         flag: str = "--animation") -> None:
    """Refuse, before any work, an animation target that cannot be written (folder, suffix, Pillow) or a
    slow-motion factor / deflection scale outside its rule (``--slow-motion``, ``--deflection-scale``)."""
    p = check_output_path(path, flag)
    if p.suffix.lower() != ".gif":
        raise ValueError(f"{flag}: the animation is written as GIF; give a file name ending in .gif, got {str(p)!r} "
                         "(MP4 needs an FFmpeg binary, not provided)")
    check("slow_motion", slow_motion, "--slow-motion")
    if deflection_scale is not None:
        check("deflection_scale", deflection_scale, "--deflection-scale")
    try:
        _pil()
    except RuntimeError as exc:
        raise ValueError(f"{flag}: {exc}") from None


def export_run(lco, path, slow_motion: float = 10.0, deflection_scale: float | None = None) -> dict:
    """Write the motion of run ``lco`` (converged window, the whole run when it has none) to GIF ``path``;
    the JSON-ready description of what was written."""
    m = motion_of(lco, "converged", slow_motion, deflection_scale)
    n = write_gif(m, path)
    frames, duration = gif_plan(m)
    doc = {"file": str(path), "frames": n, "frame_duration_ms": duration, "slow_motion": m.plan.slow_motion,
           "start_s": m.plan.start_s, "end_s": m.plan.end_s, "kind": m.kind}
    if m.kind == "aircraft":
        doc["deflection_scale"] = m.scale
        doc["highlighted"] = list(m.freeplay_elements)
    return doc
