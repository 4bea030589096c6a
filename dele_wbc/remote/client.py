"""``RemotePolicy``: a ``ChunkPolicy`` whose chunks come from a policy server over a websocket.

The protocol is openpi's (``openpi_client.websocket_client_policy``): on connect the
server sends one message, its metadata (a map); then each request is one binary
message, an observation map, answered by one binary message, a map with ``actions``
(H, 14) and the server's timings (``codec``: msgpack with numpy arrays). An error
comes back as a text message naming the problem.

``act(obs)`` sends the observation (the keys in ``keys``, all by default) and returns
the reply's chunk: an ``ActionChunk`` that passed strict validation, or the raw array
when it does not validate (the environment then rejects it, holds and records the
fault, as for an in-process policy). ``act_with_prefix`` adds ``prefix``, a map
``{"actions": (m, 14), "delay": d}``, when the server's metadata says
``accepts_prefix``, and sets the chunk's first ``d`` rows to the prefix's.
``reset(seed)`` sends ``seed`` with the next request when the metadata says
``accepts_seed`` (the server then seeds its sampler for this connection, so a trial
gives the chunks of an in-process policy reset with the same seed).

The calls are synchronous: ``act`` blocks until the reply (or ``timeout``).
No torch: this module needs ``websockets`` and ``msgpack`` only.

Errors: ``ServerUnavailableError`` (no server, connection lost, no reply in time),
``ServerReplyError`` (an error reply, or a reply without a valid ``actions`` array),
``ConfigError`` (a URL that is not ``ws://`` or ``wss://``, an observation without a key of ``keys``).
"""

from __future__ import annotations

import http.client
import time
import urllib.parse
from typing import Any

import numpy as np
import websockets.exceptions
import websockets.sync.client

from ..actions import ActionChunk, ActionSpec, ChunkPrefix, chunk_or_raw
from ..errors import ConfigError
from .codec import packb, unpackb
from .errors import ServerReplyError, ServerUnavailableError


def _check_url(url: str) -> urllib.parse.SplitResult:
    parts = urllib.parse.urlsplit(url) if isinstance(url, str) else None
    if parts is None or parts.scheme not in ("ws", "wss") or not parts.hostname:
        raise ConfigError(f"a policy server's address is ws://HOST:PORT or wss://HOST:PORT, got {url!r}")
    return parts


def server_healthy(url: str, timeout: float = 2.0) -> bool:
    """True when ``GET /healthz`` on the server at ``url`` (ws://HOST:PORT) answers 200."""
    parts = _check_url(url)
    conn_type = http.client.HTTPSConnection if parts.scheme == "wss" else http.client.HTTPConnection
    conn = conn_type(parts.hostname, parts.port, timeout=timeout)
    try:
        conn.request("GET", "/healthz")
        return conn.getresponse().status == 200
    except OSError:
        return False
    finally:
        conn.close()


