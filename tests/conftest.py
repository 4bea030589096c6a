"""Shared fixtures: the robot, the path of the manufacturer's reference description, the controllers, a local Ray."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from controller_helpers import BACKENDS  # noqa: E402 (mujoco, which it imports, reads MUJOCO_GL once)

REFERENCE_DIR_ENV = "DELE_WBC_REFERENCE_DIR"
"""Where a copy of Astribot's public robot description (its ``astribot_s1`` folder) lies;
the conformance tests against it run only where this is set."""
REFERENCE_URDF = Path("urdf") / "astribot_s1_urdf" / "astribot_whole_body_with_head.urdf"


@pytest.fixture(scope="session")
def robot():
    from dele_wbc.robot import load_robot

    return load_robot("astribot_s1")


@pytest.fixture(scope="session")
def reference_urdf() -> Path:
    root = os.environ.get(REFERENCE_DIR_ENV)
    urdf = Path(root) / REFERENCE_URDF if root else None
    if urdf is None or not urdf.is_file():
        pytest.skip(
            f"the manufacturer's reference description is absent ({REFERENCE_DIR_ENV} is "
            f"{'unset' if urdf is None else f'{root!r}, without {REFERENCE_URDF}'}); "
            "conformance against it cannot be checked on this machine"
        )
    return urdf


# --------------------------------------------------------------------------- the controller's test modules
# (test_controller, test_collision, test_backend, test_placo_backend, test_controller_config);
# helpers and tolerances in controller_helpers.py


@pytest.fixture(scope="module")
def controllers(robot):
    """One controller per backend, default config, shared by the module (plan() resets)."""
    from dele_wbc.controller import WholeBodyController

    return {name: WholeBodyController(robot, name) for name in BACKENDS}


@pytest.fixture(scope="module", params=BACKENDS)
def ctrl(request, controllers):
    """Each backend's default controller in turn."""
    return controllers[request.param]


@pytest.fixture(scope="module")
def home(robot):
    """The robot at rest in its home configuration."""
    import numpy as np

    from dele_wbc.state import RobotState

    return RobotState(q=robot.home.copy(), qd=np.zeros(robot.nq), gripper=np.zeros(2))


@pytest.fixture(scope="module")
def distances(robot):
    """Distances of every pair of ``robot.collision_pairs`` (``controller_helpers.PairDistances``)."""
    from controller_helpers import PairDistances

    return PairDistances(robot)


@pytest.fixture(scope="module")
def full_fk(robot):
    """World tool poses from MuJoCo FK on the full robot MJCF (independent of the backends)."""
    import mujoco
    import numpy as np

    model = robot.build_mujoco_model()
    data = mujoco.MjData(model)
    ix = robot.mujoco_indices(model)

    def fk(q: np.ndarray) -> np.ndarray:
        data.qpos[:] = 0.0
        data.qpos[ix.qpos] = q
        mujoco.mj_kinematics(model, data)
        out = np.zeros((2, 4, 4))
        out[:, 3, 3] = 1.0
        out[:, :3, :3] = data.site_xmat[ix.ee_sites].reshape(2, 3, 3)
        out[:, :3, 3] = data.site_xpos[ix.ee_sites]
        return out

    return fk


# --------------------------------------------------------------------------- training (test_policy_train*)


@pytest.fixture
def ctrl_c_at(monkeypatch):
    """``ctrl_c_at(k, times)``: SIGINT to this process ``times`` times during training step k
    (with Python's own Ctrl-C handler, also where the test runner started with SIGINT ignored)."""
    import os
    import signal

    import dele.train

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    loss = dele.train.flow_matching_loss

    def arm(k, times=1):
        calls = [0]

        def flow_matching_loss(*args, **kwargs):
            calls[0] += 1
            if calls[0] == k:
                for _ in range(times):
                    os.kill(os.getpid(), signal.SIGINT)
            return loss(*args, **kwargs)

        monkeypatch.setattr(dele.train, "flow_matching_loss", flow_matching_loss)

    yield arm
    signal.signal(signal.SIGINT, previous)


@pytest.fixture(scope="module")
def ray_local():
    """A local Ray instance on two CPUs that imports this checkout (skipped without ray)."""
    ray = pytest.importorskip("ray", reason="ray is an optional extra (pip install 'dele-wbc[ray]')")
    from eval_fakes import ray_runtime_env

    if ray.is_initialized():
        ray.shutdown()
    ray.init(num_cpus=2, include_dashboard=False, runtime_env=ray_runtime_env(), logging_level="warning")
    yield ray
    ray.shutdown()
