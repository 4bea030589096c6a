"""Local worker processes: N spawned processes, one trial each at a time.

Built on the standard library's ``multiprocessing`` with the spawn start method
(a forked MuJoCo / EGL / numba process is not safe to use). Each worker receives
the pickled :class:`~.spec.RolloutSpec` once, builds its own environment, policy
and renderer, and then runs the trial indices it is sent, reusing them
(:class:`~.worker.Worker`). It starts with one thread for BLAS, OpenMP, numba and
llvmpipe (:data:`~.worker.WORKER_ENV`).

Not ``concurrent.futures.ProcessPoolExecutor`` and not ``multiprocessing.Pool``:
when a worker dies the first marks the whole pool broken and fails every pending
trial without saying which one killed it, and the second loses the dead worker's
task and waits for it forever. Here the parent knows which trial each worker
runs, so a worker that dies (killed by the kernel, ``os._exit`` in a policy)
ends exactly that trial as ``worker_died`` with its exit status and the progress
it last reported (:func:`~.worker.died`); a new worker takes the remaining trials.

Messages, over one duplex pipe per worker: the worker says ``("ready",)`` once it
has the spec (one that dies before cannot run anything: :class:`RolloutError`);
the parent sends a trial index (or None: stop); the worker answers ``("chunk", i,
n, sim_time, stage)`` at most five times a second and at each change of stage
(progress), then ``("done", outcome)``, or ``("fault",
RemoteFault)`` for an exception of the stack, which the parent raises again
after stopping every worker.

No orphans: workers ignore SIGINT (a terminal's Ctrl-C reaches the whole process
group; the parent alone decides) and the parent terminates them on any exit from
:func:`run_pool`, a KeyboardInterrupt included; a worker whose parent is gone
finds its pipe closed at its next message and exits; and they are daemonic, so
the interpreter's exit terminates any still running.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import signal
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from ..errors import RolloutError
from .protocol import ChunkCallback
from .spec import RolloutSpec
from .worker import WORKER_ENV, RemoteFault, TrialOutcome, Worker, died, throttled

__all__ = ["run_pool", "usable_cores"]

STOP_TIMEOUT_S = 5.0  # a worker told to stop gets this long to close its environment


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity; ``os.cpu_count()`` where the
    platform has none): the command lines' default number of local workers."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        return os.cpu_count() or 1


def _worker_main(conn: Connection, payload: bytes) -> None:
    """A worker process: serve trials, then exit without the interpreter's teardown.

    Everything it made is closed by then; tearing down MuJoCo, numba and the rest
    module by module would only keep the caller waiting.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _serve(conn, payload)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(0)


def _serve(conn: Connection, payload: bytes) -> None:
    """Build from the spec, run the trials it is sent, until told to stop or orphaned."""
    worker = None
    try:
        try:
            worker = Worker(pickle.loads(payload))
        except Exception as exc:
            conn.send(("fault", RemoteFault.capture(exc, None)))
            return
        conn.send(("ready",))
        on_chunk = throttled(conn.send)
        while True:
            episode_ix = conn.recv()
            if episode_ix is None:
                return
            try:
                outcome = worker.run(episode_ix, on_chunk=on_chunk)
            except Exception as exc:
                conn.send(("fault", RemoteFault.capture(exc, episode_ix)))
                return
            conn.send(("done", outcome))
    except (EOFError, OSError):
        return  # the parent is gone: nobody to report to
    finally:
        if worker is not None:
            worker.close()


@dataclass
class _Proc:
    process: Any  # multiprocessing.Process of the spawn context
    conn: Connection
    episode_ix: int | None = None
    since: float = 0.0
    ready: bool = False  # it started: unpickled the spec
    heard: tuple[int, float, int] | None = None  # the running trial's last progress message


@contextmanager
def _child_start_settings() -> Iterator[None]:
    """While workers start: their thread settings in the environment they inherit, and
    SIGINT ignored, so that they start ignoring it (Python then installs no handler)."""
    saved = {k: os.environ.get(k) for k in WORKER_ENV}
    os.environ.update(WORKER_ENV)
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: the workers' own SIG_IGN covers it
        previous = None
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _spawn(ctx: Any, payload: bytes) -> _Proc:
    parent, child = ctx.Pipe(duplex=True)
    with _child_start_settings():
        process = ctx.Process(target=_worker_main, args=(child, payload), daemon=True, name="dele_wbc-eval")
        process.start()
    child.close()
    return _Proc(process, parent)


