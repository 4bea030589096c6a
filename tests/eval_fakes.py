"""Small deterministic fakes for the evaluation's tests: an environment, policies, an observer.

A module of its own (not a test module) so that worker processes can import it:
spawned processes get the parent's ``sys.path`` (pytest puts ``tests/`` on it),
Ray workers get ``tests/`` through ``PYTHONPATH`` in the job's runtime_env
(:func:`ray_runtime_env`).
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np

from dele_wbc.actions import ActionChunk
from dele_wbc.errors import ActionError

BUDGET = 6.0  # sim seconds; one chunk = 1 s
STAGE_NAMES = ("touch", "grasp", "turn", "open")

# seed % 4 -> (stage after each chunk, ending at the last chunk)
SCHEDULES = {
    0: ([1, 2, 3, 3, 4], "success"),
    1: ([1, 2, 2, 2, 2, 2], "budget"),
    2: ([1, 1], "unsafe"),
    3: ([0, 0, 0, 0, 0, 0], "budget"),
}
HIGHEST = {0: 4, 1: 2, 2: 1, 3: 0}
N_CHUNKS = {s: len(v[0]) for s, v in SCHEDULES.items()}


def controller_ms(seed, k):
    return 2.0 + seed + 0.1 * k


def retiming_ms(seed, k):
    return 0.5 * (k % 3) + 0.01 * seed


class FakeEnv:
    """Follows the schedule of its seed; holds on a chunk it cannot use (or raises, if strict).

    ``names``: "attr" gives it a ``stage_names`` attribute, "info" reports them in
    ``info["stage_names"]``, None reports none.
    """

    def __init__(self, seed=None, strict=False, num_stages=4, frame_shape=(33, 47, 3), names="attr"):
        self.seed = seed
        self.strict = strict
        self.num_stages = num_stages
        self.frame_shape = frame_shape
        self.names = names
        if names == "attr":
            self.stage_names = STAGE_NAMES[:num_stages]
        self.closed = False
        self.reset_seeds = []

    def _info(self):
        stages, end = SCHEDULES[self.seed % 4]
        stage = stages[self.k - 1] if self.k else 0
        last = self.k == len(stages)
        info = {
            "stage": stage,
            "success": last and end == "success",
            "unsafe": last and end == "unsafe",
            "unsafe_reason": "robot struck the frame: elbow" if last and end == "unsafe" else None,
            "completion_time": self.t - 0.5 if last and end == "success" else None,
            "sim_time": self.t,
            "num_stages": self.num_stages,
            "door_angle": 0.1 * self.k,  # privileged
        }
        if self.names == "info":
            info["stage_names"] = STAGE_NAMES[: self.num_stages]
        return info

    def reset(self, *, seed):
        self.seed = seed
        self.reset_seeds.append(seed)
        self.k = 0
        self.t = 0.0
        return {"image": np.zeros(2), "k": 0}, self._info()

    def step(self, chunk):
        self.t += 1.0
        try:
            if not isinstance(chunk, ActionChunk):
                chunk = ActionChunk.from_array(chunk)
            held = False
        except ActionError:
            if self.strict:
                raise
            held = True
        if held:
            info = self._info()
            info.update(success=False, unsafe=False, unsafe_reason=None, completion_time=None)
            terminated, truncated = False, self.t >= BUDGET
        else:
            self.k += 1
            info = self._info()
            terminated = info["success"] or info["unsafe"]
            truncated = not terminated and self.t >= BUDGET
        info["held"] = held
        info["fault"] = "rejected chunk, holding" if held else None  # as DoorEnv says it
        info["latency"] = {
            "controller_ms": controller_ms(self.seed, self.k),
            "retiming_ms": retiming_ms(self.seed, self.k),
            "physics_ms": 7.0,
        }
        reward = 1.0 if info["stage"] > 0 else 0.0
        return {"image": np.zeros(2), "k": self.k}, reward, terminated, truncated, info

    def render_frame(self):
        frame = np.zeros(self.frame_shape, dtype=np.uint8)
        frame[..., 0] = min(255, 40 * self.k)
        frame[..., 1] = (7 * (self.seed or 0)) % 256
        return frame

    def close(self):
        self.closed = True


class FakeFactory:
    """``env_factory(seed)``: a new FakeEnv per trial, remembered (picklable)."""

    def __init__(self, **kwargs):
        self.kwargs = kwargs
        self.envs = []

    def __call__(self, seed):
        env = FakeEnv(seed, **self.kwargs)
        self.envs.append(env)
        return env


def fake_env(**kwargs):
    """An unseeded FakeEnv (a worker builds it once and resets it per trial)."""
    return FakeEnv(**kwargs)


class Policy:
    """A chunk policy with scripted failures.

    Args:
        fail_at: {seed: chunk index at which act raises}.
        fail_reset: seeds on which reset raises.
        exit_at: {seed: exit code or "SIGKILL"}: act ends the process abruptly at its
            first chunk; ``{seed: (code, k)}`` at chunk k.
        interrupt_at: seeds on which act raises KeyboardInterrupt (Ctrl-C in a serial run).
        delay: seconds act sleeps (a trial long enough to interrupt).
        pid_dir: reset writes a file named after the process id there.
    """

    def __init__(
        self,
        name="fake",
        privileged=False,
        output=None,
        fail_at=None,
        fail_reset=(),
        exit_at=None,
        delay=0.0,
        pid_dir=None,
        interrupt_at=(),
    ):
        self.name = name
        self.privileged = privileged
        self.output = output
        self.fail_at = fail_at or {}
        self.fail_reset = fail_reset
        self.exit_at = exit_at or {}
        self.delay = delay
        self.pid_dir = pid_dir
        self.interrupt_at = interrupt_at
        self.seeds = []
        self.infos = []

    def reset(self, seed):
        self.seeds.append(seed)
        self.n = 0
        if self.pid_dir is not None:
            Path(self.pid_dir, str(os.getpid())).touch()
        if seed in self.fail_reset:
            raise RuntimeError("no checkpoint")

    def act(self, obs, info):
        self.infos.append(info)
        seed = self.seeds[-1]
        if seed in self.interrupt_at:
            raise KeyboardInterrupt
        exit_spec = self.exit_at.get(seed)
        code, at = exit_spec if isinstance(exit_spec, tuple) else (exit_spec, 0)
        if exit_spec is not None and self.n == at:
            if code == "SIGKILL":
                os.kill(os.getpid(), signal.SIGKILL)  # what the kernel's OOM killer does
            os._exit(code)
        if self.fail_at.get(seed) == self.n:
            raise ValueError("shape mismatch in the action head")
        if self.delay:
            time.sleep(self.delay)
        self.n += 1
        if self.output is not None:
            return self.output
        return np.zeros((60, 14))


class Broken(FakeEnv):
    """An environment whose physics fails: a fault of the stack."""

    def step(self, chunk):
        raise RuntimeError("physics diverged")


def broken_env(seed):
    return Broken(seed)


class Recorder:
    """A TrialObserver that writes one JSON-lines episode per trial into the trial's directory."""

    def __init__(self, name="episode.jsonl"):
        self.name = name
        self.file = None

    def start(self, trial, obs, info):
        self.trial = trial
        self.path = trial.directory / self.name
        self.file = self.path.open("w")
        self.n = 0
        self._write({"seed": trial.seed, "episode_ix": trial.episode_ix, "k": int(obs["k"]), "pid": os.getpid()})

    def _write(self, row):
        self.file.write(json.dumps(row) + "\n")

    def chunk(self, chunk, obs, reward, info):
        self.n += 1
        self._write({"k": int(obs["k"]), "reward": reward, "stage": info["stage"]})

    def finish(self, record):
        self.file.close()
        return {"path": str(self.path), "frames": self.n + 1, "end": record.end}


def ray_runtime_env():
    """The runtime_env that lets Ray workers import this module, with the workers' thread settings."""
    from dele_wbc.eval.worker import WORKER_ENV

    path = os.pathsep.join(p for p in (str(Path(__file__).parent), os.environ.get("PYTHONPATH")) if p)
    return {"env_vars": {**WORKER_ENV, "PYTHONPATH": path}}
