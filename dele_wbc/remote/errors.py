"""The errors of talking to a policy server (all ``RemotePolicyError``, a ``DeleWbcError``)."""

from __future__ import annotations

from ..errors import DeleWbcError


class RemotePolicyError(DeleWbcError):
    """Base class of the errors of a remote policy and its wire format."""


class ServerUnavailableError(RemotePolicyError, ConnectionError):
    """No server answers at the address, the connection was lost, or no reply came in time."""


class ServerReplyError(RemotePolicyError):
    """The server answered a request with an error (its text is the message) or with a reply
    that is not a chunk."""


class CodecError(RemotePolicyError, ValueError):
    """A message is not msgpack, or holds a value the wire format cannot carry."""
