"""The command lines' texts state what the code does, never a measured result.

Every CLI's ``--help`` text and docstrings (the run scripts, ``python -m
dele.train``, ``dele.collect``, ``dele.lerobot_v3`` and its subcommands, each
benchmark script) is read and must hold no success count and no timing: those
figures go stale with the next checkpoint or machine, and their one home is
``docs/benchmarks.md`` or the experiment record that measured them. A text may
name the benchmark that measures a figure instead.

How a result is told from an option: the patterns below match only the forms a
result takes (``"19 of 20"``, ``"17/20"``, ``"95 %"``, ``"17 successes"``,
``"47 ms"``, ``"0.5 s a step"``, ``"took 22.5 s"``, ``"10x slower"``), which
a default or a size, written as its bare value, does not (``"--trials N"``,
``"(default: 20)"``, ``"(default 0.9)"``, ``"96 px"``, ``"60-step chunks"``). No
text is exempt, a default's parenthesis included: a result can hide there
(``"(default: 15, which opened 15 of 20 ...)"``), and a rate given as a default
is written as a fraction.
"""

from __future__ import annotations

import ast
import contextlib
import io
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))

CLI_FILES = (
    "examples/run_task.py",
    "examples/run_door.py",
    "examples/video_to_gif.py",
    "examples/check_lerobot_reader.py",
    "policy/dele/train.py",
    "policy/dele/train_cli.py",
    "policy/dele/collect/__init__.py",
    "policy/dele/collect/__main__.py",
    "policy/dele/collect/cli.py",
    "policy/dele/lerobot_v3/__init__.py",
    "policy/dele/lerobot_v3/__main__.py",
    "policy/dele/serve/__init__.py",
    "policy/dele/serve/__main__.py",
    *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "benchmarks").glob("*.py")),
)
"""Each CLI's module, and the package docstrings that their help texts start with."""

RESULT_PATTERNS = {
    "a success count": r"\b\d+\s*(?:of|/|out of)\s*\d+\b",
    "a percentage": r"\b\d+(?:\.\d+)?\s*%",
    "a count of outcomes": r"\b\d+\s+(?:successes|successful|succeeded|opened|failures|failed)\b",
    "a millisecond figure": r"\b\d+(?:\.\d+)?\s*(?:ms|msec|µs|us)\b",
    "a time per unit": r"\b\d+(?:\.\d+)?(?:\s*-\s*\d+(?:\.\d+)?)?\s*(?:s|sec|min)\s*(?:a|an|per|/)\s*"
    r"(?:step|trial|chunk|episode|frame|call|plan|run|iteration)s?\b",
    "a duration": r"\b(?:took|takes|ran for|ran in|in about|about|~)\s*\d+(?:\.\d+)?\s*(?:s|min|h)\b",
    "a speed factor": r"\b\d+(?:\.\d+)?\s*[x×]\s*(?:faster|slower)\b",
}


def results_in(text: str) -> list[str]:
    """The result figures in ``text``: ``"<kind>: '<match in context>'"``."""
    text = " ".join(text.split())
    found = []
    for kind, pattern in RESULT_PATTERNS.items():
        for m in re.finditer(pattern, text):
            found.append(f"{kind}: {text[max(0, m.start() - 40) : m.end() + 20]!r}")
    return found


@pytest.mark.parametrize(
    "text",
    [
        "which opened 15 of 20 at 10 steps and 17 of 20 at 15",
        "(default: the checkpoint's; 15 for the committed checkpoint, which opened 15 of 20)",
        "meets the target (19 of 20 on the held-out seeds 1000-1019, progress 98.8 %)",
        "17/20 successes",
        "20 trials; 17 successes, 1 unsafe",
        "a chunk takes 47 ms",
        "0.5 s a step",
        "0.34-0.45 s per step",
        "the run took 22.5 s",
        "more threads ran about 10x slower",
    ],
)
def test_results_are_caught(text):
    assert results_in(text)


