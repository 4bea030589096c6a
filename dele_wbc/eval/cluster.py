"""Trials as Ray tasks: on a local Ray instance or on a cluster.

``ray=True`` uses the Ray instance this process is connected to, or starts a
local one (all cores, no dashboard) and shuts it down afterwards; ``ray="auto"``
joins the cluster that ``ray start`` made on this machine (or ``RAY_ADDRESS``);
``ray="host:port"`` (or ``"ray://host:port"``, Ray Client) joins that cluster. A
process already connected to Ray (its own ``ray.init``) keeps that connection,
whatever ``ray`` names, and it stays connected afterwards.
Ray is an optional dependency (``pip install "dele-wbc[ray]"``), imported only
here and only when asked for: importing ``dele_wbc`` never imports it.

One Ray task per trial (``num_cpus=1``, no retries: a trial that kills its
worker would kill it again), each :func:`~.worker.ray_trial` on the rollout's
spec, put once in the object store. Ray reuses its worker processes, and each
keeps the rollout's environment and policy across the trials it runs. The
workers get one thread each for BLAS and friends through the job's
``runtime_env`` (when this module starts or joins the instance).

A task whose worker process dies (``WorkerCrashedError``, Ray's out-of-memory
kill, a lost node) is recorded as ``worker_died`` with Ray's reason; a fault of
the stack comes back as a :class:`~.worker.RemoteFault` and is raised here; on
any exit (KeyboardInterrupt included) the unfinished tasks are cancelled, and a
local instance started here is shut down.

A cluster address that does not answer would make ``ray.init`` retry for
minutes, so the address is first probed (a TCP connection, then the HTTP/2
greeting every gRPC server sends), each step bounded by ``timeout_s``; and
whatever the probe saw (a proxy or another gRPC server answers it too),
``ray.init`` itself gets :data:`INIT_TIMEOUT_S`: it runs in a daemon thread, and
one that has not connected by then is given up with a :class:`ConfigError`
naming the address (the thread ends with the process).
"""

from __future__ import annotations

import hashlib
import logging
import os
import socket
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from ..errors import ConfigError
from .spec import RolloutSpec
from .worker import WORKER_ENV, RemoteFault, TrialOutcome, died, ray_trial

__all__ = ["INIT_TIMEOUT_S", "PROBE_TIMEOUT_S", "check_ray_arg", "probe_address", "ray_session", "run_on_ray"]

PROBE_TIMEOUT_S = 5.0
INIT_TIMEOUT_S = 10.0
"""Bound on ``ray.init`` joining a cluster address [s]; a local instance has none."""
_GCS_PORT, _CLIENT_PORT = 6379, 10001  # Ray's defaults: head node's GCS, Ray Client server
# HTTP/2 client preface and an empty SETTINGS frame; a gRPC server answers with its SETTINGS
_H2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + b"\x00\x00\x00\x04\x00\x00\x00\x00\x00"


def import_ray() -> Any:
    """The ``ray`` module, or an ImportError that says how to install it."""
    try:
        import ray
    except ImportError as exc:
        raise ImportError('running trials on Ray needs ray: pip install "dele-wbc[ray]" (ray==2.60.0)') from exc
    return ray


def check_ray_arg(ray: Any) -> bool | str | None:
    """``ray`` as the runner takes it: None/False (no Ray), True (local), or an address string.

    Raises:
        ConfigError: anything else, or an empty address.
    """
    if ray is None or ray is False:
        return None
    if ray is True:
        return True
    if isinstance(ray, str) and ray.strip():
        return ray.strip()
    raise ConfigError(f"ray must be True, 'auto' or a cluster address 'host:port', got {ray!r}")


def _host_port(address: str) -> tuple[str, int]:
    rest, default = address, _GCS_PORT
    if rest.startswith("ray://"):
        rest, default = rest[len("ray://") :], _CLIENT_PORT
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit() or "]" in port:
        host, port = rest, str(default)
    host = host.strip("[]")
    if not host:
        raise ConfigError(f"Ray address {address!r} has no host")
    return host, int(port)


def probe_address(address: str, timeout_s: float = PROBE_TIMEOUT_S) -> None:
    """Check within ``timeout_s`` per step that ``address`` answers like a Ray node (gRPC).

    Raises:
        ConfigError: nothing answers there (refused, unreachable, timed out), or
            something that does not speak HTTP/2 does.
    """
    host, port = _host_port(address)
    try:
        with socket.create_connection((host, port), timeout=timeout_s) as sock:
            if os.environ.get("RAY_USE_TLS", "0").lower() in ("1", "true"):
                return  # a TLS handshake comes first; the TCP answer is all we check
            sock.settimeout(timeout_s)
            sock.sendall(_H2_PREFACE)
            head = sock.recv(9)
    except (OSError, ValueError) as exc:
        raise ConfigError(
            f"Ray address {address!r} does not answer ({type(exc).__name__}: {exc}; waited at most "
            f"{timeout_s:g} s): start the head node with `ray start --head` or pass its address"
        ) from exc
    if len(head) < 9 or head[3] != 0x04:
        raise ConfigError(f"Ray address {address!r} answers, but not as a Ray node (no gRPC greeting)")


