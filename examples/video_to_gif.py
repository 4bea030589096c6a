"""Turn a trial's mp4 (``run_task.py --video``) into a small animated GIF.

    python examples/run_door.py --trials 1 --seed 0 --video out/door.mp4
    python examples/video_to_gif.py out/door.mp4 docs/door_policy.gif --every 6 --frame-ms 200

Every ``--every``-th frame is kept and shown for ``--frame-ms`` milliseconds (the
videos hold 15 frames per simulated second, so ``--every 6 --frame-ms 200`` plays at
twice the simulated speed). One palette of ``--colors`` colours, taken from a sample of
the kept frames, serves every frame, which keeps the file small and the colours steady.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
from PIL import Image


def video_to_gif(src: Path, dst: Path, every: int = 6, frame_ms: int = 200, colors: int = 128) -> int:
    """Write ``dst`` from every ``every``-th frame of ``src``; return the number of frames written."""
    frames = [Image.fromarray(f) for f in iio.imread(src)[::every]]
    if not frames:
        raise ValueError(f"{src} holds no frames")
    sample = np.concatenate([np.asarray(f) for f in frames[:: max(1, len(frames) // 10)]], axis=0)
    palette = Image.fromarray(sample).quantize(colors=colors, method=Image.MEDIANCUT)
    images = [f.quantize(palette=palette, dither=Image.NONE) for f in frames]
    dst.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(dst, save_all=True, append_images=images[1:], duration=frame_ms, loop=0, optimize=True)
    return len(images)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("video", type=Path, help="the mp4 to read")
    parser.add_argument("gif", type=Path, help="the GIF to write")
    parser.add_argument("--every", type=int, default=6, help="keep every N-th frame (default: 6)")
    parser.add_argument("--frame-ms", type=int, default=200, help="how long each kept frame shows (default: 200)")
    parser.add_argument("--colors", type=int, default=128, help="palette size, 2-256 (default: 128)")
    args = parser.parse_args(argv)
    if args.every < 1 or args.frame_ms < 1 or not 2 <= args.colors <= 256:
        parser.error("--every and --frame-ms must be positive, --colors in 2-256")
    if not args.video.is_file():
        parser.error(f"{args.video} is not a file")
    n = video_to_gif(args.video, args.gif, args.every, args.frame_ms, args.colors)
    print(f"wrote {args.gif}: {n} frames, {args.gif.stat().st_size / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