@pytest.mark.parametrize(
    "text",
    [
        "trials per task (default: 20, the paper's)",
        "--trials N (default 20)",
        "exit with status 1 when the success rate is below RATE, a fraction in [0, 1] (default 0.9)",
        "policy camera resolution in pixels, square (default: 96)",
        "60-step action chunks on 96 x 96 views, the 180 s budget, at 2 kHz",
        "seeds 1000-1019; measured by benchmarks/bench_policy.py",
        "keep every S-th frame (a divisor of H; default 1)",
    ],
)
def test_options_and_sizes_pass(text):
    assert results_in(text) == []


def _parts(node: ast.AST) -> str:
    """The literal text of a help string: its constants (an f-string's formatted
    values are defaults, which ``--help`` below shows for the CLIs that take argv)."""
    return " ".join(n.value for n in ast.walk(node) if isinstance(n, ast.Constant) and isinstance(n.value, str))


def written_texts(path: Path) -> list[tuple[str, str]]:
    """Every docstring (the module's, its functions', classes' and constants') and every
    help / description / epilog string written in ``path``."""
    tree = ast.parse(path.read_text())
    texts = [("module docstring", ast.get_docstring(tree) or "")]
    module_doc = tree.body[0] if texts[0][1] else None
    for node in ast.walk(tree):
        if node is module_doc:
            continue
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
            texts.append((f"docstring at line {node.lineno}", node.value.value))
        if isinstance(node, ast.Call):
            for kw in node.keywords:
                if kw.arg in ("help", "description", "epilog"):
                    texts.append((f"{kw.arg} at line {node.lineno}", _parts(kw.value)))
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "EXIT_STATUSES" for t in node.targets):
            texts.append(("EXIT_STATUSES", _parts(node.value)))
    return texts


@pytest.mark.parametrize("name", CLI_FILES)
def test_no_results_in_the_written_help_and_docstring(name):
    path = ROOT / name
    found = [f"{where}: {hit}" for where, text in written_texts(path) for hit in results_in(text)]
    assert not found, f"{name} states results (their home is docs/benchmarks.md):\n" + "\n".join(found)


def _help(main, argv) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 0
    return out.getvalue()


def helps() -> dict[str, object]:
    """``--help`` as each command line prints it, for those whose ``main`` takes argv."""

    def run_task(argv):
        import run_task

        run_task.main(argv)

    def run_door(argv):
        import run_door

        run_door.main(argv)

    def train(argv):
        from dele.train_cli import main

        main(argv)

    def collect(argv):
        from dele.collect.cli import main

        main(argv)

    def lerobot(argv):
        from dele.lerobot_v3.__main__ import main

        main(argv)

    return {
        "run_task.py --help": (run_task, ["--help"]),
        "run_door.py --help": (run_door, ["--help"]),
        "python -m dele.train --help": (train, ["--help"]),
        "python -m dele.collect --help": (collect, ["--help"]),
        "python -m dele.lerobot_v3 --help": (lerobot, ["--help"]),
        "python -m dele.lerobot_v3 info --help": (lerobot, ["info", "--help"]),
        "python -m dele.lerobot_v3 features --help": (lerobot, ["features", "--help"]),
    }


@pytest.mark.parametrize("command", list(helps()))
def test_no_results_in_the_printed_help(command):
    main, argv = helps()[command]
    text = _help(main, argv)
    assert "usage:" in text
    found = results_in(text)
    assert not found, f"{command} states results:\n" + "\n".join(found)


BENCHMARKS = sorted(p for p in (ROOT / "benchmarks").glob("*.py") if "argparse" in p.read_text())


@pytest.mark.slow
def test_no_results_in_the_benchmarks_printed_help():
    """Each benchmark script's ``--help``, run as its users run it (they parse ``sys.argv``)."""
    procs = {
        p.name: subprocess.Popen([sys.executable, str(p), "--help"], stdout=subprocess.PIPE, text=True)
        for p in BENCHMARKS
    }  # started together: most of the time is their imports
    found = []
    for name, proc in procs.items():
        out, _ = proc.communicate(timeout=300)
        assert proc.returncode == 0 and "usage:" in out, name
        found += [f"{name}: {hit}" for hit in results_in(out)]
    assert not found, "\n".join(found)
