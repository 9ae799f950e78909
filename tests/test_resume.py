"""Checkpoints and resume: a run killed with SIGKILL and resumed ends bit for bit where an
uninterrupted run ends (diagnostics, fields, counts); SIGTERM leaves a checkpoint of the last
step; a damaged checkpoint, or one of another configuration or version, is refused."""

import json
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from test_run_api import TINY

import filmflow
from filmflow import checkpoint as ckpt
from filmflow.cli import main
from filmflow.diagnostics import COLUMNS

ROOT = pathlib.Path(__file__).resolve().parents[1]

# the step size grows from 1e-5 s over 8 steps: a resume that restarted dt at dt_initial
# (or lost any other controller state) would take other steps
GROWING = TINY.updated({"time": {"end": 1.5e-3, "dt_initial": 1e-5, "dt_max": 1e-3}, "output": {"every": 2}})


def checkpoint_steps(out):
    try:
        return ckpt.load(out / "checkpoint.npz")["steps"]
    except ckpt.CheckpointError:
        return -1


def killed_run(config_path, out, min_steps, sig=signal.SIGKILL):
    """Start ``filmflow run`` in a subprocess and send ``sig`` once a checkpoint after at
    least ``min_steps`` accepted steps is on disk; returns the process's exit code."""
    proc = subprocess.Popen([sys.executable, "-m", "filmflow.cli", "run", str(config_path), "--out", str(out),
                             "--quiet"], cwd=ROOT, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if checkpoint_steps(out) >= min_steps:
                break
            time.sleep(0.05)
        proc.send_signal(sig)
        proc.communicate(timeout=60)
    finally:
        proc.kill()
    return proc.returncode


def assert_same_run(a, b):
    """Two run folders hold the same run, bit for bit (NaN where the other has NaN)."""
    da, db = filmflow.open_run(a), filmflow.open_run(b)
    assert da.sizes == db.sizes
    for name in (*COLUMNS, "h", "p", "w", "q", "apex", "snapshot"):
        np.testing.assert_array_equal(da[name].values, db[name].values, err_msg=name)
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    for key in ("status", "steps", "rejected", "iterations", "final_time", "snapshots"):
        assert sa[key] == sb[key], key


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "run"
    result = filmflow.run(GROWING, out=out, progress=False)
    assert result.summary["steps"] >= 8
    return out


def test_sigkill_mid_run_then_resume_is_bit_identical(reference, tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(GROWING.to_toml())
    out = tmp_path / "run"
    assert killed_run(cfg, out, min_steps=4) == -signal.SIGKILL
    assert not (out / "summary.json").exists()  # it was killed before the end
    after = checkpoint_steps(out)
    assert 4 <= after < json.loads((reference / "summary.json").read_text())["steps"]
    assert main(["run", str(cfg), "--out", str(out), "--resume", "--quiet"]) == 0
    assert_same_run(reference, out)
    assert json.loads((out / "summary.json").read_text())["resumed_after"] == after


def test_sigterm_checkpoints_the_last_step_and_resumes_identically(reference, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(GROWING.to_toml())
    out = tmp_path / "run"
    assert killed_run(cfg, out, min_steps=2, sig=signal.SIGTERM) == 143
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and checkpoint_steps(out) == summary["steps"]
    result = filmflow.run(GROWING, out=out, progress=False, resume=True)
    assert result.summary["status"] == "completed" and result.summary["resumed_after"] == summary["steps"]
    assert_same_run(reference, out)


@pytest.fixture
def stopped(reference, tmp_path):
    """A copy of the reference folder whose checkpoint is the one of an unfinished run."""
    import shutil

    out = tmp_path / "stopped"
    shutil.copytree(reference, out)
    (out / "summary.json").unlink()
    return out


def test_a_checkpoint_of_another_configuration_is_refused(stopped, capsys):
    other = GROWING.updated({"load": {"force": 3.0e-4}})
    with pytest.raises(ckpt.CheckpointError, match=r"another configuration \(load.force: 0.00037 in the checkpoint"):
        filmflow.run(other, out=stopped, resume=True, progress=False)
    path = stopped / "other.toml"
    path.write_text(other.to_toml())
    assert main(["run", str(path), "--out", str(stopped), "--resume"]) == 2
    assert "another configuration" in capsys.readouterr().err


def test_a_checkpoint_of_another_version_is_refused(stopped):
    data = ckpt.load(stopped / "checkpoint.npz")
    data["config"] = GROWING
    ckpt.save(stopped / "checkpoint.npz", {**data, "version": "0.0.1"})
    with pytest.raises(ckpt.CheckpointError, match="written by filmflow 0.0.1"):
        filmflow.run(GROWING, out=stopped, resume=True, progress=False)


@pytest.mark.parametrize("damage", ["truncate", "flip", "missing"])
def test_a_damaged_or_missing_checkpoint_is_refused(stopped, damage):
    path = stopped / "checkpoint.npz"
    raw = bytearray(path.read_bytes())
    if damage == "truncate":
        path.write_bytes(raw[: len(raw) // 2])
    elif damage == "flip":
        raw[len(raw) // 2] ^= 0xFF
        path.write_bytes(bytes(raw))
    else:
        path.unlink()
    words = "does not exist" if damage == "missing" else "damaged"
    with pytest.raises(ckpt.CheckpointError, match=words):
        filmflow.run(GROWING, out=stopped, resume=True, progress=False)


def test_interrupt_and_resume_of_a_pure_step_is_bit_identical_with_rejections(tmp_path):
    """The checkpoint mechanism on its own (driver, step controller, writer), with a test double
    whose step is a pure function of (state, dt): steps the solver cannot do (dt > dt_converge)
    make rejections and the controller's failure ceiling part of the state to carry over."""
    from test_driver import ExponentialDecayDouble, config

    from filmflow.driver import run
    from filmflow.io import RunWriter
    from filmflow.stepcontrol import StepController

    cfg = config(end=0.3).updated({"output": {"every": 3}})

    def loose():  # a loose time tolerance asks for steps the solver cannot do
        return StepController(tolerance=0.5, dt_max=0.05)

    class Interrupted(ExponentialDecayDouble):
        def step(self, state, dt, guess=None):
            if len(self.calls) == 17:
                raise KeyboardInterrupt
            return super().step(state, dt, guess)

    with RunWriter(tmp_path / "ref", cfg) as w:
        ref = run(ExponentialDecayDouble(cfg, dt_converge=0.01), w, control=loose())
    with RunWriter(tmp_path / "run", cfg) as w, pytest.raises(KeyboardInterrupt):
        run(Interrupted(cfg, dt_converge=0.01), w, control=loose())
    saved = ckpt.load_matching(tmp_path / "run" / "checkpoint.npz", cfg)
    assert 0 < saved["steps"] < ref.steps and ref.rejected > 0
    with RunWriter(tmp_path / "run", cfg, resume_steps=saved["steps"], resume_snapshots=saved["snapshots"]) as w:
        resumed = run(ExponentialDecayDouble(cfg, dt_converge=0.01), w, control=loose(), checkpoint=saved)
    assert (resumed.steps, resumed.rejected, resumed.iterations) == (ref.steps, ref.rejected, ref.iterations)
    assert resumed.rejections == ref.rejections and len(ref.rejections) == ref.rejected
    assert resumed.wall_time_total > resumed.wall_time
    np.testing.assert_array_equal(resumed.final_state.h, ref.final_state.h)
    assert_same_run(tmp_path / "ref", tmp_path / "run")
