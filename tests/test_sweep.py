"""Sweeps: the sweep file (product and zip of dotted keys, errors before any work), the table
(CSV and a Dataset with the swept keys as dimensions), and a real Dask LocalCluster of 2 worker
processes running 4 cases of the real model, one made to fail, then re-run on a running scheduler
given by address, with finished cases reused and a killed one resumed."""

import csv
import json
import signal

import numpy as np
import pytest
from test_resume import assert_same_run, killed_run
from test_run_api import TINY

from filmflow.cli import main
from filmflow.config import Config
from filmflow.sweep import load_sweep, make_sweep, table_dataset

# the real model in ~2 s per case (6 steps, a checkpoint after each); dt_min = dt_initial so that
# a case with one fixed-point iteration fails at its first step
BASE = TINY.updated({"time": {"end": 6e-4, "dt_min": 1e-4}, "output": {"every": 1}}).to_toml()


def write_sweep(tmp_path, body):
    (tmp_path / "case.toml").write_text(BASE)
    path = tmp_path / "sweep.toml"
    path.write_text('base = "case.toml"\n' + body)
    return path


def test_product_and_zip_of_dotted_keys(tmp_path):
    path = write_sweep(tmp_path, '[sweep]\n"load.force" = [3e-4, 3.7e-4]\n"substrate.seed" = [0, 1, 2]\n')
    sweep = load_sweep(path)
    assert len(sweep.cases) == 6 and sweep.keys == ("load.force", "substrate.seed")
    assert {(c.config.load.force, c.config.substrate.seed) for c in sweep.cases} == \
        {(f, s) for f in (3e-4, 3.7e-4) for s in (0, 1, 2)}
    base = Config.from_toml(tmp_path / "case.toml")
    assert all(c.config.updated({"load": {"force": 3.7e-4}, "substrate": {"seed": 0}}) == base for c in sweep.cases)
    zipped = make_sweep(base, {"load.force": [3e-4, 3.7e-4], "substrate.seed": [5, 6]}, mode="zip")
    assert [(c.config.load.force, c.config.substrate.seed) for c in zipped.cases] == [(3e-4, 5), (3.7e-4, 6)]
    assert len({c.name for c in sweep.cases}) == 6


@pytest.mark.parametrize("body, words", [
    ('[sweep]\n"load.force" = [3e-4, -1.0]\n', ["load.force = -1.0", "out of range"]),
    ('[sweep]\n"load.forse" = [3e-4]\n', ["forse", "did you mean 'force'"]),
    ('[sweep]\n"force" = [3e-4]\n', ["'section.key'"]),
    ('mode = "zip"\n[sweep]\n"load.force" = [3e-4]\n"substrate.seed" = [1, 2]\n', ["equal length"]),
    ('mode = "grid"\n[sweep]\n"load.force" = [3e-4]\n', ["'product' or 'zip'"]),
    ('[sweep]\n"load.force" = 3e-4\n', ["non-empty list"]),
    ('bogus = 1\n[sweep]\n"load.force" = [3e-4]\n', ["unknown key", "bogus"]),
])
def test_bad_sweep_files_are_refused_before_any_work(tmp_path, capsys, body, words):
    path = write_sweep(tmp_path, body)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err
    assert not (tmp_path / "out").exists()


def test_table_dataset_has_the_swept_keys_as_dimensions():
    sweep = make_sweep(Config(), {"load.force": [1e-3, 2e-3], "substrate.seed": [0, 1, 2]})
    rows = [{"case": c.name, **c.values, "status": "completed", "message": "", "t_nuc": 0.1 * i, "t_edge": None,
             **{f"anisotropy_{lv}": None for lv in (20, 40, 60, 80, 100)}, "steps": i, "wall_time": 1.0,
             "reused": False, "filmflow_version": "0.1.0"} for i, c in enumerate(sweep.cases)]
    ds = table_dataset(sweep, rows)
    assert ds["t_nuc"].dims == ("load.force", "substrate.seed") and ds["t_nuc"].shape == (2, 3)
    assert float(ds["t_nuc"].sel({"load.force": 2e-3, "substrate.seed": 1})) == pytest.approx(0.4)
    assert np.isnan(ds["t_edge"]).all() and ds["t_nuc"].attrs["units"] == "s"


