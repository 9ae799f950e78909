"""The Python entry point (filmflow.run, open_run, Config.default, the demos), a run killed with
SIGKILL that still opens, one killed with SIGTERM that keeps its summary, the figures and the
movie of a run, and the version in every output."""

import json
import pathlib
import re
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

import filmflow
from filmflow import checkpoint
from filmflow.cli import main
from filmflow.config import CELLS_PER_EDGE, CELLS_PER_PROCESS_ZONE

ROOT = pathlib.Path(__file__).resolve().parents[1]

# the real model in about a second: flat substrate, 8^2 quarter cells, 3 steps
TINY = filmflow.Config.from_dict({
    "elastomer": {"radius": 0.28e-3}, "load": {"force": 3.7e-4},
    "domain": {"half_width": 80e-6, "cells": 16, "symmetry": "quarter"},
    "time": {"end": 3e-4, "initial_gap": 0.3e-6, "dt_initial": 1e-4, "dt_max": 1e-4},
    "output": {"every": 2},
})


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny") / "run"
    return filmflow.run(TINY, out=out, progress=False)


def test_run_in_three_lines_keeps_everything_in_memory(tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    result = filmflow.run(TINY, progress=False)
    ds, final = result.dataset, result.final_state
    assert result.out is None and list(tmp_path.iterdir()) == []  # the temporary run folder is gone
    assert result.summary["status"] == "completed" and result.summary["steps"] == 3
    assert ds.sizes["time"] == 4 and float(ds["time"][-1]) == final.time == pytest.approx(3e-4)
    np.testing.assert_array_equal(ds["h"].isel(time=-1).values.T, final.h)
    np.testing.assert_array_equal(ds["p"].isel(time=-1).values.T, final.p)
    assert filmflow.Config.from_toml_string(ds.attrs["config"]) == TINY


def test_a_run_on_disk_opens_in_one_call_as_it_was_returned(tiny_run):
    again = filmflow.open_run(tiny_run.out)
    assert again.identical(tiny_run.dataset)
    assert tiny_run.summary["dataset"] == "run.nc" and tiny_run.summary["snapshots"] == [0, 2, 3]
    assert tiny_run.summary["filmflow_version"] == filmflow.__version__


def test_config_entry_points(tmp_path):
    assert filmflow.Config.default() == filmflow.Config()
    path = tmp_path / "c.toml"
    path.write_text(TINY.to_toml())
    assert filmflow.api._as_config(path) == TINY and filmflow.api._as_config(TINY.to_dict()) == TINY
    with pytest.raises(ValueError, match="config must be a Config"):
        filmflow.run(42)
    with pytest.raises(ValueError, match="resume=True needs"):
        filmflow.run(TINY, resume=True)


def test_demos_are_configs_and_the_dewetting_one_is_resolved():
    assert filmflow.demos.squeeze() == filmflow.demo_config()
    cfg = filmflow.demos.dewetting()
    assert cfg.warnings() == []
    dx = cfg.domain.dx
    assert cfg.substrate.edge_width / dx >= CELLS_PER_EDGE
    zone = cfg.elastomer.contact_modulus * cfg.wetting.precursor**2 / cfg.wetting.spreading_energy
    assert zone / dx >= CELLS_PER_PROCESS_ZONE
    assert cfg.hertz_peak_pressure == pytest.approx(145e3, rel=0.01)
    assert not cfg.substrate.flat and cfg.defect.enabled and cfg.time.stop_at_edge
    # pillars under the contact: more than one period across the contact radius
    assert cfg.hertz_contact_radius > cfg.substrate.period
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        from filmflow.coupling import CoupledFilm

        CoupledFilm.from_config(cfg)


def test_resolution_warning_is_shown_not_hidden(tmp_path):
    cfg = TINY.updated({"wetting": {"enabled": True, "precursor": 20e-9}, "time": {"end": 1e-4}})
    from filmflow.coupling import ResolutionWarning

    with pytest.warns(ResolutionWarning, match="contact-line zone"):
        filmflow.run(cfg, out=tmp_path / "w", progress=False)


def run_until_signalled(argv, out, ready, sig=signal.SIGTERM):
    """Run ``argv`` in a subprocess from the repository and send it ``sig`` once
    ``ready(open_run(out))`` holds (or after 90 s); returns (exit code, stderr)."""
    proc = subprocess.Popen(argv, cwd=ROOT, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            if (out / "run.nc").exists() and ready(filmflow.open_run(out)):
                break
            time.sleep(0.1)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    return proc.returncode, err


def snapshots_written(count):
    return lambda ds: ds["snapshot"].values.sum() >= count


def test_sigkill_leaves_a_run_that_opens_with_every_snapshot_written(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(TINY.updated({"time": {"end": 10.0}, "output": {"every": 1}}).to_toml())
    out = tmp_path / "run"
    code, _ = run_until_signalled([sys.executable, "-m", "filmflow.cli", "run", str(cfg), "--out", str(out),
                                   "--quiet"], out, snapshots_written(4), signal.SIGKILL)
    assert code == -signal.SIGKILL and not (out / "summary.json").exists()
    ds = filmflow.open_run(out)
    written = filmflow.snapshots(ds)
    assert written.sizes["time"] >= 4 and np.isfinite(written["h"].values).all()
    assert (np.diff(ds["time"].values) > 0).all() and ds["load"].values == pytest.approx(3.7e-4, rel=1e-6)


def test_sigterm_ends_a_python_api_run_with_its_summary_and_checkpoint(tmp_path):
    # filmflow.run in a script, as a batch system runs it: SIGTERM must leave what Ctrl-C leaves
    cfg = tmp_path / "c.toml"
    cfg.write_text(TINY.updated({"time": {"end": 10.0}, "output": {"every": 1}}).to_toml())
    out = tmp_path / "run"
    script = f"import filmflow; filmflow.run({str(cfg)!r}, out={str(out)!r}, progress=False)"
    code, err = run_until_signalled([sys.executable, "-c", script], out, snapshots_written(3))
    assert code != 0 and "Terminated" in err, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] >= 2
    assert checkpoint.load(out / "checkpoint.npz")["steps"] == summary["steps"]


def test_figures_and_movie_of_a_run_without_switching_the_backend(tiny_run, tmp_path):
    import matplotlib

    backend = matplotlib.get_backend()
    from filmflow.plots import movie, plot_run

    paths = plot_run(tiny_run.out)
    assert [p.name for p in paths] == ["map_h.png", "map_p.png", "dewetting.png", "profiles.png"]
    assert all(p.stat().st_size > 5000 for p in paths)
    import imageio.v3 as iio

    mp4 = movie(tiny_run.out)
    assert mp4.suffix == ".mp4"
    frames = iio.imread(mp4)
    assert len(frames) == 3 and frames.shape[1:] == (480, 640, 3)  # one frame per snapshot
    gif = movie(tiny_run.out, tmp_path / "m.gif")
    assert len(iio.imread(gif)) == 3
    assert matplotlib.get_backend() == backend


def test_no_backend_switching_or_pyplot_in_the_packages():
    for path in [*ROOT.glob("filmflow/*.py"), *ROOT.glob("elastic/*.py")]:
        text = path.read_text()
        assert not re.search(r"matplotlib\.use\(|import matplotlib\.pyplot|from matplotlib import pyplot", text), path


def test_version_on_both_commands():
    for command, module in (("filmflow", "filmflow.cli"), ("elastic", "elastic.cli")):
        done = subprocess.run([sys.executable, "-m", module, "--version"], cwd=ROOT, capture_output=True, text=True,
                              timeout=60, check=False)
        assert done.returncode == 0 and re.fullmatch(rf"{command} \S+\n", done.stdout)
    assert filmflow.__version__ in subprocess.run([sys.executable, "-m", "filmflow.cli", "--version"], cwd=ROOT,
                                                  capture_output=True, text=True, timeout=60, check=False).stdout
    with pytest.raises(SystemExit):
        main(["--version"])


def test_paper_figures_from_run_folders(tiny_run, tmp_path):
    import shutil

    from filmflow.plots import FIGURES

    shutil.copytree(tiny_run.out, tmp_path / "dp025")
    for number, figure in FIGURES.items():
        options = {"levels": (5, 10)} if number == 5 else {}
        (path,) = figure(tmp_path, ["dp025"], **options)
        assert path.name == f"figure{number}.png" and path.stat().st_size > 5000


@pytest.mark.slow
def test_dewetting_demo_grows_a_dry_spot_on_the_pillars(tmp_path):
    # its wall time is a benchmark's (the demo's docstring), not a test's
    assert main(["demo", "--case", "dewetting", "--out", str(tmp_path), "--quiet"]) == 0
    ds = filmflow.open_run(tmp_path)
    summary = (tmp_path / "summary.json").read_text()
    assert '"status": "completed"' in summary and "contact edge" in summary
    spot = ds["A_spot"].values
    nucleated = np.flatnonzero(spot > 0)[0]
    # it nucleates after the start, grows, and ends as large as the contact spot
    assert nucleated > 0 and spot[-1] > 5 * spot[nucleated]
    assert max(ds["r_cl_axis"].values[-1], ds["r_cl_diagonal"].values[-1]) >= ds["contact_radius"].values[-1]
    for name in ("map_h.png", "dewetting.png", "profiles.png"):
        assert (tmp_path / name).exists()


@pytest.mark.parametrize("argv, words", [
    (["movie", "RUN", "--fps", "0"], "--fps must be > 0, got 0"),
    (["movie", "RUN", "--out", "m.avi"], "--out must end in .mp4 or .gif"),
    (["plot", "NOWHERE"], "no run in"),
    (["run", "NOWHERE.toml", "--out", "RUN", "--resume", "--overwrite"], "cannot read"),
])
def test_plot_movie_resume_bad_input_exits_2(tiny_run, tmp_path, capsys, argv, words):
    argv = [str(tiny_run.out) if a == "RUN" else str(tmp_path / a) if a.startswith("NOWHERE") else a for a in argv]
    assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_resume_of_a_completed_run_or_with_overwrite_is_refused(tiny_run, tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(TINY.to_toml())
    assert main(["run", str(cfg), "--out", str(tiny_run.out), "--resume"]) == 2
    assert "has completed; there is nothing to resume" in capsys.readouterr().err
    assert main(["run", str(cfg), "--out", str(tiny_run.out), "--resume", "--overwrite"]) == 2
    assert "cannot be combined with --overwrite" in capsys.readouterr().err