def _resolve(ray_mod: Any, address: str) -> str:
    """``"auto"`` -> the local cluster's address (``RAY_ADDRESS``, or what ``ray start`` recorded)."""
    if address != "auto":
        return address
    try:
        from ray._private.services import canonicalize_bootstrap_address_or_die
    except ImportError:  # pragma: no cover - another Ray version: let ray.init resolve it
        return address
    try:
        return canonicalize_bootstrap_address_or_die("auto")
    except ConnectionError as exc:
        raise ConfigError(
            f"ray='auto' found no running Ray cluster on this machine ({exc}); start one with "
            "`ray start --head`, set RAY_ADDRESS, or pass ray=True for a local instance"
        ) from exc


class _NotMainThreadNote(logging.Filter):
    """Drops Ray's note that a driver started off the main thread sets no SIGTERM handler."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "SIGTERM handler is not set" not in record.getMessage()


def _init_within(ray_mod: Any, address: str, timeout_s: float, **kwargs: Any) -> None:
    """``ray.init(address=address, **kwargs)``, given up after ``timeout_s``.

    Raises:
        ConfigError: it raised (what Ray said is in the message), or it had not
            connected after ``timeout_s``.
    """
    outcome: dict[str, BaseException] = {}

    def connect() -> None:
        try:
            ray_mod.init(address=address, **kwargs)
        except BaseException as exc:  # handed to the waiting thread
            outcome["error"] = exc

    note = _NotMainThreadNote()
    logger = logging.getLogger("ray._private.worker")
    logger.addFilter(note)
    try:
        thread = threading.Thread(target=connect, name="dele_wbc-ray-init", daemon=True)
        thread.start()
        thread.join(timeout_s)
    finally:
        logger.removeFilter(note)
    if thread.is_alive():
        raise ConfigError(
            f"Ray address {address!r} answers, but no Ray cluster joined within {timeout_s:g} s: "
            "is it a Ray head node's address (`ray start --head` prints it)?"
        )
    error = outcome.get("error")
    if error is not None:
        first = str(error).strip().splitlines()[0] if str(error).strip() else ""
        raise ConfigError(f"Ray address {address!r}: ray.init failed ({type(error).__name__}: {first})") from error


@contextmanager
def ray_session(
    ray: bool | str, timeout_s: float = PROBE_TIMEOUT_S, init_timeout_s: float = INIT_TIMEOUT_S
) -> Iterator[Any]:
    """The connected ``ray`` module; starts or joins as ``ray`` says, shuts down what it started.

    Raises:
        ImportError: Ray is not installed.
        ConfigError: a cluster address that does not answer, or where no Ray
            cluster joins within ``init_timeout_s``.
    """
    ray_mod = import_ray()
    started = False
    if not ray_mod.is_initialized():
        runtime_env = {"env_vars": dict(WORKER_ENV)}
        if ray is True:
            ray_mod.init(include_dashboard=False, runtime_env=runtime_env, logging_level=logging.WARNING)
            started = True
        else:
            address = _resolve(ray_mod, ray)
            if address != "auto":
                probe_address(address, timeout_s)
            _init_within(ray_mod, address, init_timeout_s, runtime_env=runtime_env, logging_level=logging.WARNING)
            started = True  # the connection, not the cluster: shutdown only disconnects
    try:
        yield ray_mod
    finally:
        if started:
            ray_mod.shutdown()


def _death_types(ray_mod: Any) -> tuple[type, ...]:
    names = ("WorkerCrashedError", "OutOfMemoryError", "NodeDiedError", "LocalRayletDiedError")
    return tuple(getattr(ray_mod.exceptions, n) for n in names if hasattr(ray_mod.exceptions, n))


def run_on_ray(
    spec: RolloutSpec,
    payload: bytes,
    indices: Sequence[int],
    ray: bool | str,
    on_outcome: Callable[[TrialOutcome], None],
    timeout_s: float = PROBE_TIMEOUT_S,
) -> None:
    """Run trials ``indices`` of ``spec`` as Ray tasks; ``on_outcome`` as each finishes.

    Raises:
        ImportError, ConfigError: see :func:`ray_session`.
        the exception of a fault of the stack in a task (its worker's traceback as
        its cause); KeyboardInterrupt. Unfinished tasks are cancelled first.
    """
    key = hashlib.sha1(payload).hexdigest()
    with ray_session(ray, timeout_s) as ray_mod:
        deaths = _death_types(ray_mod)
        task = ray_mod.remote(num_cpus=1, max_retries=0)(ray_trial)
        spec_ref = ray_mod.put(spec)
        refs = {task.remote(key, spec_ref, ix): ix for ix in indices}
        try:
            while refs:
                ready, _ = ray_mod.wait(list(refs), num_returns=1)
                for ref in ready:
                    ix = refs.pop(ref)
                    try:
                        result = ray_mod.get(ref)
                    except deaths as exc:
                        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
                        result = died(spec, ix, f"worker process died: {type(exc).__name__}: {reason}")
                    if isinstance(result, RemoteFault):
                        raise result.exception_here()
                    on_outcome(result)
        finally:
            for ref in refs:
                try:
                    ray_mod.cancel(ref, force=True)
                except Exception:  # already finished or its worker is gone
                    pass
