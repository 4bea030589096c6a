"""``PolicyServer``: openpi's websocket policy protocol over asyncio, inference in a worker thread.

Per connection: the server sends the service's metadata (one binary msgpack
message, ``dele_wbc.remote.codec``), then answers each binary request with one
binary reply, the service's dict plus ``server_timing`` (``infer_ms``: from
the request's arrival to its reply being ready; ``prev_total_ms``: the
previous request's whole turn, its send included), as openpi's
``WebsocketPolicyServer`` does. ``GET /healthz`` is answered ``200 OK`` over
plain HTTP.

- A bad request (not msgpack, a text message, a missing or malformed key)
  gets a text message ``"bad request: <the problem>"`` and the connection
  stays open for the next one. An unexpected failure gets the traceback as a
  text message and that connection is closed (code 1011), as openpi does; the
  server keeps serving.
- Inference runs in one worker thread, off the event loop: health checks,
  new connections and other clients' messages are handled while it computes;
  requests of several clients are served in turn.
- A client that disconnects mid-request costs only its reply: the result is
  dropped and the server goes on.

``serve_forever`` blocks (the command line); ``start`` runs the server in a
background thread and returns once it listens (tests, benchmarks), ``close``
stops it.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import http
import logging
import threading
import time
import traceback
from typing import Any, Protocol

import websockets.asyncio.server as ws_server
import websockets.exceptions
import websockets.frames

from dele_wbc.remote.codec import packb, unpackb
from dele_wbc.remote.errors import CodecError

from ..errors import RequestError

logger = logging.getLogger(__name__)


class Service(Protocol):
    """What the server serves (``service.DeleService``)."""

    metadata: dict[str, Any]

    def new_session(self) -> Any: ...

    def infer(self, message: Any, session: Any) -> dict[str, Any]: ...


def _health_check(connection: ws_server.ServerConnection, request: ws_server.Request) -> Any:
    if request.path == "/healthz":
        return connection.respond(http.HTTPStatus.OK, "OK\n")
    return None  # a websocket handshake


class PolicyServer:
    """A ``Service`` on ``ws://host:port``; see the module docstring.

    Args:
        service: answers the requests.
        host: the interface to listen on (``"0.0.0.0"``: every interface).
        port: the port (0: a free one, read back from ``port`` once started).
    """

    def __init__(self, service: Service, host: str = "127.0.0.1", port: int = 8000) -> None:
        self.service = service
        self.host = host
        self.port = int(port)
        self._executor = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="dele-infer")
        self._thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Future | None = None

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host
        return f"ws://{host}:{self.port}"

    # -- running --

    async def run(self, ready: threading.Event | None = None) -> None:
        """Serve until ``close`` (or the task is cancelled)."""
        self._loop = asyncio.get_running_loop()
        self._stop = self._loop.create_future()
        async with ws_server.serve(
            self._handle, self.host, self.port, compression=None, max_size=None, process_request=_health_check
        ) as server:
            self.port = server.sockets[0].getsockname()[1]
            logger.info("serving %s on %s", self.service.metadata.get("policy"), self.url)
            if ready is not None:
                ready.set()
            await self._stop

    def serve_forever(self) -> None:
        """Serve in this thread until interrupted."""
        try:
            asyncio.run(self.run())
        finally:
            self._executor.shutdown(wait=False, cancel_futures=True)

    def start(self, timeout: float = 30.0) -> PolicyServer:
        """Serve from a background thread; return once listening.

        Raises:
            OSError: the port cannot be bound (the error of the server's thread).
        """
        ready, failure = threading.Event(), []

        def main() -> None:
            try:
                asyncio.run(self.run(ready))
            except BaseException as exc:  # reported to start's caller
                failure.append(exc)
                ready.set()

        self._thread = threading.Thread(target=main, name="dele-serve", daemon=True)
        self._thread.start()
        if not ready.wait(timeout):
            raise TimeoutError(f"the policy server did not start within {timeout} s")
        if failure:
            raise failure[0]
        return self

    def close(self) -> None:
        """Stop a server ``start`` started (its connections are closed)."""
        if self._loop is not None and self._stop is not None and not self._loop.is_closed():
            self._loop.call_soon_threadsafe(lambda: self._stop.done() or self._stop.set_result(None))
        if self._thread is not None:
            self._thread.join(timeout=10.0)
        self._executor.shutdown(wait=False, cancel_futures=True)

    def __enter__(self) -> PolicyServer:
        return self.start() if self._thread is None else self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- one connection --

    async def _handle(self, websocket: ws_server.ServerConnection) -> None:
        peer = websocket.remote_address
        logger.info("connection from %s opened", peer)
        session = self.service.new_session()
        loop = asyncio.get_running_loop()
        prev_total_ms = None
        try:
            await websocket.send(packb(self.service.metadata))
            while True:
                message = await websocket.recv()
                start = time.perf_counter()
                try:
                    if isinstance(message, str):
                        raise RequestError("a request is a binary msgpack message, got a text message")
                    reply = await loop.run_in_executor(self._executor, self.service.infer, unpackb(message), session)
                except (RequestError, CodecError) as exc:
                    logger.info("bad request from %s: %s", peer, exc)
                    await websocket.send(f"bad request: {exc}")
                    continue
                reply["server_timing"] = {"infer_ms": (time.perf_counter() - start) * 1e3}
                if prev_total_ms is not None:
                    reply["server_timing"]["prev_total_ms"] = prev_total_ms
                await websocket.send(packb(reply))
                prev_total_ms = (time.perf_counter() - start) * 1e3
        except websockets.exceptions.ConnectionClosed:
            logger.info("connection from %s closed", peer)
        except Exception:
            logger.exception("request from %s failed", peer)
            try:
                await websocket.send(traceback.format_exc())
                await websocket.close(
                    code=websockets.frames.CloseCode.INTERNAL_ERROR,
                    reason="internal server error; traceback in the previous message",
                )
            except websockets.exceptions.ConnectionClosed:
                pass
