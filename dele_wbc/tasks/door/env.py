"""``DoorEnv``: the door task as a gymnasium environment driven by action chunks.

``step(chunk)`` runs the chunk through exactly the stack a policy uses on the
robot: ``ActionChunk`` validation, the ``WholeBodyController`` (one QP per
waypoint), TOPP-RA retiming (joined to the previous chunk with continuous
velocity), then ``n_exec`` action steps of the trajectory at the physics rate
in MuJoCo, while the ``DoorMonitor`` watches the stages every
``monitor_period`` seconds. The wall and the door frame are handed to the
controller as static obstacles, so no chunk can drive the robot into them, and
so is the closed leaf for the chassis, torso and head (only the hands open it).

Observation (what a learned policy sees): ``images`` (head, left and right wrist
cameras, uint8 H x W x 3, EGL rendering, shadows off), ``q`` and ``qd`` (the
controlled joints), ``ee_poses`` (2, 4, 4 world tool poses), ``gripper`` (finger
closure, m) and ``instruction`` ("open the door"). ``info`` carries the
privileged state (door angle, lever angle, bolt, handle pose, contacts) for
experts and monitors only; the evaluation never hands it to a learned policy.
With ``video_fps`` set, the environment also records ``render_frame()`` at that
rate during execution and hands the frames over in ``info["frames"]``. With
``record_steps`` set, it records what a demonstration needs at every executed
action step k of the chunk (when the trajectory reaches waypoint k, every
1 / action_rate s unless the retimer slowed the chunk): the observation there
and the step's commanded EE targets and gripper bits, as ``info["steps"]``, a
list of dicts with ``time``, ``observation`` and ``target_poses`` (2, 4, 4),
``gripper_command`` (2,).

A chunk that fails validation, or a plan the controller cannot make, never
ends the episode: the robot holds its posture for the chunk's execution time,
and ``info["fault"]`` says why. Reward is the stage progress gained in the step
(stages / K), so an episode's return is its progress.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import mujoco
import numpy as np

from ...actions import ActionChunk, ActionSpec
from ...controller import ControllerConfig, WholeBodyController
from ...controller.config import BACKENDS
from ...controller.obstacles import obstacles_from_model, rest_pose_obstacle
from ...errors import ActionError, ConfigError, DeleWbcError
from ...execution import MujocoRobot, execute
from ...retiming import retime
from ...robot import RobotModel, load_robot
from .config import DoorConfig
from .monitor import NUM_STAGES, STAGE_NAMES, DoorMonitor, MonitorConfig
from .scene import add_door, configure_physics
from .state import contacts_with, door_ids, door_state, geoms_with_prefix

INSTRUCTION = "open the door"
CAMERAS = {"head": "astribot_head", "left_wrist": "astribot_arm_left_effector",
           "right_wrist": "astribot_arm_right_effector"}
OVERVIEW_CAMERA = "door_overview"
OBSTACLE_PREFIXES = ("door_frame", "door_wall")  # static, for the whole robot
CLOSED_LEAF = ("door_leaf_panel", "door_leaf_closed", ("chassis", "torso", "head"))
"""The leaf where it is closed, as an obstacle for the body (geom, obstacle name, groups): the
hands open the door; the base, torso and head never push on it (nor into the doorway)."""


def _look_at(eye, target) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo camera xyaxes looking from ``eye`` at ``target`` with z up."""
    forward = np.asarray(target, float) - np.asarray(eye, float)
    forward /= np.linalg.norm(forward)
    x = np.cross(forward, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, forward)
    return x, y


def build_scene(robot: RobotModel, config: DoorConfig) -> mujoco.MjModel:
    """Robot + floor + door (+ an overview camera for videos), compiled."""
    spec = robot.build_mujoco_spec()
    configure_physics(spec)
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    floor = spec.worldbody.add_geom()
    floor.name = "floor"
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = [6.0, 6.0, 0.1]
    floor.rgba = [0.55, 0.52, 0.48, 1.0]
    add_door(spec, config)
    cam = spec.worldbody.add_camera()
    cam.name = OVERVIEW_CAMERA
    eye, target = np.array([-0.5, -1.4, 2.6]), np.array([1.1, 0.0, 0.6])  # high: sees the leaf swing
    x, y = _look_at(eye, target)
    cam.pos = eye
    R = np.column_stack([x, y, np.cross(x, y)])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R.flatten())
    cam.quat = quat
    cam.fovy = 55.0
    return spec.compile()