class RemotePolicy:
    """A policy server of openpi's websocket protocol as a ``ChunkPolicy``; see the module docstring.

    Args:
        url: ``ws://HOST:PORT``.
        name: label for tables and records (default ``remote[<the server's policy name or url>]``).
        keys: the observation keys sent with each request (None: all of them).
        open_timeout: seconds to wait for the connection and the metadata.
        timeout: seconds to wait for a reply (None: no limit).
        api_key: sent as ``Authorization: Api-Key <key>``, as openpi's client does.
        spec: the ``ActionSpec`` the chunks are validated against.

    Attributes:
        metadata: what the server sent on connect.
        last_reply: the last reply without its ``actions`` (the timings, say).
        faults: replies whose chunk failed validation.

    Raises:
        ServerUnavailableError: no server answers at ``url``.
        ConfigError: ``url`` is not a websocket address.
    """

    privileged = False

    def __init__(
        self,
        url: str,
        *,
        name: str | None = None,
        keys: tuple[str, ...] | None = None,
        open_timeout: float = 10.0,
        timeout: float | None = 120.0,
        api_key: str | None = None,
        spec: ActionSpec | None = None,
    ) -> None:
        _check_url(url)
        self.url = url
        self.keys = None if keys is None else tuple(keys)
        self.timeout = timeout
        self.spec = ActionSpec() if spec is None else spec
        self.faults = 0
        self.last_reply: dict[str, Any] = {}
        headers = {"Authorization": f"Api-Key {api_key}"} if api_key else None
        try:
            self._ws = websockets.sync.client.connect(
                url,
                compression=None,
                max_size=None,
                open_timeout=open_timeout,
                additional_headers=headers,
                legacy=True,  # a connection that outlives the call, as openpi's client keeps
            )
        except (OSError, TimeoutError, websockets.exceptions.WebSocketException) as exc:
            raise ServerUnavailableError(f"no policy server at {url} ({type(exc).__name__}: {exc})") from exc
        metadata = self._receive(open_timeout)
        if not isinstance(metadata, dict):
            self.close()
            raise ServerReplyError(f"the server at {url} sent {type(metadata).__name__} as its metadata, not a map")
        self.metadata = metadata
        self.name = name or f"remote[{metadata.get('policy', url)}]"
        self._seed: int | None = None

    # -- ChunkPolicy --

    def reset(self, seed: int) -> None:
        """Start a trial: ``seed`` goes with the next request (when the server accepts seeds)."""
        self._seed = int(seed)

    def act(self, obs: dict, info: dict | None = None) -> ActionChunk | np.ndarray:
        """The server's chunk for ``obs`` (``info`` is never sent)."""
        return self._validated(self.infer(self._request(obs)))

    def act_with_prefix(self, obs: dict, info: dict | None, prefix: ChunkPrefix) -> ActionChunk | np.ndarray:
        """The server's chunk for ``obs``, told ``prefix``; its first ``prefix.delay`` rows are the
        prefix's, limited to the bounds (``ChunkPrefix.splice``)."""
        request = self._request(obs)
        if self.metadata.get("accepts_prefix"):
            request["prefix"] = {"actions": np.asarray(prefix.actions), "delay": prefix.delay}
        return self._validated(prefix.splice(self.infer(request), self.spec))

    # -- the protocol --

    def infer(self, request: dict) -> np.ndarray:
        """Send one request; the reply's ``actions`` (H, 14), the rest of it in ``last_reply``.

        Raises:
            ServerUnavailableError: the connection is lost or no reply came within ``timeout``.
            ServerReplyError: the server replied an error, or a reply without an ``actions`` array.
        """
        try:
            self._ws.send(packb(request))
        except websockets.exceptions.ConnectionClosed as exc:
            raise ServerUnavailableError(f"the connection to {self.url} is closed ({exc})") from exc
        start = time.perf_counter()
        reply = self._receive(self.timeout)
        if not isinstance(reply, dict) or "actions" not in reply:
            raise ServerReplyError(f"the server at {self.url} replied {type(reply).__name__} without 'actions'")
        actions = np.asarray(reply.pop("actions"))
        if actions.ndim != 2 or not np.issubdtype(actions.dtype, np.number):
            raise ServerReplyError(f"the server's actions have shape {actions.shape} and dtype {actions.dtype}")
        reply["client_round_trip_ms"] = (time.perf_counter() - start) * 1e3
        self.last_reply = reply
        return actions

    def _receive(self, timeout: float | None) -> Any:
        try:
            message = self._ws.recv(timeout=timeout)
        except TimeoutError as exc:
            self.close()  # the reply may still come: this connection's order is lost
            raise ServerUnavailableError(f"no reply from {self.url} within {timeout} s") from exc
        except websockets.exceptions.ConnectionClosed as exc:
            raise ServerUnavailableError(f"the connection to {self.url} is closed ({exc})") from exc
        if isinstance(message, str):
            raise ServerReplyError(message)
        return unpackb(message)

    def _request(self, obs: dict) -> dict:
        keys = obs.keys() if self.keys is None else self.keys
        missing = [k for k in keys if k not in obs]
        if missing:
            raise ConfigError(f"the observation lacks the keys {missing} this RemotePolicy sends")
        request = {k: obs[k] for k in keys}
        if self._seed is not None and self.metadata.get("accepts_seed"):
            request["seed"] = self._seed
        self._seed = None
        return request

    def _validated(self, actions: np.ndarray) -> ActionChunk | np.ndarray:
        out = chunk_or_raw(actions, self.spec)
        self.faults += not isinstance(out, ActionChunk)
        return out

    # -- lifetime --

    def close(self) -> None:
        """Close the connection (the server keeps serving others)."""
        self._ws.close()

    def __enter__(self) -> RemotePolicy:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
