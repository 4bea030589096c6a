"""How much of the next motion the vision tokens carry: a ridge probe, last map against finer maps.

    python benchmarks/probe_vision_tokens.py TRAIN_CACHE TEST_CACHE [--train 4000] [--test 2000]

Both caches must hold ``efficientnet-lite0-ms`` tokens (2368 channels: the
network's last map, 1280, then its finer maps, ``dele.encoders``). Per frame
the features are the head and right-wrist views' tokens and q; the target is
the right hand's translation over the label's first 15 steps (the part a
chunk executes), frames whose 15 steps are all real. Kernel ridge regression,
the features standardised on the training frames, fitted on one cache and
scored on the other (another collection: other doors). It prints, per
channel set and ridge weight, R^2 and the RMS error in mm for x, y, z; the
last-map rows are the baseline. A linear probe says what is easy to read
from the tokens, not what the policy can learn from them.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
from dele.data import FeatureCache  # noqa: E402

HEAD_AND_RIGHT_WRIST = list(range(0, 9)) + list(range(18, 27))
CHANNELS = {"last map (1280)": slice(0, 1280), "all (2368)": slice(0, 2368), "finer maps (1088)": slice(1280, 2368)}
RIGHT_HAND_XYZ = slice(7, 10)
STEPS = 15


def frames(path: str, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vision tokens, state, target) of up to ``n`` frames drawn from a cache."""
    cache = FeatureCache.load(path)
    if cache.vision.shape[-1] != 2368:
        raise SystemExit(f"{path}: {cache.vision.shape[-1]} channels, the probe needs efficientnet-lite0-ms (2368)")
    ok = np.flatnonzero(cache.action_mask[:, :STEPS].all(1))
    pick = np.sort(np.random.default_rng(seed).choice(ok, min(n, len(ok)), replace=False))
    target = cache.actions[pick][:, :STEPS, RIGHT_HAND_XYZ].sum(1).astype(np.float64)
    return cache.vision[pick][:, HEAD_AND_RIGHT_WRIST], cache.state[pick], target


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("train")
    parser.add_argument("test")
    parser.add_argument("--train-frames", type=int, default=4000)
    parser.add_argument("--test-frames", type=int, default=2000)
    args = parser.parse_args(argv)
    vis_a, q_a, y_a = frames(args.train, args.train_frames, 0)
    vis_b, q_b, y_b = frames(args.test, args.test_frames, 1)
    q_mu, q_sd = q_a.mean(0), q_a.std(0) + 1e-6
    print(f"{len(y_a)} training frames, {len(y_b)} test frames; target: right hand's {STEPS}-step translation")
    print(f"{'channels':18s} {'ridge':>7s}  {'R2 x, y, z':22s} {'RMS error x, y, z [mm]':24s}")
    for name, channels in CHANNELS.items():
        t0 = time.perf_counter()
        a = vis_a[..., channels].reshape(len(y_a), -1).astype(np.float32)
        b = vis_b[..., channels].reshape(len(y_b), -1).astype(np.float32)
        mu, sd = a.mean(0), a.std(0) + 1e-3
        # q weighs as much as about 900 vision channels: one number per joint among tens of thousands
        a = np.hstack([(a - mu) / sd, 30 * (q_a - q_mu) / q_sd])
        b = np.hstack([(b - mu) / sd, 30 * (q_b - q_mu) / q_sd])
        gram, cross, mean = a @ a.T, b @ a.T, y_a.mean(0)
        for ridge in (1e3, 1e4, 1e5):
            coef = np.linalg.solve(gram + ridge * np.eye(len(y_a)), y_a - mean)
            pred = cross @ coef + mean
            r2 = 1 - ((pred - y_b) ** 2).sum(0) / ((y_b - y_b.mean(0)) ** 2).sum(0)
            rms = 1000 * np.sqrt(((pred - y_b) ** 2).mean(0))
            r2s, rmss = ", ".join(f"{v:.3f}" for v in r2), ", ".join(f"{v:.1f}" for v in rms)
            print(f"{name:18s} {ridge:7.0e}  {r2s:22s} {rmss:24s}")
        print(f"  ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
