"""The one progress bar (``dele_wbc.eval.progress``)."""

from __future__ import annotations

import io

from eval_fakes import FakeFactory, Policy

from dele_wbc.eval import TrialRecord, evaluate
from dele_wbc.eval.progress import ProgressBar


class Tty(io.StringIO):
    def isatty(self):
        return True


def record(ix, success):
    return TrialRecord(
        ix,
        ix,
        4 if success else 1,
        success,
        3.0 if success else None,
        False,
        None,
        4.0,
        4,
        0.1,
        end="success" if success else "budget",
    )


def test_progress_bar_on_stderr(capsys):
    evaluate(Policy(), FakeFactory(), n_trials=4, progress=True)
    err = capsys.readouterr().err
    assert "trial 4/4" in err and "success 1/4 (25 %)" in err
    assert err.count("\n") == 4, "not a terminal: one line per finished trial, none per chunk"
    evaluate(Policy(), FakeFactory(), n_trials=4, progress=False)
    assert capsys.readouterr().err == ""


def test_progress_bar_redraws_in_place_on_a_terminal():
    stream = Tty()
    bar = ProgressBar(2, "p", stream)
    bar.chunk(0, 1, 1.0, 1)
    bar.trial_done(record(0, True))
    bar.close()
    out = stream.getvalue()
    assert out.count("\r") == 2 and out.endswith("\n")
    assert "trial 1/2" in out and "success 1/1 (100 %)" in out


def test_trials_of_several_workers_on_one_line():
    stream = Tty()
    bar = ProgressBar(4, "p", stream)
    bar.chunk(2, 3, 1.5, 1)
    bar.chunk(0, 7, 3.5, 2)
    line = stream.getvalue().split("\r")[-1]
    assert "done 0/4" in line and line.index("#1 ") < line.index("#3 "), line
    bar.trial_done(record(2, False))  # finishes out of order
    bar.trial_done(record(0, True))
    assert bar.running == {} and bar.done == 2 and bar.successes == 1
    assert "success 1/2 (50 %)" in stream.getvalue().split("\r")[-1]
