"""``python -m dele.collect``: the command line (:func:`dele.collect.cli.main`).

Before numpy is loaded: one BLAS thread (the small QPs and splines gain nothing
from threads beside the physics loop) and EGL rendering where the caller chose
no GL backend.
"""

import os
import sys

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ.setdefault("MUJOCO_GL", "egl")

from .cli import main  # noqa: E402

sys.exit(main())
