"""``TaskEnv``: one gymnasium environment for every task, driven by action chunks.

A task supplies only what is its own, in a :class:`~dele_wbc.tasks.task.Task`:
its config (ranges and seeded sampling), its scene, the robot's start, its
stage monitor and the state the monitor reads, its privileged info and
observation extras. ``TaskEnv`` holds everything else: the robot, the whole-body controller (with the task's
scene geoms as obstacles, moving parts tracked), the :class:`~dele_wbc.chunk_pipeline.ChunkPipeline`,
the cameras and the observation.

``step(chunk)`` runs the chunk through the pipeline (validation, plan, TOPP-RA
joined to the previous chunk's velocity, ``n_exec`` action steps in MuJoCo)
while the monitor is updated every ``monitor_period`` seconds with
``task.monitor_state(env)`` (the commanded gripper bits of that physics step are
``env.gripper_command``). A chunk that fails validation, or a plan that fails,
never ends the episode: the robot holds and ``info["fault"]`` says why. Reward
is the stage progress gained in the step (stages / K), so an episode's return is
its progress.

Observation (what a learned policy sees; :attr:`TaskEnv.observation_space`
declares exactly these keys): ``q``, ``qd`` (nq,) the controlled joints,
``ee_poses`` (2, 4, 4) world tool poses, ``gripper`` (2,) finger closure [m],
``instruction`` (text), ``images`` (``head``, ``left_wrist``, ``right_wrist``:
uint8 H x W x 3, EGL rendering, shadows off; absent with ``image_size=None``)
and the task's extras. ``info`` carries the stages and the task's privileged
state for experts and monitors only; the evaluation never hands it to a learned
policy. ``video_fps`` records ``render_frame()`` at that rate into
``info["frames"]``; ``record_steps`` records at every executed action step the
observation, the commanded EE targets and gripper bits into ``info["steps"]``
(dicts with ``time``, ``observation``, ``target_poses`` (2, 4, 4), ``gripper_command`` (2,)).

``execution`` (an :class:`~dele_wbc.realtime.AsyncExecution`) runs the chunks
asynchronously instead (:class:`~dele_wbc.realtime.AsyncChunkPipeline`, seeded
with the episode's seed): ``step(chunk)`` switches the chunk in behind the
running trajectory and returns at the next request point, and ``info`` adds
``prefix`` (the :class:`~dele_wbc.actions.ChunkPrefix` for the next request),
``delay_steps``, ``switch_step`` and ``join``. None (the default) is the
synchronous execution above.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from .._fields import Choice, Flag, InstanceOf, Integer, OrNone, Real, TupleOf, check_value, fail
from ..actions import ActionSpec
from ..chunk_pipeline import ChunkPipeline
from ..controller import ControllerConfig, WholeBodyController
from ..controller.config import BACKENDS
from ..controller.obstacles import obstacles_from_model
from ..errors import ConfigError, DeleWbcError
from ..execution import MujocoRobot
from ..realtime import AsyncChunkPipeline, AsyncExecution
from ..robot import RobotModel, load_robot
from .physics import add_floor, add_look_at_camera, configure_physics
from .rendering import SceneRenderer
from .spaces import CAMERA_KEYS, action_bounds, observation_space
from .task import Task, TaskMonitor

__all__ = ["TaskEnv"]


def _check_arguments(**args: Any) -> None:
    """Raise ConfigError naming ``TaskEnv.<argument> = value`` and what it allows, for the
    first of ``TaskEnv``'s arguments that is bad (``n_exec <= horizon <= action_spec.max_horizon``)."""
    rules = {
        "task": InstanceOf(Task),
        "seed": OrNone(Integer(0)),
        "robot": OrNone(InstanceOf(RobotModel)),
        "backend": Choice(BACKENDS),
        "controller_config": OrNone(InstanceOf(ControllerConfig)),
        "action_spec": OrNone(InstanceOf(ActionSpec)),
        "horizon": Integer(1),
        "n_exec": Integer(1),
        "image_size": OrNone(TupleOf(Integer(8), length=2)),
        "monitor_overrides": OrNone(InstanceOf(Mapping)),
        "monitor_period": Real(0.0, open_low=True, unit="s"),
        "video_fps": OrNone(Real(0.0, 100.0, open_low=True, unit="Hz")),
        "record_steps": Flag(),
        "render_mode": OrNone(Choice(tuple(TaskEnv.metadata["render_modes"]))),
        "execution": OrNone(InstanceOf(AsyncExecution)),
    }
    for name, rule in rules.items():
        check_value(f"TaskEnv.{name}", args[name], rule)
    max_horizon = (args["action_spec"] or ActionSpec()).max_horizon
    if args["horizon"] > max_horizon:
        raise fail("TaskEnv.horizon", args["horizon"], f"exceeds action_spec.max_horizon = {max_horizon}")
    if args["n_exec"] > args["horizon"]:
        raise fail("TaskEnv.n_exec", args["n_exec"], f"exceeds horizon = {args['horizon']}")
    if args["execution"] is not None and args["record_steps"]:
        raise fail("TaskEnv.record_steps", True, "is for synchronous execution (execution = None)")


