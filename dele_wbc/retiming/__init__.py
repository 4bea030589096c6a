"""Retiming: a chunk's joint waypoints to a trajectory q(t) under joint limits.

The controller's :class:`~dele_wbc.plan.Plan` is a geometric path, H + 1 joint
waypoints one action step apart. :func:`retime` gives it a timing. The result,
a :class:`Trajectory`:

- passes through every waypoint (exactly, except inside a start blend, below);
- keeps ``|qd_i| <= v_i`` and ``|qdd_i| <= a_i``, checked on a dense time grid
  with a 1 % tolerance;
- is never faster than the policy meant: waypoint k is reached no earlier than
  k / action_rate, so the duration is at least H / action_rate;
- starts with the given joint velocity, so consecutive chunks join with
  continuous q and qd;
- ends at rest on the last waypoint.

Modules, one concept each (the math is in each one's docstring):

- ``config``: :class:`RetimingConfig`, the settings.
- ``path``: holds and dwells, the knots of the spline ``q(s)`` (s is nominal
  time), the TOPP-RA grid, and a path velocity ``sd(s)`` as time.
- ``toppra_stage``: TOPP-RA's fastest ``sd(s)`` under the joint limits with
  ``sd <= 1`` (toppra's seidel solver driven by a lean loop).
- ``blend``: the start blend ``dv h(t)`` that removes what the path does not
  carry of the start velocity.
- ``fit``: the dense check, which scales time (and sizes the blend) until the
  sampled limits hold.
- ``trajectory``: :class:`Trajectory` and the profile it evaluates.
- ``retimer``: :func:`retime`, the steps in order: the start velocity, the
  spline, TOPP-RA, the fallback, the fit.

**Cost** (23 DoF, 61 waypoints, 2 vCPU): about 1.3 ms in TOPP-RA (121 grid points,
toppra's own class takes 2.6 ms) and 1-2 ms around it; see
``benchmarks/bench_retiming.py``.

Not enforced here: joint position limits between waypoints (the spline may
overshoot a waypoint slightly; the blend offsets by up to ``4 T_b |dv| / 27``).
"""

from .config import RetimingConfig
from .retimer import retime
from .trajectory import Trajectory

__all__ = ["RetimingConfig", "Trajectory", "retime"]
