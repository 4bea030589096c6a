"""dele_wbc._deferred_imports: pyplot is not loaded by importing dele_wbc, and works when used."""

import subprocess
import sys

import pytest

pytest.importorskip("matplotlib", reason="matplotlib is a dependency of toppra's plotting only")


def run(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout


def test_importing_dele_wbc_does_not_load_pyplot():
    out = run("import sys, dele_wbc, toppra.parametrizer; print('matplotlib.figure' in sys.modules)")
    assert out.strip() == "False"


def test_pyplot_works_after_deferral_and_becomes_the_real_module():
    out = run(
        "import sys, dele_wbc, toppra.parametrizer as p\n"
        "import matplotlib\nmatplotlib.use('Agg')\n"
        "import matplotlib.pyplot as plt\n"
        "fig = plt.figure(); plt.plot([0, 1], [1, 0]); fig.canvas.draw()\n"
        "p.plt.close(fig)\n"  # toppra's own reference forwards to the real pyplot
        "print(type(sys.modules['matplotlib.pyplot']).__name__, len(plt.get_fignums()))"
    )
    assert out.split() == ["module", "0"]


def test_already_imported_pyplot_is_left_alone():
    out = run(
        "import matplotlib\nmatplotlib.use('Agg')\nimport matplotlib.pyplot as real\n"
        "import sys, dele_wbc\nprint(sys.modules['matplotlib.pyplot'] is real)"
    )
    assert out.strip() == "True"