class TaskEnv(gym.Env):
    """A task (:class:`~dele_wbc.tasks.task.Task`) with the chunk interface; see the module docstring.

    ``render_mode`` is gymnasium's (``"rgb_array"`` or None; :meth:`render` returns the
    :meth:`render_frame` either way); ``metadata["render_fps"]`` is one frame per step.
    Keywords other than the environment's are the task config's fields
    (``task.config_type.sample(seed, **task_overrides)``).

    Raises:
        ConfigError: a bad option, or a task or monitor override that is unknown or
            outside its range (at construction, not at the first reset).
    """

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(
        self,
        task: Task,
        seed: int | None = None,
        robot: RobotModel | None = None,
        backend: str = "mink",
        controller_config: ControllerConfig | None = None,
        action_spec: ActionSpec | None = None,
        horizon: int = 60,
        n_exec: int = 30,
        image_size: tuple[int, int] | None = (96, 96),
        monitor_overrides: Mapping[str, Any] | None = None,
        monitor_period: float = 0.01,
        video_fps: float | None = None,
        record_steps: bool = False,
        render_mode: str | None = None,
        execution: AsyncExecution | None = None,
        **task_overrides: Any,
    ):
        _check_arguments(
            task=task,
            seed=seed,
            robot=robot,
            backend=backend,
            controller_config=controller_config,
            action_spec=action_spec,
            horizon=horizon,
            n_exec=n_exec,
            image_size=image_size,
            monitor_overrides=monitor_overrides,
            monitor_period=monitor_period,
            video_fps=video_fps,
            record_steps=record_steps,
            render_mode=render_mode,
            execution=execution,
        )
        self.task = task
        self.robot = load_robot() if robot is None else robot
        self.backend = backend
        # gaze on: the head camera frames the working hand and what it grasps
        self.controller_config = controller_config or ControllerConfig(gaze=True)
        self.controller = None  # built at reset, with the scene's geoms as obstacles
        self.action_rate = self.controller_config.action_rate
        self.action_spec = action_spec or ActionSpec()
        self.horizon = horizon
        self.n_exec = n_exec
        self.image_size = None if image_size is None else (int(image_size[0]), int(image_size[1]))
        self.monitor_overrides = dict(monitor_overrides or {})
        self.monitor_period = monitor_period
        self.video_fps = video_fps
        self.record_steps = bool(record_steps)
        self.render_mode = render_mode
        self.execution = execution
        if execution is not None:
            execution.check(n_exec, horizon, self.action_rate)
        # one frame per step plays the episode in real time (gymnasium's video wrappers read it)
        self.metadata = {**type(self).metadata, "render_fps": self.action_rate / n_exec}
        self._overrides = dict(task_overrides)
        # validate the overrides once now, so a bad one fails at construction
        self._make_monitor(task.config_type.sample(0, **self._overrides))
        self._seed = seed
        self._frames: list[np.ndarray] = []
        self._steps: list[dict] = []
        self.gripper_command = np.zeros(2, dtype=np.int8)
        self.action_space = gym.spaces.Box(*action_bounds(self.action_spec, horizon), dtype=np.float64)
        self.observation_space = observation_space(self.robot, self.image_size, self.task.extra_spaces)
        self.model = None
        self._renderer: SceneRenderer | None = None

    # ------------------------------------------------------------------ gymnasium API

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        seed = self._seed if seed is None else seed
        self._seed = 0 if seed is None else int(seed)
        self.config = self.task.config_type.sample(self._seed, **self._overrides)
        self._close_renderer()
        self.model = self._build_scene()
        self.data = mujoco.MjData(self.model)
        self._renderer = SceneRenderer(self.model)
        self.sim = MujocoRobot(self.robot, self.model, self.data)
        # the task's scene geoms (this seed's) become the controller's obstacles
        obstacles = self.controller_config.obstacles + obstacles_from_model(
            self.model, self.task.obstacle_prefixes, self.task.hand_contacts
        )
        if self.task.extra_obstacles is not None:
            obstacles += tuple(self.task.extra_obstacles(self.model))
        if self.controller is None or obstacles != self.controller.config.obstacles:
            config = replace(self.controller_config, obstacles=obstacles)
            self.controller = WholeBodyController(self.robot, backend=self.backend, config=config)
        q0 = self.robot.home.copy()
        q0[self.robot.group_index("chassis")] = self.task.robot_start(self.config)
        self.sim.reset(q0)
        options = dict(action_spec=self.action_spec, horizon=self.horizon, n_exec=self.n_exec)
        if self.execution is None:
            self.pipeline = ChunkPipeline(
                self.robot, self.controller, self.sim, **options, action_rate=self.action_rate
            )
        else:
            self.pipeline = AsyncChunkPipeline(
                self.robot,
                self.controller,
                self.sim,
                **options,
                action_rate=self.action_rate,
                execution=self.execution,
                seed=self._seed,
            )
        self.gripper_command = np.zeros(2, dtype=np.int8)
        self.robot_geoms = self.robot.geom_ids(self.model)
        self.task_ids = None if self.task.resolve_ids is None else self.task.resolve_ids(self)
        self.monitor = self._make_monitor(self.config)
        self.monitor.reset(0.0)
        self._status = self.monitor.update(0.0, self.task.monitor_state(self))
        return self._observe(), self._info({})

    def step(self, action):
        if self.model is None:
            raise DeleWbcError("call reset() before step()")
        stage_before = self._status.stage
        if self.execution is None:
            on_waypoint = self._take_step if self.record_steps else None
            outcome = self.pipeline.run(action, on_step=self._on_step(), on_waypoint=on_waypoint)
        else:
            outcome = self.pipeline.run(action, on_step=self._on_step())
        reward = (self._status.stage - stage_before) / self.num_stages
        extra: dict[str, Any] = {"latency": outcome.latency, "fault": outcome.fault}
        if self.execution is not None:
            extra.update(
                prefix=outcome.prefix if self.execution.share_prefix else None,
                delay_steps=outcome.delay_steps,
                switch_step=outcome.switch_step,
                join=outcome.join,
            )
        if self.video_fps is not None:
            extra["frames"], self._frames = self._frames, []
        if self.record_steps:
            extra["steps"], self._steps = self._steps, []
        if outcome.plan is not None:
            extra["plan"] = outcome.plan
            extra["plan_reached"] = outcome.plan_reached
        return self._observe(), reward, self._status.terminated, self._status.truncated, self._info(extra)

    def note_policy_time(self, ms: float) -> None:
        """The policy's wall-clock time for the chunk of the next ``step`` [ms]: the measured
        latency mode's input (the trial loop tells it; ignored in the other modes)."""
        if self.execution is not None and self.model is not None:
            self.pipeline.note_policy_time(ms)

    @property
    def stage_names(self) -> tuple[str, ...]:
        """Names of stages 1..K, in order (read-only; the evaluation reads them here)."""
        return tuple(self._monitor_for_names().stage_names)

    @property
    def num_stages(self) -> int:
        """K."""
        return int(self._monitor_for_names().num_stages)

    @property
    def status(self):
        """The monitor's status after the last update."""
        return self._status

    def render(self) -> np.ndarray:
        """The ``rgb_array`` frame now (:meth:`render_frame`), whatever ``render_mode``."""
        return self.render_frame()

    def close(self):
        self._close_renderer()

    # ------------------------------------------------------------------ internals

    def _monitor_for_names(self) -> TaskMonitor:
        if getattr(self, "monitor", None) is None:
            self.monitor = self._make_monitor(self.task.config_type.sample(0, **self._overrides))
        return self.monitor

    def _make_monitor(self, config: Any) -> TaskMonitor:
        monitor = self.task.make_monitor(config, self.monitor_overrides, self.robot)
        if not isinstance(monitor, TaskMonitor):
            raise ConfigError(
                f"task {self.task.name!r}: make_monitor returned {type(monitor).__name__}, not a TaskMonitor"
            )
        return monitor

    def _build_scene(self) -> mujoco.MjModel:
        """Robot + floor + the task's scene + the overview camera, compiled."""
        spec = self.robot.build_mujoco_spec()
        configure_physics(spec)
        spec.visual.global_.offwidth = 1280
        spec.visual.global_.offheight = 960
        add_floor(spec)
        self.task.build_scene(spec, self.config)
        add_look_at_camera(
            spec, self.task.overview_camera, self.task.overview_eye, self.task.overview_target, self.task.overview_fovy
        )
        return spec.compile()

    def _on_step(self):
        """The per-physics-step callback of one chunk: video frames and the monitor."""
        every = max(1, int(round(self.monitor_period / self.sim.servo_dt)))
        frame_every = None if self.video_fps is None else max(1, int(round(1.0 / (self.video_fps * self.sim.servo_dt))))
        counter = {"n": 0}

        def on_step(t: float, bits: np.ndarray) -> bool:
            counter["n"] += 1
            self.gripper_command = bits
            if frame_every is not None and round(self.data.time / self.sim.servo_dt) % frame_every == 0:
                self._frames.append(self.render_frame())
            if counter["n"] % every:
                return False
            self._status = self.monitor.update(float(self.data.time), self.task.monitor_state(self))
            return self._status.terminated or self._status.truncated

        return on_step

    def _take_step(self, k: int, target_poses: np.ndarray, gripper_command: np.ndarray) -> None:
        self._steps.append(
            {
                "time": float(self.data.time),
                "observation": self._observe(),
                "target_poses": target_poses,
                "gripper_command": gripper_command,
            }
        )

    def _info(self, extra: dict) -> dict:
        s = self._status
        info = {
            "stage": s.stage,
            "num_stages": self.num_stages,
            "stage_names": self.stage_names,
            "success": s.success,
            "unsafe": s.unsafe,
            "unsafe_reason": s.unsafe_reason,
            "completion_time": s.completion_time,
            "sim_time": float(self.data.time),
            "status": s,
            "seed": self._seed,
            "task": self.task.name,
        }
        info.update(self.task.privileged_info(self))
        info.update(extra)
        return info

    def render_frame(self, size: tuple[int, int] = (240, 320)) -> np.ndarray:
        """Head view beside the overview camera, for videos (uint8 H x 2W x 3)."""
        views = [self.robot.camera("head"), self.task.overview_camera]
        return np.concatenate([self._renderer.render(self.data, camera, size) for camera in views], axis=1)

    def _observe(self) -> dict:
        state = self.sim.read_state()
        obs = {
            "q": state.q,
            "qd": state.qd,
            "ee_poses": self.sim.ee_poses(),
            "gripper": state.gripper,
            "instruction": self.task.instruction,
        }
        if self.image_size is not None:
            render = self._renderer.render
            obs["images"] = {key: render(self.data, self.robot.camera(key), self.image_size) for key in CAMERA_KEYS}
        if self.task.observation_extras is not None:
            obs.update(self.task.observation_extras(self))
        return obs

    def _close_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
