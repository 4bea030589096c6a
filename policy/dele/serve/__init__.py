"""The DELE policy behind openpi's websocket protocol: ``python -m dele.serve --checkpoint CKPT --port 8000``.

- ``request``: what a request holds (views, q_t, instruction, an optional
  real-time chunking prefix and seed), checked key by key.
- ``service``: ``DeleService``, a ``DeleChunkPolicy`` with one sampler per connection.
- ``server``: ``PolicyServer``, the websocket server (metadata on connect,
  ``/healthz``, inference in a worker thread, error replies that name the problem).
- ``overhead``: ``round_trip_overhead``, the server's round trip on the loopback
  beside in-process inference.

Any client of the protocol drives it: ``dele_wbc.remote.RemotePolicy`` (a
``ChunkPolicy``) or openpi's ``openpi_client.websocket_client_policy.WebsocketClientPolicy``.
The names below load their module on first use.
"""

import importlib

_HOMES = {
    "DeleService": "service",
    "PolicyServer": "server",
    "RoundTrip": "overhead",
    "ServeRequest": "request",
    "parse_request": "request",
    "round_trip_overhead": "overhead",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(f".{_HOMES[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
