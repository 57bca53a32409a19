"""Writing rendered frames to a GIF (Pillow) or an MP4 (imageio with ffmpeg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rewdecomp.training.checkpoint import atomic_file


def write_video(frames: list[np.ndarray], path: str | Path, fps: float) -> Path:
    """Write RGB frames (H, W, 3) to ``path``; the suffix (.gif or .mp4) picks the format."""
    path = Path(path)
    if not frames:
        raise ValueError("no frames to write")
    if path.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
        with atomic_file(path) as tmp:
            images[0].save(
                tmp, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0
            )
        return path
    if path.suffix.lower() == ".mp4":
        try:
            import imageio.v2 as imageio

            with atomic_file(path) as tmp:
                imageio.mimwrite(tmp, frames, fps=fps, macro_block_size=1)
        except Exception as exc:  # imageio or its ffmpeg plugin missing
            raise RuntimeError(
                f"writing {path} needs imageio with imageio-ffmpeg ({exc}); write a .gif instead"
            ) from exc
        return path
    raise ValueError(f"video path must end in .gif or .mp4, got {path}")
