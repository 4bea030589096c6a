"""``python -m dele.lerobot_v3 info DATA`` and ``python -m dele.lerobot_v3 features DATA --out CACHE``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..config import add_overrides_argument, named_config, parse_overrides
from ..errors import DatasetError, EncoderError, PolicyConfigError
from . import __doc__ as PACKAGE_DOC
from .features import feature_cache
from .reader import LeRobotV3Dataset


def _summary(ds: LeRobotV3Dataset) -> str:
    ok = len(ds.episode_indices(True))
    size = sum(p.stat().st_size for p in ds.root.rglob("*") if p.is_file())
    lines = [
        f"{ds.root}: LeRobot {ds.info['codebase_version']}, {len(ds)} episodes ({ok} successful), "
        f"{ds.info['total_frames']} frames at {ds.fps} fps, {size / 2**20:.1f} MB",
        f"tasks: {list(ds.tasks)}",
        f"cameras: {list(ds.video_keys)}",
    ]
    for e in ds.episodes:
        extra = ", ".join(f"{k} {v}" for k, v in e.extra.items())
        lines.append(f"  episode {e.episode_index}: {e.length} frames, {extra}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dele.lerobot_v3", description=PACKAGE_DOC.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p_info = sub.add_parser("info", help="print a dataset's episodes")
    p_info.add_argument("data", type=Path)
    p_feat = sub.add_parser("features", help="encode a dataset's frames into the feature cache dele.train reads")
    p_feat.add_argument("data", type=Path)
    p_feat.add_argument("--out", type=Path, required=True, help="the feature cache folder")
    p_feat.add_argument("--stride", type=int, default=1, help="keep every S-th frame (a divisor of H; default 1)")
    p_feat.add_argument("--all-episodes", action="store_true", help="failed episodes too")
    p_feat.add_argument("--config", default="small", help="named model config (default: small)")
    add_overrides_argument(p_feat, "--set vision_encoder=efficientnet-lite0 --set vision_dim=1280 (the last map alone)")
    p_feat.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    args = parser.parse_args(argv)
    try:
        ds = LeRobotV3Dataset(args.data)
        if args.command == "info":
            print(_summary(ds))
            return 0
        import torch

        torch.set_num_threads(args.threads)
        cfg = named_config(args.config, **parse_overrides(args.set))
        cache = feature_cache(ds, cfg, stride=args.stride, success_only=not args.all_episodes)
        cache.save(args.out)
        print(f"wrote {args.out}: {len(cache)} frames of {len(set(cache.episode_index.tolist()))} episodes")
        return 0
    except (DatasetError, PolicyConfigError, EncoderError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
