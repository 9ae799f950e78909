"""The filmflow command line: configuration printing, input errors (exit 2 before any work),
a short run of the real model with its files and figures, a failing run (exit 1)."""

import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from test_run_api import run_until_signalled

from filmflow.cli import main
from filmflow.config import Config, demo_config, load_config
from filmflow.io import open_run, read_diagnostics

ROOT = pathlib.Path(__file__).resolve().parents[1]

# a real-model case that takes a few seconds: flat substrate, 8^2 quarter cells, 3 steps
TINY = """
[elastomer]
radius = 0.28e-3
[load]
force = 3.7e-4
[domain]
half_width = 80e-6
cells = 16
symmetry = "quarter"
[time]
end = 3e-4
initial_gap = 0.3e-6
dt_initial = 1e-4
dt_max = 1e-4
[output]
every = 2
"""


def test_print_defaults_round_trips(capsys, tmp_path):
    assert main(["config", "--print-defaults"]) == 0
    path = tmp_path / "defaults.toml"
    path.write_text(capsys.readouterr().out)
    assert load_config(path) == Config()
    assert main(["config", "--check", str(path)]) == 0
    assert "valid" in capsys.readouterr().out


def test_demo_print_config_is_accepted_by_run(capsys, tmp_path):
    assert main(["demo", "--print-config"]) == 0
    path = tmp_path / "demo.toml"
    path.write_text(capsys.readouterr().out)
    assert load_config(path) == demo_config()
    assert math.isfinite(demo_config().substrate.period) and demo_config().time.start == "hertz"


@pytest.mark.parametrize("text, words", [
    ("[domain]\ncell = 64\n", ["domain", "did you mean 'cells'"]),
    ("[substrate]\nperiod = 25e-6\n", ["does not resolve the pillars", "domain.cells >="]),
    ("[time\n", ["not valid TOML"]),
])
def test_bad_config_exits_2_before_any_work(capsys, tmp_path, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("filmflow run: error:")
    for word in words:
        assert word in err
    assert not out.exists()


def test_missing_config_and_existing_run_exit_2(capsys, tmp_path):
    assert main(["run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "cannot read" in capsys.readouterr().err
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "run.nc").write_text("")
    cfg = tmp_path / "c.toml"
    cfg.write_text(TINY)
    assert main(["run", str(cfg), "--out", str(tmp_path / "o")]) == 2
    assert "already holds a run" in capsys.readouterr().err


def test_run_real_model_writes_files_and_figures(capsys, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(TINY)
    out = tmp_path / "run"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    assert load_config(out / "config.toml") == load_config(cfg)
    d = read_diagnostics(out)
    assert d["time"][-1] == pytest.approx(3e-4) and len(d["time"]) == 4
    # the constant load is carried and no liquid is lost unaccounted
    assert d["load"] == pytest.approx(3.7e-4, rel=1e-6)
    total = d["volume"] + d["outflow_total"]
    assert total[-1] == pytest.approx(total[0], rel=1e-5)
    assert np.flatnonzero(open_run(out)["snapshot"].values).tolist() == [0, 2, 3]
    assert main(["plot", str(out)]) == 0
    for name in ("map_h.png", "map_p.png", "dewetting.png", "profiles.png"):
        assert (out / name).stat().st_size > 1000


def test_failing_run_exits_1_and_keeps_files(capsys, tmp_path):
    cfg = tmp_path / "c.toml"
    # one fixed-point iteration cannot converge, and dt may not shrink: the first step fails
    text = TINY.replace("dt_max = 1e-4", "dt_max = 1e-4\ndt_min = 1e-4") + "[solver]\nmax_iterations = 1\n"
    cfg.write_text(text)
    out = tmp_path / "run"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "run failed" in err and "dt_min" in err and "at t = 0 s" in err
    assert (out / "summary.json").exists() and len(read_diagnostics(out)["time"]) == 1
    assert open_run(out)["snapshot"].values.tolist() == [1]


def test_console_entry_point_as_module():
    done = subprocess.run([sys.executable, "-m", "filmflow.cli", "config", "--print-defaults"], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "[elastomer]" in done.stdout
    done = subprocess.run([sys.executable, "-m", "filmflow.cli", "demo"], cwd=ROOT, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2 and "--out" in done.stderr


def test_sigterm_keeps_the_last_state_and_a_summary(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(TINY.replace("end = 3e-4", "end = 10.0"))
    out = tmp_path / "run"
    code, err = run_until_signalled([sys.executable, "-m", "filmflow.cli", "run", str(cfg), "--out", str(out),
                                     "--quiet"], out, lambda ds: ds.sizes["time"] >= 3)
    assert code == 143 and "terminated" in err, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] >= 1
    assert np.flatnonzero(open_run(out)["snapshot"].values)[-1] == summary["steps"]


@pytest.mark.slow
def test_demo_runs_with_figures(tmp_path):
    # its wall time is a benchmark's (README), not a test's
    assert main(["demo", "--out", str(tmp_path), "--quiet"]) == 0
    for name in ("map_h.png", "dewetting.png", "profiles.png"):
        assert (tmp_path / name).exists()


def test_paper_bad_input_exits_2_before_any_work(capsys, tmp_path):
    assert main(["paper", "--figure", "7", "--out", str(tmp_path / "p"), "--jobs", "0"]) == 2
    assert "--jobs must be >= 1, got 0" in capsys.readouterr().err
    (tmp_path / "file").write_text("")
    assert main(["paper", "--figure", "5", "--out", str(tmp_path / "file"), "--setting", "small"]) == 2
    assert "is not a directory" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        main(["paper", "--figure", "6", "--out", str(tmp_path / "p")])
    assert exit_info.value.code == 2
    assert not (tmp_path / "p").exists()
