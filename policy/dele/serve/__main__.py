"""``python -m dele.serve``: serve a DELE checkpoint over openpi's websocket protocol."""

from __future__ import annotations

import argparse
import logging
import sys

DESCRIPTION = """Serve a DELE checkpoint over openpi's websocket protocol (msgpack with numpy
arrays; the metadata on connect; each request an observation, each reply
{"actions", "state", "policy_timing", "server_timing"}; GET /healthz). Drive it
with dele_wbc.remote.RemotePolicy("ws://HOST:PORT") or openpi's
WebsocketClientPolicy(host, port). A request may carry a real-time chunking
prefix {"actions": (m, 14), "delay": d} and a seed."""


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m dele.serve", description=DESCRIPTION)
    p.add_argument("--checkpoint", default=None, help="checkpoint folder (default: the committed door checkpoint)")
    p.add_argument("--host", default="127.0.0.1", help="interface to listen on; 0.0.0.0 for every interface")
    p.add_argument("--port", type=int, default=8000, help="port (0: a free one, printed at start)")
    p.add_argument("--device", default="cpu", help="torch device: cpu or cuda")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--steps", type=int, default=None, help="Euler steps per chunk (default: the checkpoint's)")
    p.add_argument("--rtc-beta", type=float, default=1.0, help="real-time chunking: largest guidance weight")
    p.add_argument("--rtc-schedule", default="exp", help="real-time chunking: soft mask (exp, linear, ones, zeros)")
    p.add_argument("--rtc-guidance", default="identity", help="real-time chunking: identity (no backward pass) or vjp")
    p.add_argument(
        "--rtc-execution-horizon", type=int, default=None, help="real-time chunking: s, soft mask ends at H - s"
    )
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    from dele_wbc.errors import ConfigError

    from ..errors import DelePolicyError
    from ..runner import DeleChunkPolicy
    from .server import PolicyServer
    from .service import DeleService

    rtc = {
        "beta": args.rtc_beta,
        "schedule": args.rtc_schedule,
        "guidance": args.rtc_guidance,
        "execution_horizon": args.rtc_execution_horizon,
    }
    try:
        policy = DeleChunkPolicy(args.checkpoint, device=args.device, threads=args.threads, steps=args.steps, rtc=rtc)
    except (DelePolicyError, ConfigError) as exc:
        print(f"python -m dele.serve: {exc}", file=sys.stderr)
        return 2
    server = PolicyServer(DeleService(policy), host=args.host, port=args.port)
    try:
        server.serve_forever()
    except OSError as exc:
        print(f"python -m dele.serve: cannot listen on {args.host}:{args.port}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("python -m dele.serve: stopped", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