class DoorEnv(gym.Env):
    """The door task (DESIGN section 8) with the chunk interface; see the module docstring."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(
        self,
        seed: int | None = None,
        robot: RobotModel | None = None,
        backend: str = "mink",
        controller_config: ControllerConfig | None = None,
        action_spec: ActionSpec | None = None,
        horizon: int = 60,
        n_exec: int = 30,
        image_size: tuple[int, int] | None = (96, 96),
        monitor_config: MonitorConfig | None = None,
        monitor_period: float = 0.01,
        video_fps: float | None = None,
        record_steps: bool = False,
        **door_overrides,
    ):
        if not (isinstance(n_exec, int) and isinstance(horizon, int) and 1 <= n_exec <= horizon):
            raise ConfigError(f"need 1 <= n_exec <= horizon (ints), got n_exec={n_exec!r}, horizon={horizon!r}")
        if video_fps is not None and not (np.isfinite(video_fps) and 0 < video_fps <= 100):
            raise ConfigError(f"video_fps must be in (0, 100] or None, got {video_fps!r}")
        if image_size is not None and (len(image_size) != 2 or min(image_size) < 8):
            raise ConfigError(f"image_size must be (height, width) >= 8 px or None, got {image_size!r}")
        self.robot = load_robot("astribot_s1") if robot is None else robot
        if backend not in BACKENDS:
            raise ConfigError(f"unknown controller backend {backend!r}; choose one of {BACKENDS}")
        if controller_config is not None and not isinstance(controller_config, ControllerConfig):
            raise ConfigError(f"controller_config must be a ControllerConfig, got {type(controller_config).__name__}")
        self.backend = backend
        # gaze on: the head camera frames the working hand and what it grasps
        self.controller_config = controller_config or ControllerConfig(gaze=True)
        self.controller = None  # built at reset, with the scene's wall and frame as obstacles
        self.action_rate = self.controller_config.action_rate
        self.action_spec = action_spec or ActionSpec()
        self.horizon = horizon
        self.n_exec = n_exec
        self.image_size = image_size
        self._monitor_overrides = {} if monitor_config is None else {
            f: getattr(monitor_config, f) for f in monitor_config.__dataclass_fields__
            if f != "lever_release_angle"
        }
        self.monitor_period = monitor_period
        self.video_fps = video_fps
        self.record_steps = bool(record_steps)
        self._frames: list[np.ndarray] = []
        self._steps: list[dict] = []
        # validate the overrides once now, so a bad one fails at construction
        DoorConfig.sample(0, **door_overrides)
        self._overrides = door_overrides
        self._seed = seed
        self.action_space = gym.spaces.Box(-np.inf, np.inf, shape=(horizon, 14), dtype=np.float64)
        self.observation_space = gym.spaces.Dict({
            "q": gym.spaces.Box(-np.inf, np.inf, shape=(self.robot.nq,), dtype=np.float64),
            "qd": gym.spaces.Box(-np.inf, np.inf, shape=(self.robot.nq,), dtype=np.float64),
            "ee_poses": gym.spaces.Box(-np.inf, np.inf, shape=(2, 4, 4), dtype=np.float64),
            "gripper": gym.spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float64),
        })
        self.model = None
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}

    # ------------------------------------------------------------------ gymnasium API

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        seed = self._seed if seed is None else seed
        self._seed = 0 if seed is None else int(seed)
        self.door_config = DoorConfig.sample(self._seed, **self._overrides)
        self._close_renderers()
        self.model = build_scene(self.robot, self.door_config)
        self.data = mujoco.MjData(self.model)
        self.sim = MujocoRobot(self.robot, self.model, self.data)
        # the wall and the door frame (this seed's) become the controller's obstacles
        obstacles = (self.controller_config.obstacles + obstacles_from_model(self.model, OBSTACLE_PREFIXES)
                     + (rest_pose_obstacle(self.model, *CLOSED_LEAF),))
        if self.controller is None or obstacles != self.controller.config.obstacles:
            config = replace(self.controller_config, obstacles=obstacles)
            self.controller = WholeBodyController(self.robot, backend=self.backend, config=config)
        q0 = self.robot.home.copy()
        chassis = self.robot.group_index("chassis")
        c = self.door_config
        q0[chassis] = [c.robot_start_x, c.robot_start_y, c.robot_start_yaw]
        self.sim.reset(q0)
        self._door_ids = door_ids(self.model)
        self._robot_geoms = geoms_with_prefix(self.model, "astribot_")
        self._door_geoms = geoms_with_prefix(self.model, "door_")
        self.monitor = DoorMonitor(MonitorConfig.for_door(self.door_config, **self._monitor_overrides))
        self._gripper_bits = np.zeros(2, dtype=np.int8)
        self._carry_velocity = np.zeros(self.robot.nq)
        self._status = self.monitor.update(0.0, door_state(self.model, self.data, self._door_ids), [])
        return self._observe(), self._info({})

    def step(self, action):
        if self.model is None:
            raise DeleWbcError("call reset() before step()")
        fault = None
        try:
            chunk = action if isinstance(action, ActionChunk) else ActionChunk.from_array(action, self.action_spec)
        except ActionError as exc:
            fault = f"rejected chunk, holding: {exc}"
            chunk = ActionChunk.hold(self.horizon, gripper=tuple(int(b) for b in self._gripper_bits))
        state = self.sim.read_state()
        latency = {"controller_ms": 0.0, "retiming_ms": 0.0, "physics_ms": 0.0}
        stage_before = self._status.stage
        try:
            t0 = time.perf_counter()
            plan = self.controller.plan(chunk, state)
            t1 = time.perf_counter()
            trajectory = retime(plan, self.robot.limits, self.action_rate, start_velocity=self._carry_velocity)
            t2 = time.perf_counter()
            latency["controller_ms"], latency["retiming_ms"] = 1e3 * (t1 - t0), 1e3 * (t2 - t1)
            trajectory = trajectory.cut(min(self.n_exec, chunk.horizon))
        except DeleWbcError as exc:  # never let a bad plan end the control loop
            fault = f"planning failed, holding: {exc}"
            plan, trajectory = None, None
        t3 = time.perf_counter()
        n_steps = min(self.n_exec, chunk.horizon)
        record = None
        if self.record_steps:
            if trajectory is None:  # the hold: the chunk-start pose at nominal times
                chunk = ActionChunk.hold(self.horizon, gripper=tuple(int(b) for b in self._gripper_bits))
                times = np.arange(n_steps) / self.action_rate
            else:
                times = trajectory.waypoint_times[:n_steps]
            record = (chunk.to_targets(self.controller.anchor(state)), chunk.gripper, times)
        if trajectory is None:
            self._hold(n_steps / self.action_rate, record)
            self._carry_velocity = np.zeros(self.robot.nq)
        else:
            self._gripper_bits = np.asarray(trajectory.gripper_at(trajectory.duration), dtype=np.int8)
            execute(self.sim, trajectory, on_step=self._monitor_step(record))
            self._carry_velocity = trajectory.end_velocity
        latency["physics_ms"] = 1e3 * (time.perf_counter() - t3)
        reward = (self._status.stage - stage_before) / NUM_STAGES
        extra = {"latency": latency, "fault": fault}
        if self.video_fps is not None:
            extra["frames"], self._frames = self._frames, []
        if self.record_steps:
            extra["steps"], self._steps = self._steps, []
        if plan is not None:
            extra["plan"] = plan.summary()
            extra["plan_reached"] = plan.all_reached
        return self._observe(), reward, self._status.terminated, self._status.truncated, self._info(extra)

    @property
    def stage_names(self) -> tuple[str, ...]:
        """Names of stages 1..K, in order (read-only; the evaluation reads them here)."""
        return STAGE_NAMES

    def render(self):
        return self.render_frame()

    def close(self):
        self._close_renderers()

    # ------------------------------------------------------------------ internals

    def _hold(self, duration: float, record=None) -> None:
        state = self.sim.read_state()
        check = self._monitor_step(record)
        for i in range(int(round(duration / self.sim.servo_dt))):
            self.sim.command(state.q, np.zeros(self.robot.nq))
            self.sim.advance()
            if check((i + 1) * self.sim.servo_dt):
                break

    def _monitor_step(self, record=None):
        """The per-physics-step callback: monitor, video frames, and the step records of
        ``record = (targets (H, 2, 4, 4), gripper bits (H, 2), times (n,))``."""
        every = max(1, int(round(self.monitor_period / self.sim.servo_dt)))
        counter = {"n": 0, "k": 0}

        frame_every = None if self.video_fps is None else max(1, int(round(1.0 / (self.video_fps * self.sim.servo_dt))))

        def take_steps(t: float) -> None:
            targets, bits, times = record
            while counter["k"] < len(times) and t >= times[counter["k"]] - 1e-9:
                k = counter["k"]
                self._steps.append({
                    "time": float(self.data.time), "observation": self._observe(),
                    "target_poses": targets[k].copy(), "gripper_command": np.array(bits[k]),
                })
                counter["k"] += 1

        if record is not None:
            take_steps(0.0)  # step 0: the state at chunk start

        def on_step(t: float) -> bool:
            counter["n"] += 1
            if record is not None:
                take_steps(t)
            if frame_every is not None and round(self.data.time / self.sim.servo_dt) % frame_every == 0:
                self._frames.append(self.render_frame())
            if counter["n"] % every:
                return False
            self._status = self.monitor.update(
                float(self.data.time), door_state(self.model, self.data, self._door_ids),
                contacts_with(self.model, self.data, self._robot_geoms, self._door_geoms),
            )
            return self._status.terminated or self._status.truncated

        return on_step

    def privileged_state(self):
        return door_state(self.model, self.data, self._door_ids)

    def _info(self, extra: dict) -> dict:
        s = self._status
        door = self.privileged_state()
        info = {
            "stage": s.stage, "num_stages": NUM_STAGES, "success": s.success,
            "unsafe": s.unsafe, "unsafe_reason": s.unsafe_reason, "completion_time": s.completion_time,
            "sim_time": float(self.data.time), "door": door, "door_config": self.door_config,
            "contacts": contacts_with(self.model, self.data, self._robot_geoms, self._door_geoms),
            "status": s, "seed": self._seed,
        }
        info.update(extra)
        return info

    def _renderer(self, size: tuple[int, int]) -> mujoco.Renderer:
        if size not in self._renderers:
            try:
                renderer = mujoco.Renderer(self.model, height=size[0], width=size[1])
            except mujoco.FatalError as exc:
                raise DeleWbcError(
                    f"cannot render ({exc}); without a display set MUJOCO_GL=egl before mujoco is "
                    "imported (importing dele_wbc first does it)"
                ) from exc
            self._renderers[size] = renderer
        return self._renderers[size]

    def _render(self, camera: str, size: tuple[int, int]) -> np.ndarray:
        renderer = self._renderer(size)
        renderer.update_scene(self.data, camera=camera)
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0  # 10x faster on llvmpipe
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        return renderer.render().copy()

    def render_frame(self, size: tuple[int, int] = (240, 320)) -> np.ndarray:
        """Head view beside the overview camera, for videos (uint8 H x 2W x 3)."""
        return np.concatenate([self._render(CAMERAS["head"], size), self._render(OVERVIEW_CAMERA, size)], axis=1)

    def _observe(self) -> dict:
        state = self.sim.read_state()
        obs = {
            "q": state.q, "qd": state.qd, "ee_poses": self.sim.ee_poses(),
            "gripper": state.gripper, "instruction": INSTRUCTION,
        }
        if self.image_size is not None:
            obs["images"] = {key: self._render(cam, self.image_size) for key, cam in CAMERAS.items()}
        return obs

    def _close_renderers(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers = {}
