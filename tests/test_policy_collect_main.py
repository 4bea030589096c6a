"""``python -m dele.collect`` (dele/collect/__main__.py) sets its process's environment before
numpy loads; importing ``dele`` or ``dele.collect`` sets nothing and loads no module."""

from __future__ import annotations

import os
import subprocess
import sys

from dele_wbc.eval.worker import WORKER_ENV

CHOSEN_BY_CALLER = ("MUJOCO_GL", "PYOPENGL_PLATFORM", *WORKER_ENV)


def run(code: str) -> str:
    env = {k: v for k, v in os.environ.items() if k not in CHOSEN_BY_CALLER}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_importing_the_package_sets_no_variable_and_loads_nothing():
    out = run(
        "import os, sys\nbefore = dict(os.environ)\nimport dele, dele.collect\n"
        "print(dict(os.environ) == before, 'numpy' in sys.modules, 'dele.collect.cli' in sys.modules)"
    )
    assert out.split() == ["True", "False", "False"]


def test_the_command_line_sets_one_blas_thread_and_egl_before_numpy_loads():
    out = run(
        "import os, runpy, sys\nimport dele.collect\nassert 'numpy' not in sys.modules\n"
        "sys.argv = ['python -m dele.collect', '--help']\n"
        "try:\n    runpy.run_module('dele.collect', run_name='__main__')\nexcept SystemExit as stop:\n"
        "    assert stop.code == 0\n"
        "print(os.environ['OPENBLAS_NUM_THREADS'], os.environ['OMP_NUM_THREADS'], os.environ['MUJOCO_GL'])"
    )
    assert out.split()[-3:] == ["1", "1", "egl"]


def test_the_names_of_the_package_live_in_its_modules():
    out = run("import dele.collect as c\nprint([n for n in vars(c) if not n.startswith('__')])")
    assert out.strip() == "[]"