def _exit_reason(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"worker process died: killed by {signal.Signals(-code).name}"
        except ValueError:
            pass
    return f"worker process died: exit code {code}"


def _drain(proc: _Proc, on_chunk: ChunkCallback | None) -> TrialOutcome | None:
    """Read what the worker sent: progress goes to ``on_chunk``; returns the outcome once it came."""
    while proc.conn.poll():
        try:
            message = proc.conn.recv()
        except (EOFError, OSError):
            return None  # it died; the caller looks at the process
        kind = message[0]
        if kind == "ready":
            proc.ready = True
        elif kind == "chunk":
            proc.heard = tuple(message[2:5])
            if on_chunk is not None:
                on_chunk(*message[1:])
        elif kind == "done":
            return message[1]
        elif kind == "fault":
            raise message[1].exception_here()
    return None


def _stop(procs: Sequence[_Proc], graceful: bool) -> None:
    for p in procs:
        if graceful and p.process.is_alive():
            try:
                p.conn.send(None)
            except OSError:
                pass
        else:
            p.process.terminate()
    deadline = time.monotonic() + (STOP_TIMEOUT_S if graceful else 1.0)
    for p in procs:
        p.process.join(max(0.0, deadline - time.monotonic()))
        if p.process.is_alive():
            p.process.kill()
            p.process.join()
        p.conn.close()


def run_pool(
    spec: RolloutSpec,
    payload: bytes,
    indices: Sequence[int],
    workers: int,
    on_outcome: Callable[[TrialOutcome], None],
    on_chunk: ChunkCallback | None = None,
) -> None:
    """Run trials ``indices`` of ``spec`` on ``workers`` spawned processes.

    Args:
        payload: ``pickle.dumps(spec)`` (:func:`~.spec.check_picklable`).
        on_outcome: called in this process with each finished trial, in the order they finish.
        on_chunk: progress of running trials.

    Raises:
        RolloutError: a worker process died before it started.
        the exception of a fault of the stack in a worker (with the worker's traceback
        as its cause); KeyboardInterrupt. Every worker is stopped before it propagates.
    """
    ctx = mp.get_context("spawn")
    pending = deque(indices)
    procs: list[_Proc] = []
    graceful = False
    try:
        procs = [_spawn(ctx, payload) for _ in range(min(workers, len(pending)))]
        while True:
            for p in procs:
                if p.episode_ix is None and pending:
                    try:
                        p.conn.send(pending[0])
                    except OSError:
                        continue  # died while idle: found below, replaced
                    p.episode_ix, p.since, p.heard = pending.popleft(), time.monotonic(), None
            busy = [p for p in procs if p.episode_ix is not None]
            if busy:
                wait([p.conn for p in busy] + [p.process.sentinel for p in busy])
            elif not pending:
                break
            else:  # every idle worker refused its trial: they are exiting; replaced below
                wait([p.process.sentinel for p in procs], timeout=STOP_TIMEOUT_S)
            for k, p in enumerate(procs):
                if p.episode_ix is not None:
                    outcome = _drain(p, on_chunk)
                    if outcome is not None:
                        p.episode_ix = None
                        on_outcome(outcome)
                        continue
                    if p.process.is_alive():
                        continue
                    p.process.join()
                    if not p.ready:
                        raise RolloutError(
                            f"a worker process exited before it started ({_exit_reason(p.process.exitcode)}; "
                            "its error is above): a script that starts workers needs "
                            "`if __name__ == '__main__':` around its main code"
                        )
                    ix, wall = p.episode_ix, time.monotonic() - p.since
                    p.episode_ix = None
                    on_outcome(died(spec, ix, _exit_reason(p.process.exitcode), wall, p.heard))
                if not p.process.is_alive() and pending:
                    p.process.join()
                    p.conn.close()
                    procs[k] = _spawn(ctx, payload)
        graceful = True
    finally:
        _stop(procs, graceful)
