"""A picture of a task's stages: the head and overview cameras at the moment each stage is reached.

Run: ``python examples/stage_pictures.py --task ice --seed 2 --out docs/ice_stages.png``.
The task's scripted expert runs one trial; after each chunk the stage reached is read
from the monitor, and the first frame at each new stage (head view beside the
overview, ``TaskEnv.render_frame``) is kept, captioned with the stage's name and the
simulated time. The frames are stacked into one PNG, a row per stage. A trial that
ends before its last stage shows the stages it reached, and says so.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from dele_wbc.eval import Factory
from dele_wbc.tasks import expert_path, make_env, task_names


def stage_frames(task: str, seed: int, size: tuple[int, int], n_exec: int) -> list[tuple[str, float, np.ndarray]]:
    """(stage name, simulated time, frame) at each stage reached by the expert on ``seed``."""
    env = make_env(task, image_size=None, n_exec=n_exec)
    expert = Factory(expert_path(task)).build()
    obs, info = env.reset(seed=seed)
    expert.reset(seed)
    names, reached, out = env.status.stage_names, 0, []
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(expert.act(obs, info))
        done = terminated or truncated
        while reached < env.status.stage:
            out.append((names[reached], float(env.data.time), env.render_frame(size)))
            reached += 1
    env.close()
    return out


def captioned(frame: np.ndarray, text: str) -> Image.Image:
    image = Image.fromarray(frame)
    ImageDraw.Draw(image).rectangle([0, 0, 8 + 7 * len(text), 16], fill=(0, 0, 0))
    ImageDraw.Draw(image).text((4, 3), text, fill=(255, 255, 255))
    return image


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", required=True, choices=task_names())
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, required=True, help="the PNG to write")
    parser.add_argument("--height", type=int, default=240, help="each camera's height in pixels (width 4/3 of it)")
    parser.add_argument("--n-exec", type=int, default=15, help="action steps per chunk, as run_task.py's (15)")
    args = parser.parse_args(argv)
    frames = stage_frames(args.task, args.seed, (args.height, args.height * 4 // 3), args.n_exec)
    if not frames:
        print(f"{args.task} seed {args.seed}: no stage reached, nothing written", file=sys.stderr)
        return 1
    rows = [captioned(f, f"{i + 1}. {name}  t = {t:.1f} s") for i, (name, t, f) in enumerate(frames)]
    sheet = Image.new("RGB", (rows[0].width, sum(r.height for r in rows)))
    for i, row in enumerate(rows):
        sheet.paste(row, (0, i * rows[0].height))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(args.out)
    print(f"wrote {args.out}: {len(frames)} stages of {args.task} seed {args.seed}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
