"""Read a ``dele.collect`` dataset with LeRobot's own reader and compare it with this project's.

LeRobot's reader (``lerobot-dataset`` on PyPI, imported as ``ledataset``) needs a torch
and a torchcodec of its own, so it runs in a scratch environment, not this project's::

    python3.11 -m venv /tmp/lerobot && /tmp/lerobot/bin/pip install lerobot-dataset==0.4.4 torchcodec torch torchvision
    apt-get install ffmpeg        # torchcodec loads the system's FFmpeg libraries
    /tmp/lerobot/bin/python examples/check_lerobot_reader.py DATASET --project-python .venv/bin/python

It prints the features LeRobot sees, an item's shapes (with and without a chunk of
``delta_timestamps`` over ``action``), whether every frame of episode 0's three views
decodes identical to this project's reader and the per-frame actions agree, and what
LeRobot's ``get_video_info`` makes of the streams. Exit status 0 when they agree.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

VIEWS = ("observation.images.head", "observation.images.left_wrist", "observation.images.right_wrist")
OURS = """
import sys, numpy as np
from dele.lerobot_v3 import LeRobotV3Dataset
ds = LeRobotV3Dataset(sys.argv[1]); e = ds.episode(0)
keys = {k: e[k] for k in sys.argv[3:]}
np.savez(sys.argv[2], length=ds.episodes[0].length, **{k.replace(".", "__"): v for k, v in keys.items()})
"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--project-python", required=True, help="this project's python (its reader runs there)")
    args = parser.parse_args()
    from ledataset.datasets import video_utils
    from ledataset.datasets.lerobot_dataset import LeRobotDataset

    root = args.dataset.resolve()
    ds = LeRobotDataset("local/dataset", root=root)
    print(f"LeRobot reads {ds.num_episodes} episodes, {ds.num_frames} frames at {ds.fps} fps; features:")
    for key, f in ds.features.items():
        print(f"  {key:34s} {f['dtype']:8s} {tuple(f['shape'])}")
    item = ds[min(10, ds.num_frames - 1)]
    print("an item:", {k: tuple(item[k].shape) for k in ("action", "action_chunk", "action_chunk_is_pad", VIEWS[0])})
    chunked = LeRobotDataset("local/dataset", root=root, delta_timestamps={"action": [i / ds.fps for i in range(60)]})
    got = chunked[min(10, ds.num_frames - 1)]
    print("delta_timestamps over action:", {k: tuple(got[k].shape) for k in ("action", "action_is_pad")})

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "ours.npz"
        keys = [*VIEWS, "action", "action_chunk"]
        subprocess.run([args.project_python, "-c", OURS, str(root), str(out), *keys], check=True)
        ours = dict(np.load(out))
    n = int(ours["length"])
    frames_same = all(
        np.array_equal(
            (ds[t][view].numpy().transpose(1, 2, 0) * 255).round().astype(np.uint8), ours[view.replace(".", "__")][t]
        )
        for view in VIEWS
        for t in range(n)
    )
    actions_same = all(np.array_equal(ds[t]["action"].numpy(), ours["action"][t]) for t in range(n))
    first_step = np.array_equal(ours["action"], ours["action_chunk"][:, 0])
    print(f"episode 0, {n} frames x {len(VIEWS)} views decode identical to dele's reader: {frames_same}")
    print(f"LeRobot's per-frame action equals dele's: {actions_same}; it is the label chunk's first step: {first_step}")
    video = root / "videos" / VIEWS[0] / "chunk-000" / "file-000.mp4"
    try:
        print("get_video_info:", video_utils.get_video_info(video))
    except Exception as exc:  # LeRobot's own limits, reported, not ours to fix
        print(f"get_video_info: {type(exc).__name__}: {exc}")
    info = json.loads((root / "meta" / "info.json").read_text())
    print("info.json video.pix_fmt:", info["features"][VIEWS[0]]["info"]["video.pix_fmt"])
    return 0 if frames_same and actions_same and first_step else 1


if __name__ == "__main__":
    sys.exit(main())
