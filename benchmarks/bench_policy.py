"""DELE-w0.5 inference speed: one action chunk, with and without the condition cache.

One chunk is what ``DeleChunkPolicy.act`` does: the frozen vision encoder on three
96 x 96 views, normalisation, then ``--steps`` Euler steps over H = 60 action tokens.
With the cache the condition stream's keys and values are computed once per chunk;
without it (the baseline) the joint pass runs at every step. Warm (``--warmup`` calls
first), torch on ``--threads`` threads (1, as ``run_door.py`` runs it), median and p90
over ``--calls`` calls each. Prints the encoder's and the model's shares. Uses the
committed door checkpoint, or ``--checkpoint``. Last line:
``policy_chunk_ms median=X p90=Y cache_speedup=Z``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from dele.flow import sample_actions
from dele.inference import VIEWS, DelePolicy, stack_views
from dele.runner import DEFAULT_CHECKPOINT


def _timed(fn, calls: int) -> np.ndarray:
    out = np.empty(calls)
    for i in range(calls):
        t0 = time.perf_counter()
        fn()
        out[i] = 1e3 * (time.perf_counter() - t0)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", default=str(DEFAULT_CHECKPOINT))
    parser.add_argument("--calls", type=int, default=50)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--steps", type=int, default=10, help="Euler steps per chunk")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    policy = DelePolicy.from_checkpoint(args.checkpoint)
    policy.steps = args.steps
    cfg = policy.config
    rng = np.random.default_rng(0)
    images = {v: rng.integers(0, 256, size=(cfg.image_size, cfg.image_size, 3), dtype=np.uint8) for v in VIEWS}
    state = policy.stats.state.mean + policy.stats.state.std * rng.normal(size=cfg.state_dim)
    instruction = "open the door"
    g = torch.Generator()

    def chunk(cache: bool):
        return lambda: policy.predict(images, state, instruction, generator=g.manual_seed(0), cache=cache)

    with torch.inference_mode():
        encode = lambda: policy.vision(stack_views(images, cfg.views))  # noqa: E731
        for _ in range(args.warmup):
            chunk(True)()
            chunk(False)()
        enc = _timed(encode, args.calls)
        cached = _timed(chunk(True), args.calls)
        uncached = _timed(chunk(False), args.calls)
        vision = policy.stats.vision.normalize(encode())
        text, mask = policy.encode_instruction(instruction)
        q = policy.stats.state.normalize(torch.as_tensor(state, dtype=torch.float32)[None])
        model_only = _timed(
            lambda: sample_actions(policy.model, text, mask, vision, q, steps=args.steps, generator=g.manual_seed(0)),
            args.calls,
        )

    def row(name, ms):
        print(f"  {name:<34} {np.median(ms):8.2f} {np.percentile(ms, 90):8.2f}")

    print(
        f"DELE chunk inference: H={cfg.horizon}, {args.steps} Euler steps, {cfg.views} views of "
        f"{cfg.image_size} px, hidden {cfg.hidden}, {args.threads} torch thread(s), {args.calls} calls"
    )
    print(f"  {'stage':<34} {'median':>8} {'p90':>8}   [ms]")
    row("vision encoder (3 views)", enc)
    row("model, condition cache", model_only)
    row("chunk, condition cache", cached)
    row("chunk, recomputed each step (base)", uncached)
    med = float(np.median(cached))
    # Measured apart, the two medians need not sum to the chunk's; the shares are of their sum.
    e, m = float(np.median(enc)), float(np.median(model_only))
    print(f"encoder share {e / (e + m):.0%}, model share {m / (e + m):.0%} (of encoder + model, {e + m:.1f} ms)")
    speedup = float(np.median(uncached) / med)
    print(f"policy_chunk_ms median={med:.2f} p90={np.percentile(cached, 90):.2f} cache_speedup={speedup:.2f}")


if __name__ == "__main__":
    main()
