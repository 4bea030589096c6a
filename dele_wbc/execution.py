"""Running a trajectory on a robot: the ``RobotInterface`` protocol, its MuJoCo
implementation, and ``execute``.

A robot interface reads the measured state, takes joint position targets with a
velocity feed-forward, takes gripper bits, and advances one servo period. The
MuJoCo implementation drives the MJCF's position actuators, whose force is

    tau = kp (ctrl - q) - kv qd.

Commanding ``ctrl = q_ref + (kv / kp) qd_ref`` turns that into
``tau = kp (q_ref - q) + kv (qd_ref - qd)``: the velocity feed-forward of a joint
impedance controller, with the reference gains and no extra actuator. Gravity is
compensated by the model (``gravcomp`` on torso, head and arms), and the
trajectory's acceleration is fed forward as the torque M(q) qdd_ref, as a joint
impedance controller with computed-torque feed-forward does on the robot.
A hardware driver implements the same four calls.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

from .robot import RobotModel
from .state import RobotState, ScenePoses


class RobotInterface(Protocol):
    """What ``execute`` needs from a robot, simulated or real."""

    servo_dt: float

    def read_state(self) -> RobotState:
        """Measured joint positions, velocities and gripper closure."""

    def ee_poses(self) -> np.ndarray:
        """(2, 4, 4) measured world poses of the left and right tool frames."""

    def command(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray | None = None) -> None:
        """Joint position targets with velocity (and optional acceleration) feed-forward."""

    def command_gripper(self, bits: np.ndarray) -> None:
        """Gripper bits (left, right): 1 = close, 0 = open."""

    def advance(self) -> None:
        """Let one servo period pass."""


class MujocoRobot:
    """The robot in a MuJoCo model (the bare robot, or any scene that contains it)."""

    def __init__(self, robot: RobotModel, model: mujoco.MjModel | None = None, data: mujoco.MjData | None = None):
        self.robot = robot
        self.model = robot.build_mujoco_model() if model is None else model
        self.data = mujoco.MjData(self.model) if data is None else data
        self.ix = robot.mujoco_indices(self.model)
        kp = self.model.actuator_gainprm[self.ix.ctrl, 0]
        kv = -self.model.actuator_biasprm[self.ix.ctrl, 2]
        self._ff = kv / kp
        self.servo_dt = float(self.model.opt.timestep)
        self._fk_data = mujoco.MjData(self.model)
        self._qacc = np.zeros(self.model.nv)
        self._tau = np.zeros(self.model.nv)
        hands = {*robot.hand_geoms("left"), *robot.hand_geoms("right")}
        self._hand_geoms = frozenset(g for g in range(self.model.ngeom) if self.model.geom(g).name in hands)

    # -- setup ----------------------------------------------------------------

    def reset(self, q: np.ndarray | None = None) -> None:
        """Put the robot at ``q`` (default home) at rest, targets on it, grippers open."""
        q = self.robot.home if q is None else np.asarray(q, dtype=float)
        self.data.qpos[self.ix.qpos] = q
        self.data.qvel[self.ix.dof] = 0.0
        self.data.ctrl[self.ix.ctrl] = q
        self.data.ctrl[self.ix.gripper_ctrl] = 0.0
        self.data.qfrc_applied[self.ix.dof] = 0.0
        mujoco.mj_forward(self.model, self.data)

    # -- RobotInterface ---------------------------------------------------------

    def read_state(self) -> RobotState:
        return RobotState(
            q=self.data.qpos[self.ix.qpos].copy(),
            qd=self.data.qvel[self.ix.dof].copy(),
            gripper=self.data.qpos[self.ix.gripper_qpos].copy(),
            time=float(self.data.time),
            robot=self.robot.name,
        )

    def ee_poses(self) -> np.ndarray:
        # from the current qpos: after mj_step the data's site poses are still those of the
        # step's start, one physics step behind the joint positions read_state returns
        return self.fk(self.data.qpos[self.ix.qpos])

    def command(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray | None = None) -> None:
        self.data.ctrl[self.ix.ctrl] = q + self._ff * qd
        if qdd is not None:
            # inertial feed-forward M(q) qdd_ref on the controlled dofs (computed torque)
            self._qacc[:] = 0.0
            self._qacc[self.ix.dof] = qdd
            mujoco.mj_mulM(self.model, self.data, self._tau, self._qacc)
            self.data.qfrc_applied[self.ix.dof] = self._tau[self.ix.dof]

    def command_gripper(self, bits: np.ndarray) -> None:
        self.data.ctrl[self.ix.gripper_ctrl] = np.where(np.asarray(bits) >= 0.5, self.robot.gripper_stroke, 0.0)

    def advance(self) -> None:
        mujoco.mj_step(self.model, self.data)

    # -- extras -----------------------------------------------------------------

    def read_scene(self, bodies: tuple[str, ...]) -> ScenePoses:
        """The world poses of the scene ``bodies`` now, and which of them a hand carries:
        a body with a free joint in contact with a hand geom (pads or palm).

        Raises:
            KeyError: a body the model does not have.
        """
        model, data = self.model, self.data
        ids = [model.body(name).id for name in bodies]
        touched = set()
        for g1, g2 in data.contact.geom[: data.ncon].tolist():
            if g1 in self._hand_geoms:
                touched.add(int(model.geom_bodyid[g2]))
            if g2 in self._hand_geoms:
                touched.add(int(model.geom_bodyid[g1]))
        carried = frozenset(
            name
            for name, b in zip(bodies, ids, strict=True)
            if b in touched
            and model.body_jntnum[b] == 1
            and model.jnt_type[model.body_jntadr[b]] == mujoco.mjtJoint.mjJNT_FREE
        )
        return ScenePoses(bodies=tuple(bodies), pos=data.xpos[ids].copy(), quat=data.xquat[ids].copy(), carried=carried)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """(2, 4, 4) tool poses at ``q`` (a scratch MjData; the simulation is untouched)."""
        d = self._fk_data
        d.qpos[:] = self.data.qpos
        d.qpos[self.ix.qpos] = q
        mujoco.mj_kinematics(self.model, d)
        return _site_poses(d, self.ix.ee_sites)


def _site_poses(data: mujoco.MjData, sites: np.ndarray) -> np.ndarray:
    out = np.zeros((len(sites), 4, 4))
    out[:, :3, :3] = data.site_xmat[sites].reshape(-1, 3, 3)
    out[:, :3, 3] = data.site_xpos[sites]
    out[:, 3, 3] = 1.0
    return out


@dataclass(frozen=True)
class ExecutionLog:
    """Commanded and measured tracks of one execution, sampled every servo period.

    Attributes:
        t: (T,) time since the start of the trajectory [s].
        q_cmd, qd_cmd, q_meas, qd_meas: (T, n) joint tracks.
        ee_cmd, ee_meas: (T, 2, 4, 4) tool-frame tracks (``ee_cmd`` is the forward
            kinematics of ``q_cmd``; all NaN when no ``fk`` was given).
        gripper_cmd: (T, 2) gripper bits commanded.
    """

    t: np.ndarray
    q_cmd: np.ndarray
    qd_cmd: np.ndarray
    q_meas: np.ndarray
    qd_meas: np.ndarray
    ee_cmd: np.ndarray
    ee_meas: np.ndarray
    gripper_cmd: np.ndarray

    @property
    def ee_position_error(self) -> np.ndarray:
        """(T, 2) distance between commanded and measured tool positions [m]."""
        return np.linalg.norm(self.ee_cmd[:, :, :3, 3] - self.ee_meas[:, :, :3, 3], axis=-1)


def execute(
    robot: RobotInterface,
    trajectory,
    fk: Callable[[np.ndarray], np.ndarray] | None = None,
    duration: float | None = None,
    on_step: Callable[[float], bool | None] | None = None,
) -> ExecutionLog:
    """Run ``trajectory`` on ``robot`` at its servo rate and log what happened.

    Args:
        robot: a RobotInterface.
        trajectory: a ``retiming.Trajectory`` (anything with ``duration``,
            ``sample(t) -> (q, qd)`` and ``gripper_at(t)``).
        fk: forward kinematics for the commanded EE track (e.g. ``MujocoRobot.fk``).
        duration: run this long instead of ``trajectory.duration`` (the trajectory
            holds its last point past its end).
        on_step: called after every servo period with the elapsed time; returning
            True stops the execution early (a monitor's termination, say).
    """
    total = trajectory.duration if duration is None else float(duration)
    n = max(1, int(round(total / robot.servo_dt)))
    times = np.arange(1, n + 1) * robot.servo_dt
    q_cmd, qd_cmd = trajectory.sample(times)
    qdd_cmd = trajectory.sample_qdd(times)
    q_meas = np.zeros_like(q_cmd)
    qd_meas = np.zeros_like(qd_cmd)
    ee_meas = np.zeros((n, 2, 4, 4))
    grip = np.zeros((n, 2))
    last_bits = None
    steps = n
    for i in range(n):
        bits = np.asarray(trajectory.gripper_at(times[i]))
        if last_bits is None or np.any(bits != last_bits):
            robot.command_gripper(bits)
            last_bits = bits
        grip[i] = bits
        robot.command(q_cmd[i], qd_cmd[i], qdd_cmd[i])
        robot.advance()
        state = robot.read_state()
        q_meas[i], qd_meas[i] = state.q, state.qd
        ee_meas[i] = robot.ee_poses()
        if on_step is not None and on_step(float(times[i])):
            steps = i + 1
            break
    sl = slice(0, steps)
    ee_cmd = np.full((steps, 2, 4, 4), np.nan) if fk is None else np.stack([fk(q) for q in q_cmd[sl]])
    return ExecutionLog(
        t=times[sl],
        q_cmd=q_cmd[sl],
        qd_cmd=qd_cmd[sl],
        q_meas=q_meas[sl],
        qd_meas=qd_meas[sl],
        ee_cmd=ee_cmd,
        ee_meas=ee_meas[sl],
        gripper_cmd=grip[sl],
    )