def test_four_cases_on_a_local_cluster_one_failing_then_rerun_with_one_killed(tmp_path, capsys):
    path = write_sweep(tmp_path, 'mode = "zip"\n[sweep]\n"load.force" = [3.7e-4, 3.4e-4, 3.1e-4, 2.8e-4]\n'
                                 '"solver.max_iterations" = [60, 60, 1, 60]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "2"]) == 1
    captured = capsys.readouterr()
    with open(out / "summary.csv") as f:
        rows = list(csv.DictReader(f))
    assert "1 of 4 cases failed" in captured.err, [(r["case"], r["status"], r["message"]) for r in rows]
    assert [r["status"] for r in rows] == ["completed", "completed", "failed", "completed"]
    assert "dt_min" in rows[2]["message"] and rows[2]["load.force"] == "0.00031"
    from filmflow import __version__

    assert [r["filmflow_version"] for r in rows if r["status"] == "completed"] == [__version__] * 3
    for r in rows:
        summary = json.loads((out / r["case"] / "summary.json").read_text())
        assert summary["config"]["load"]["force"] == float(r["load.force"])
        if r["status"] == "completed":
            assert summary["steps"] == 6 and float(r["wall_time"]) > 0
    import xarray as xr

    with xr.open_dataset(out / "summary.nc", engine="h5netcdf") as f:
        table = f.load()
    assert table.sizes["case"] == 4 and list(table["status"].values) == [r["status"] for r in rows]
    first = (out / rows[0]["case"] / "run.nc").stat().st_mtime_ns

    # case 3 killed (SIGKILL) after 2 of its steps: its run as the first sweep left it is the reference
    killed = out / rows[3]["case"]
    killed.rename(tmp_path / "reference")
    (tmp_path / "case3.toml").write_text(json_config(tmp_path / "reference"))
    assert killed_run(tmp_path / "case3.toml", killed, min_steps=2) == -signal.SIGKILL
    assert not (killed / "summary.json").exists()

    # re-run on a scheduler already running (as dask-jobqueue would start one): finished cases
    # reused (files untouched), the failed one tried again, the killed one resumed
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert main(["sweep", str(path), "--out", str(out), "--scheduler", cluster.scheduler_address]) == 1
    with open(out / "summary.csv") as f:
        again = list(csv.DictReader(f))
    assert [r["reused"] for r in again] == ["True", "True", "False", "False"]
    assert [r["status"] for r in again] == [r["status"] for r in rows]
    assert (out / rows[0]["case"] / "run.nc").stat().st_mtime_ns == first
    assert json.loads((killed / "summary.json").read_text())["resumed_after"] >= 2
    assert_same_run(tmp_path / "reference", killed)


def json_config(run_dir):
    """The configuration of a run folder as TOML (from its summary.json)."""
    return Config.from_dict(json.loads((run_dir / "summary.json").read_text())["config"]).to_toml()


def test_a_case_started_afresh_keeps_the_run_it_replaces(tmp_path):
    # a changed configuration in a folder holding a run starts the case afresh: the earlier run
    # is moved to superseded/ (one kept), never deleted
    from filmflow.sweep import run_case

    out = tmp_path / "case"
    first = Config.from_toml_string(BASE)
    assert run_case(first, out)["status"] == "completed"
    second = first.updated({"load": {"force": 3.1e-4}})
    assert run_case(second, out)["status"] == "completed"
    kept = out / "superseded"
    assert Config.from_dict(json.loads((kept / "summary.json").read_text())["config"]) == first
    assert Config.from_dict(json.loads((out / "summary.json").read_text())["config"]) == second
    assert (kept / "run.nc").is_file()
    assert Config.from_toml_string((kept / "config.toml").read_text()) == first
    # the same configuration again is reused, the kept run untouched
    stamp = (kept / "run.nc").stat().st_mtime_ns
    assert run_case(second, out)["reused"]
    assert (kept / "run.nc").stat().st_mtime_ns == stamp
    # a third configuration: the second run is kept in place of the first
    assert run_case(first.updated({"load": {"force": 2.8e-4}}), out)["status"] == "completed"
    assert Config.from_dict(json.loads((kept / "summary.json").read_text())["config"]) == second
