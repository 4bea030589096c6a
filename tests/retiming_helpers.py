"""Plans, limits and limit checks shared by the retiming tests (tests/test_retiming_*.py)."""

from __future__ import annotations

import numpy as np

from dele_wbc.limits import JointLimits
from dele_wbc.plan import Plan
from dele_wbc.retiming import Trajectory, retime

N_JOINTS = 23
HORIZON = 60
RATE = 30.0
TOL = 1.01  # the dense check's 1 % overshoot tolerance
DENSE_RATE = 2000.0  # 4x the retimer's own check rate


def make_limits(n: int = N_JOINTS, seed: int = 0) -> JointLimits:
    rng = np.random.default_rng(seed)
    velocity = rng.uniform(1.0, 8.0, n)
    acceleration = rng.uniform(5.0, 20.0, n)
    # A few tight joints (torso-like), which bind first.
    tight = min(n, 3)
    velocity[:tight] = [0.5, 0.6, 0.8][:tight]
    acceleration[:tight] = [2.0, 3.0, 4.0][:tight]
    return JointLimits(
        names=tuple(f"joint_{i}" for i in range(n)),
        lower=np.full(n, -np.inf),
        upper=np.full(n, np.inf),
        velocity=velocity[:n],
        acceleration=acceleration[:n],
    )


def smooth_path(rng, n=N_JOINTS, steps=HORIZON, speed=0.3, start=None) -> np.ndarray:
    """(steps + 1, n) waypoints of a random smooth motion (sums of sinusoids)."""
    t = np.arange(steps + 1)[:, None] / RATE
    q = np.zeros((steps + 1, n))
    for _ in range(3):
        omega = rng.uniform(0.5, 3.0, n) * np.pi
        amplitude = rng.uniform(0.0, 0.3, n) * speed
        q += amplitude * np.sin(omega * t + rng.uniform(0, 2 * np.pi, n))
    q -= q[0]
    return q + (rng.uniform(-1, 1, n) if start is None else start)


def make_plan(q: np.ndarray, gripper: np.ndarray | None = None, names=None) -> Plan:
    horizon = q.shape[0] - 1
    names = tuple(f"joint_{i}" for i in range(q.shape[1])) if names is None else names
    return Plan(
        joint_names=names,
        q=q,
        gripper=np.zeros((horizon, 2)) if gripper is None else gripper,
        position_error=np.zeros((horizon, 2)),
        rotation_error=np.zeros((horizon, 2)),
        reached=np.ones(horizon, dtype=bool),
        joint_limited=np.zeros(horizon, dtype=bool),
        collision_limited=np.zeros(horizon, dtype=bool),
        infeasible=np.zeros(horizon, dtype=bool),
    )


def dense_ratios(traj: Trajectory, limits: JointLimits) -> tuple[float, float]:
    """Worst |qd| / v and |qdd| / a over a grid 4x denser than the retimer's check."""
    t = np.linspace(0.0, traj.duration, int(traj.duration * DENSE_RATE) + 2)
    _, qd = traj.sample(t)
    qdd = traj.sample_qdd(t)
    return (
        float(np.max(np.abs(qd) / limits.velocity)),
        float(np.max(np.abs(qdd) / limits.acceleration)),
    )


def assert_within_limits(traj: Trajectory, limits: JointLimits) -> None:
    rv, ra = dense_ratios(traj, limits)
    assert rv <= TOL, f"velocity {rv:.4f} x limit"
    assert ra <= TOL, f"acceleration {ra:.4f} x limit"


def continuation(rng, limits, speed):
    """A chunk, its cut at 30, and the next chunk from the cut's end along the same motion."""
    motion = smooth_path(rng, steps=2 * HORIZON, speed=speed)
    first = retime(make_plan(motion[: HORIZON + 1]), limits, RATE)
    cut = first.cut(30)
    q_end, qd_end = cut.sample(cut.duration)
    nxt = motion[30 : 30 + HORIZON + 1].copy()
    nxt[0] = q_end
    return cut, q_end, qd_end, nxt
