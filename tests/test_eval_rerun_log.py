"""``dele_wbc.eval.rerun_log``: a trial logged for Rerun, read back from its ``.rrd`` file."""

from __future__ import annotations

import sys
from collections import defaultdict

import numpy as np
import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.eval import EnvSpec, Factory, evaluate
from dele_wbc.eval.rerun_log import (
    CAMERAS,
    ENV_OVERRIDES,
    INSTALL_HINT,
    RerunLog,
    RerunObserver,
    require_rerun,
    write_rrd,
)
from dele_wbc.tasks import expert_path

OBSERVER = "dele_wbc.eval.rerun_log:RerunObserver"
N_EXEC, MAX_CHUNKS = 15, 2
NO_RERUN = "rerun-sdk is the optional extra dele-wbc[rerun]; CI's dev install has none"


def test_require_rerun_names_the_extra_when_rerun_is_missing(monkeypatch):
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun raises ImportError
    with pytest.raises(ImportError, match=INSTALL_HINT.replace("[", r"\[").replace("]", r"\]")):
        require_rerun()
    with pytest.raises(ImportError, match="rerun-sdk"):
        RerunObserver()


@pytest.mark.parametrize("quality", [0, 101, 9.5, True])
def test_a_bad_jpeg_quality_is_refused(quality):
    with pytest.raises(ConfigError, match="jpeg_quality"):
        RerunObserver(jpeg_quality=quality)


def test_write_rrd_creates_the_folder(tmp_path):
    path = write_rrd(tmp_path / "a" / "b.rrd", RerunLog(episode_ix=0, seed=3, rrd=b"RRF2"))
    assert path.read_bytes() == b"RRF2"


def _read(path) -> dict[str, list[dict]]:
    """Entity path -> its rows (column name -> value), in the file's order, static rows too."""
    rr = pytest.importorskip("rerun", reason=NO_RERUN)
    rows: dict[str, list[dict]] = defaultdict(list)
    for chunk in rr.chunk.RrdReader(path).stream().to_chunks():
        batch = chunk.to_record_batch()
        columns = {name: batch.column(name).to_pylist() for name in batch.schema.names}
        for i in range(batch.num_rows):
            rows[chunk.entity_path].append({name: values[i] for name, values in columns.items()})
    return rows


@pytest.fixture(scope="module")
def door_log(tmp_path_factory):
    """Two chunks of the door expert logged at 32 px, and its evaluation's trial record."""
    pytest.importorskip("rerun", reason=NO_RERUN)
    logs: list = []
    result = evaluate(
        Factory(expert_path("door")),
        EnvSpec("door", overrides=ENV_OVERRIDES, n_exec=N_EXEC, image_size=(32, 32)),
        n_trials=1,
        max_chunks=MAX_CHUNKS,
        progress=False,
        observer=Factory(OBSERVER),
        on_trial=lambda outcome: logs.append(outcome.recorded),
    )
    path = write_rrd(tmp_path_factory.mktemp("rerun") / "door.rrd", logs[0])
    return path, logs[0], result.trials[0]


