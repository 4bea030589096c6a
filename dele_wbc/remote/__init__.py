"""A policy behind a server: openpi's websocket protocol, client side (no torch).

- ``codec``: msgpack with numpy arrays, the protocol's wire format (the server
  in ``dele.serve`` uses the same module).
- ``client``: ``RemotePolicy("ws://HOST:PORT")``, a ``ChunkPolicy`` (and
  ``PrefixChunkPolicy``) for any server of the protocol; ``server_healthy``.
- ``errors``: ``RemotePolicyError`` and its kinds.
"""

from .client import RemotePolicy, server_healthy
from .codec import packb, unpackb
from .errors import CodecError, RemotePolicyError, ServerReplyError, ServerUnavailableError

__all__ = [
    "CodecError",
    "RemotePolicy",
    "RemotePolicyError",
    "ServerReplyError",
    "ServerUnavailableError",
    "packb",
    "server_healthy",
    "unpackb",
]
