r"""The retimed chunk: ``Trajectory``, and ``Profile``, the numbers it evaluates.

A :class:`Profile` is ``q(t) = spline(s(t)) + dv h(t)``: a cubic spline in the
path parameter s, a piecewise constant-acceleration timing ``s(t)`` (see
:mod:`~dele_wbc.retiming.path`) and the start blend ``dv h(t)`` (see
:mod:`~dele_wbc.retiming.blend`), evaluated with the chain rule

.. math::

    \dot q = q'(s)\, sd, \qquad \ddot q = q''(s)\, sd^2 + q'(s)\, sdd.

:class:`Trajectory` is what :func:`~dele_wbc.retiming.retime` returns: the
profile with its waypoint and gripper times, sampling, servo samples and the
receding-horizon cut.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import RetimingError
from .blend import blend_terms

__all__ = ["Profile", "Trajectory"]


@dataclass(frozen=True, eq=False)
class Profile:
    """``q(t) = spline(s(t)) + dv h(t)``: the numbers behind a Trajectory.

    The timing is piecewise constant-acceleration in s: between nodes i and i+1,
    ``s = s_i + sd_i dt + u_i dt^2 / 2``. A dwell is a pair of nodes with the same
    s and ``sd = 0``. After the last node the path rests on its end.
    """

    knots: np.ndarray  # (m,) spline breakpoints in s
    coeffs: np.ndarray  # (m - 1, 4, n) cubic coefficients per knot interval, highest first
    node_t: np.ndarray  # (L,) non-decreasing times
    node_s: np.ndarray  # (L,)
    node_sd: np.ndarray  # (L,)
    seg_u: np.ndarray  # (L - 1,) path acceleration between nodes
    blend_dv: np.ndarray  # (n,)
    blend_duration: float

    def evaluate(self, t: np.ndarray, order: int = 2, positions: bool = True):
        """``(q, qd)`` (order 1) or ``(q, qd, qdd)`` (order 2) at times ``t`` (1-D).

        Each is (len(t), n); q is None when ``positions`` is False (the dense
        check needs only qd and qdd).
        """
        nt = self.node_t
        i = np.clip(np.searchsorted(nt, t, side="right") - 1, 0, len(nt) - 2)
        dt = t - nt[i]
        u = self.seg_u[i]
        sd0 = self.node_sd[i]
        sd = np.maximum(sd0 + u * dt, 0.0)
        s = np.clip(self.node_s[i] + (sd0 + 0.5 * u * dt) * dt, self.node_s[i], self.node_s[i + 1])
        rest = t >= nt[-1]
        if rest.any():  # after the last node the path rests on its end
            s[rest] = self.node_s[-1]
            sd[rest] = 0.0
            u = np.where(rest, 0.0, u)

        knots = self.knots
        j = np.clip(np.searchsorted(knots, s, side="right") - 1, 0, len(knots) - 2)
        ds = s - knots[j]
        c = self.coeffs[j, :3]  # (len(t), 3, n): the ds^3, ds^2, ds coefficients
        # Chain rule folded into per-sample weights of the cubic's coefficients:
        # qd = q'(s) sd, qdd = q''(s) sd^2 + q'(s) u.
        ds2 = ds * ds
        qd = np.einsum("ti,tin->tn", np.stack([3.0 * sd * ds2, 2.0 * sd * ds, sd], 1), c)
        q = qdd = None
        if positions:
            q = np.einsum("ti,tin->tn", np.stack([ds2 * ds, ds2, ds], 1), c) + self.coeffs[j, 3]
        if order >= 2:
            sd2 = sd * sd
            weights = np.stack([3.0 * u * ds2 + 6.0 * sd2 * ds, 2.0 * u * ds + 2.0 * sd2, u], 1)
            qdd = np.einsum("ti,tin->tn", weights, c)

        tb = self.blend_duration
        w = np.flatnonzero(t < tb) if tb > 0.0 else ()
        if len(w):  # t need not be sorted
            blend_q, blend_qd, blend_qdd = blend_terms(t[w], self.blend_dv, tb)
            if positions:
                q[w] += blend_q
            qd[w] += blend_qd
            if order >= 2:
                qdd[w] += blend_qdd
        return (q, qd, qdd) if order >= 2 else (q, qd)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A retimed chunk: joint positions and velocities as functions of time.

    Time 0 is the chunk start. Gripper bit k (``gripper[k]``) is commanded when
    the trajectory reaches waypoint k + 1, at ``waypoint_times[k + 1]``; before
    the first event the gripper is ``initial_gripper``.

    Attributes:
        joint_names: the joints, in the order of every joint array.
        duration: length [s]; after it the trajectory holds its end, at rest.
        nominal_duration: H / action_rate, the policy's own duration.
        waypoint_times: (H + 1,) retimed time of each of the plan's waypoints.
        gripper: (H, 2) gripper bits (left, right), 1 = close.
        initial_gripper: (2,) bits active before the first event.
        fallback: TOPP-RA gave no usable result; the timing is the uniformly
            slowed fallback (limits still respected).
        time_scale: uniform time scale applied after TOPP-RA (1 = none).
        blend_duration: length of the start-velocity blend [s]; waypoints before
            it are passed approximately (0 = none).
        start_velocity: (n,) joint velocity at t = 0 (after clipping).
        start_velocity_clipped: the requested start velocity exceeded the limits
            (plus the check's tolerance) and was clipped.
        peak_velocity_ratio: max |qd_i| / v_i seen by the dense check.
        peak_acceleration_ratio: max |qdd_i| / a_i seen by the dense check.
        servo_rate: default rate of :meth:`servo_samples` [Hz].
    """

    joint_names: tuple[str, ...]
    duration: float
    nominal_duration: float
    waypoint_times: np.ndarray
    gripper: np.ndarray
    initial_gripper: np.ndarray
    fallback: bool
    time_scale: float
    blend_duration: float
    start_velocity: np.ndarray
    start_velocity_clipped: bool
    peak_velocity_ratio: float
    peak_acceleration_ratio: float
    servo_rate: float
    _profile: Profile = field(repr=False)

    @property
    def horizon(self) -> int:
        """Number of action steps (waypoints minus one)."""
        return len(self.waypoint_times) - 1

    @property
    def gripper_times(self) -> np.ndarray:
        """(H,) time at which each gripper bit is commanded."""
        return self.waypoint_times[1:]

    @property
    def end_velocity(self) -> np.ndarray:
        """(n,) joint velocity at ``duration`` (non-zero for a cut trajectory)."""
        return self._profile.evaluate(np.array([self.duration]), order=1)[1][0]

    def _evaluate(self, t, order: int):
        t_arr = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t_arr)):
            raise RetimingError("sample times must be finite")
        flat = np.clip(t_arr.reshape(-1), 0.0, self.duration)
        out = self._profile.evaluate(flat, order=order)
        # Past the end the trajectory holds its last configuration at rest.
        after = t_arr.reshape(-1) > self.duration
        out = (out[0],) + tuple(np.where(after[:, None], 0.0, x) for x in out[1:])
        shape = t_arr.shape + (len(self.joint_names),)
        return tuple(x.reshape(shape) for x in out)

    def sample(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qd)`` at time(s) t: (n,) each for a scalar, (len(t), n) for an array.

        t is clamped to [0, duration]; after the end q is the end configuration
        and qd is 0.
        """
        q, qd = self._evaluate(t, order=1)
        return q, qd

    def sample_qdd(self, t: float | np.ndarray) -> np.ndarray:
        """Joint accelerations at time(s) t (0 after the end)."""
        return self._evaluate(t, order=2)[2]

    def servo_samples(self, rate: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t, q, qd)`` at ``t = k / rate`` for every k with ``t <= duration``."""
        rate = self.servo_rate if rate is None else float(rate)
        if not (math.isfinite(rate) and rate > 0):
            raise RetimingError(f"servo rate must be positive and finite, got {rate!r}")
        count = int(math.floor(self.duration * rate + 1e-9)) + 1
        t = np.arange(count) / rate
        q, qd = self.sample(t)
        return t, q, qd

    def gripper_at(self, t: float | np.ndarray) -> np.ndarray:
        """Gripper bits active at time(s) t: (2,) for a scalar, (len(t), 2) for an array."""
        t_arr = np.asarray(t, dtype=float)
        k = np.searchsorted(self.gripper_times, t_arr.reshape(-1), side="right") - 1
        bits = np.where((k >= 0)[:, None], self.gripper[np.maximum(k, 0)], self.initial_gripper[None, :])
        return bits.reshape(t_arr.shape + (2,))

    def cut(self, n_exec: int) -> Trajectory:
        """The part up to waypoint ``n_exec`` (receding-horizon execution).

        The cut ends at ``waypoint_times[n_exec]``, generally while moving;
        :attr:`end_velocity` is what the next chunk's :func:`retime` takes as
        ``start_velocity``. If the next chunk is late, keep executing the uncut
        trajectory, which comes to rest on its last waypoint.
        """
        if not (isinstance(n_exec, (int, np.integer)) and 1 <= n_exec <= self.horizon):
            raise RetimingError(f"n_exec must be an int in [1, {self.horizon}], got {n_exec!r}")
        n_exec = int(n_exec)
        return dataclasses.replace(
            self,
            duration=float(self.waypoint_times[n_exec]),
            waypoint_times=self.waypoint_times[: n_exec + 1].copy(),
            gripper=self.gripper[:n_exec].copy(),
        )