@pytest.mark.slow
def test_a_door_trial_is_written_and_reads_back(door_log):
    path, log, record = door_log
    assert log.episode_ix == 0 and log.seed == 0 and path.stat().st_size == len(log.rrd) > 0
    rows = _read(path)
    n_steps = MAX_CHUNKS * N_EXEC
    expected = {f"/cameras/{key}" for key in CAMERAS} | {"/events", "/plots/stage", "/trial", "/world"}
    for arm in ("left", "right"):
        expected |= {f"/world/ee/{arm}/{kind}" for kind in ("target", "measured", "chunk")}
        expected |= {f"/plots/ee/{arm}/{axis}/{kind}" for axis in "xyz" for kind in ("target", "measured")}
        expected |= {f"/plots/gripper/{kind}/{arm}" for kind in ("command", "closure")}
    assert expected <= set(rows)
    for key in CAMERAS:  # the reset and every chunk's request point
        assert len(rows[f"/cameras/{key}"]) == MAX_CHUNKS + 1
    measured = [r for r in rows["/plots/ee/left/z/measured"] if "step" in r]
    assert [r["step"] for r in measured] == list(range(n_steps))
    times = [r["sim_time"].total_seconds() for r in measured]
    assert times[0] == 0.0 and np.all(np.diff(times) > 0) and times[-1] < record.sim_time
    assert len(rows["/plots/gripper/command/right"]) == n_steps
    assert set(rows["/plots/gripper/command/right"][0]["Scalars:scalars"]) <= {0.0, 1.0}
    (text,) = rows["/trial"][0]["TextDocument:text"]
    assert text.startswith("# door, seed 0") and "1 handle contact" in text
    assert rows["/events"][-1]["TextLog:text"] == ["end: max_chunks"]


@pytest.mark.slow
def test_the_chunk_line_holds_the_executed_targets(door_log):
    """Each chunk's line strip runs over the chunk's whole horizon from its anchor; its
    first ``n_exec`` points are the targets the environment recorded at the executed steps."""
    path, _, _ = door_log
    rows = _read(path)
    for arm in ("left", "right"):
        strips = [np.asarray(r["LineStrips3D:strips"][0]) for r in rows[f"/world/ee/{arm}/chunk"]]
        assert [len(s) for s in strips] == [60] * MAX_CHUNKS
        target = {
            axis: [r["Scalars:scalars"][0] for r in rows[f"/plots/ee/{arm}/{axis}/target"] if "step" in r]
            for axis in "xyz"
        }
        executed = np.stack([target["x"], target["y"], target["z"]], axis=1).reshape(MAX_CHUNKS, N_EXEC, 3)
        # the strips are stored as float32: agreement to float32's precision at the poses' magnitude
        atol = 8 * np.finfo(np.float32).eps * max(1.0, float(np.abs(executed).max()))
        for c in range(MAX_CHUNKS):
            np.testing.assert_allclose(strips[c][:N_EXEC], executed[c], rtol=0, atol=atol)


@pytest.mark.slow
def test_the_observer_refuses_an_environment_without_step_records():
    pytest.importorskip("rerun", reason=NO_RERUN)
    with pytest.raises(ConfigError, match="record_steps=True"):
        evaluate(
            Factory(expert_path("door")),
            EnvSpec("door", n_exec=N_EXEC, images=False),
            n_trials=1,
            max_chunks=1,
            progress=False,
            observer=Factory(OBSERVER),
        )


class NanPolicy:
    """A learned-policy stand-in whose every chunk the environment rejects (it holds)."""

    name = "nan"
    privileged = False

    def reset(self, seed: int) -> None:
        pass

    def act(self, obs, info):
        return np.full((60, 14), np.nan)


@pytest.mark.slow
def test_a_rejected_chunk_is_a_fault_event_and_draws_no_chunk_line(tmp_path):
    pytest.importorskip("rerun", reason=NO_RERUN)
    logs: list = []
    evaluate(
        NanPolicy(),
        EnvSpec("door", overrides=ENV_OVERRIDES, n_exec=N_EXEC, image_size=(16, 16)),
        n_trials=1,
        max_chunks=1,
        progress=False,
        observer=Factory(OBSERVER),
        on_trial=lambda outcome: logs.append(outcome.recorded),
    )
    rows = _read(write_rrd(tmp_path / "nan.rrd", logs[0]))
    events = [r["TextLog:text"][0] for r in rows["/events"]]
    assert events[0].startswith("fault: rejected chunk, holding") and events[-1] == "end: max_chunks"
    assert "/world/ee/left/chunk" not in rows
    assert len([r for r in rows["/plots/ee/left/x/measured"] if "step" in r]) == N_EXEC, "the hold is logged"
