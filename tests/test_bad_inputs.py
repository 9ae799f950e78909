"""Every bad input is refused before any work and before any file is written: exit 2 on the
command line, ValueError in the library, one line naming the parameter, the value and the
allowed range.

The cases below are the single list behind docs/bad_inputs.md: the test runs them all and
checks that the committed table is the one they produce, so the table cannot drift from the
code. After changing a message, rewrite the table with

    FILMFLOW_WRITE_TABLE=1 python -m pytest tests/test_bad_inputs.py
"""

import contextlib
import io
import os
import pathlib

import pytest

from elastic.cli import main as elastic_main
from filmflow.cli import main as filmflow_main

TABLE = pathlib.Path(__file__).resolve().parent.parent / "docs" / "bad_inputs.md"

# a configuration every command accepts (the defaults on a coarse grid)
GOOD = "[domain]\ncells = 16\n"

# (what is wrong, TOML of the configuration): each is refused by `filmflow config --check`
# and, with the same message, by `filmflow run` before the output directory is made
CONFIGS = [
    ("a number written as a string", '[domain]\ncells = "64"\n'),
    ("an odd cell count", "[domain]\ncells = 63\n"),
    ("too few cells", "[domain]\ncells = 2\n"),
    ("a float where an integer is needed", "[domain]\ncells = 128.0\n"),
    ("Poisson ratio above 1/2", "[elastomer]\npoisson = 0.6\n"),
    ("negative modulus", "[elastomer]\nyoung = -1.0\n"),
    ("units inside the value", '[elastomer]\nyoung = "1 MPa"\n'),
    ("a number for a switch", "[elastomer]\nrigid = 1\n"),
    ("a misspelt choice", '[elastomer]\noperator = "fre"\n'),
    ("a misspelt key", "[domain]\ncell = 64\n"),
    ("a misspelt section", "[elastomr]\nyoung = 1e6\n"),
    ("not a number", "[liquid]\nviscosity = nan\n"),
    ("an infinite end time", "[time]\nend = inf\n"),
    ("first step above the largest", "[time]\ndt_initial = 10.0\n"),
    ("exponents in the wrong order", "[wetting]\nexponents = [2, 3]\n"),
    ("one exponent", "[wetting]\nexponents = [3]\n"),
    ("rigid sphere with the default Hertz start", "[elastomer]\nrigid = true\n"),
    ("rigid sphere with wetting", '[elastomer]\nrigid = true\n[time]\nstart = "undeformed"\n'
                                  "[wetting]\nenabled = true\n"),
    ("a defect without wetting", "[defect]\nenabled = true\n"),
    ("pillars the grid cannot resolve", "[substrate]\nperiod = 25e-6\nrows = 10\n"),
    ("an array larger than the domain", "[substrate]\nperiod = 25e-6\nrows = 16\n[domain]\ncells = 560\n"),
    ("overlapping pillars", "[substrate]\nperiod = 8e-6\nrows = 2\n[domain]\ncells = 560\n"),
    ("jitter as large as the pillars", "[substrate]\nperiod = 25e-6\nrows = 10\njitter_height = 1e-6\n"
                                       "[domain]\ncells = 560\n"),
    ("a domain smaller than the contact", "[domain]\nhalf_width = 100e-6\n"),
    ("a start drier than the precursor", "[wetting]\nenabled = true\nprecursor = 0.5e-6\n"),
    ("a precursor as thick as the pillars", "[substrate]\nperiod = 25e-6\nrows = 10\n[domain]\ncells = 560\n"
                                            "[wetting]\nenabled = true\nprecursor = 0.25e-6\n"),
    ("mirror symmetry with a random array", "[substrate]\nperiod = 25e-6\nrows = 10\njitter_position = 1e-6\n"
                                            '[domain]\ncells = 560\nsymmetry = "quarter"\n'),
    ("a defect outside the domain", "[wetting]\nenabled = true\n[defect]\nenabled = true\nx = 2e-4\n"),
    ("not TOML", "[domain\ncells = 64\n"),
]

# (what is wrong, command line): the files they need are made first (see run_case)
COMMANDS = [
    ("configuration file missing", ["filmflow", "config", "--check", "missing.toml"]),
    ("--out is a file", ["filmflow", "run", "good.toml", "--out", "a_file"]),
    ("--out under a file", ["filmflow", "run", "good.toml", "--out", "a_file/run"]),
    ("--out holds a run", ["filmflow", "run", "good.toml", "--out", "old_run"]),
    ("demo --out under a file", ["filmflow", "demo", "--out", "a_file/demo"]),
    ("paper --jobs 0", ["filmflow", "paper", "--figure", "7", "--out", "paper", "--jobs", "0"]),
    ("paper --out a file", ["filmflow", "paper", "--figure", "7", "--out", "a_file"]),
    ("compare --tolerances not numbers", ["filmflow", "compare", "good.toml", "--out", "cmp", "--tolerances",
                                          "1e-4,tight"]),
    ("compare --tolerances above 1", ["filmflow", "compare", "good.toml", "--out", "cmp", "--tolerances", "1e-4,2"]),
    ("compare negative --reference-tolerance", ["filmflow", "compare", "good.toml", "--out", "cmp",
                                                "--reference-tolerance=-1e-9"]),
    ("compare --out a file", ["filmflow", "compare", "good.toml", "--out", "a_file"]),
    ("compare --out under a file", ["filmflow", "compare", "good.toml", "--out", "a_file/cmp"]),
    ("elastic demo with 3 cells", ["elastic", "demo", "--cells", "3"]),
    ("elastic demo with an odd cell count", ["elastic", "demo", "--cells", "255"]),
    ("elastic demo of zero width", ["elastic", "demo", "--width", "0"]),
    ("elastic demo negative sphere radius", ["elastic", "demo", "--sphere-radius=-2e-3"]),
    ("elastic demo --out a file", ["elastic", "demo", "--cells", "16", "--out", "a_file"]),
    ("elastic figures --out under a file", ["elastic", "figures", "--quick", "--out", "a_file/figs"]),
    ("elastic unitcell negative pressure", ["elastic", "unitcell", "--period", "17e-6", "--pressure=-1e5"]),
    ("elastic unitcell odd cells", ["elastic", "unitcell", "--period", "17e-6", "--pressure", "1e5",
                                    "--cells", "63"]),
    ("elastic unitcell pillars overlap", ["elastic", "unitcell", "--period", "6e-6", "--pressure", "1e5"]),
]


def _setup(folder):
    """The files the commands refer to: a good configuration, a plain file, a finished run."""
    (folder / "good.toml").write_text(GOOD)
    (folder / "a_file").write_text("not a directory\n")
    (folder / "old_run").mkdir()
    (folder / "old_run" / "diagnostics.csv").write_text("time\n")


def _tree(folder):
    return sorted((str(p.relative_to(folder)), p.stat().st_size if p.is_file() else -1) for p in folder.rglob("*"))


def _call(argv):
    """Run one command in this process: (exit code, stderr)."""
    program, args = argv[0], argv[1:]
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = (filmflow_main if program == "filmflow" else elastic_main)(args)
        except SystemExit as stop:
            code = stop.code
    return code, err.getvalue()


def run_case(folder, argv):
    """Run ``argv`` in ``folder`` (made ready by _setup); returns (exit code, message) and
    asserts that nothing in the folder was created or changed."""
    before = _tree(folder)
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        code, err = _call(argv)
    finally:
        os.chdir(cwd)
    assert _tree(folder) == before, f"{' '.join(argv)} wrote files"
    lines = err.strip().splitlines()
    assert len(lines) == 1, f"{' '.join(argv)}: want one line, got {err!r}"
    return code, lines[0]


def _one_line(toml):
    return " ".join(line.strip() for line in toml.strip().splitlines())


def table_rows(folder):
    """[(what, input, message)] for every case, each checked (exit 2, one line, no file)."""
    rows = []
    for what, toml in CONFIGS:
        (folder / "case.toml").write_text(toml)
        code, check = run_case(folder, ["filmflow", "config", "--check", "case.toml"])
        assert code == 2, (what, check)
        code, run = run_case(folder, ["filmflow", "run", "case.toml", "--out", "new_run"])
        assert code == 2, (what, run)
        assert not (folder / "new_run").exists()
        # the same refusal from both commands
        assert check.split(": error: ", 1)[1] == run.split(": error: ", 1)[1], (check, run)
        rows.append((what, f"`{_one_line(toml)}` (config --check, run)", check))
    (folder / "case.toml").unlink()
    for what, argv in COMMANDS:
        code, message = run_case(folder, argv)
        assert code == 2, (what, message)
        rows.append((what, f"`{' '.join(argv)}`", message))
    return rows


def _cell(text):
    return text.replace("|", "\\|")  # a pipe would end the table cell


def render(rows):
    lines = ["# Bad inputs and what they get",
             "",
             "Every row was run by tests/test_bad_inputs.py, which writes this table and fails when",
             "it differs from the code's messages. Each input is refused with exit status 2 before",
             "any computation and before any file or directory is written; `filmflow run` gives",
             "the same message as `filmflow config --check` for every configuration. Paths are",
             "relative to a folder holding `good.toml` (a valid configuration), `a_file` (a plain",
             "file) and `old_run` (a finished run). The library raises `ValueError` with the same",
             "text (`Config.from_toml`, `filmflow.compare.compare`).",
             "",
             "| # | what is wrong | input | message |",
             "| --- | --- | --- | --- |"]
    for i, (what, given, message) in enumerate(rows, 1):
        lines.append(f"| {i} | {what} | {_cell(given)} | `{_cell(message)}` |")
    return "\n".join(lines) + "\n"


def test_every_bad_input_is_refused_before_any_file_and_the_table_is_current(tmp_path):
    _setup(tmp_path)
    rows = table_rows(tmp_path)
    assert len(rows) >= 25
    text = render(rows)
    if os.environ.get("FILMFLOW_WRITE_TABLE"):
        TABLE.write_text(text)
    assert TABLE.read_text() == text, "docs/bad_inputs.md is stale: rewrite it (see this module's docstring)"


@pytest.mark.parametrize("kwargs, words", [
    ({"tolerances": [1e-4, 0.0]}, ["tolerances", "0.0", "(0, 1)"]),
    ({"reference_tolerance": -1e-9}, ["reference_tolerance", "-1e-09", "(0, 1)"]),
    ({"tolerances": ["tight"]}, ["tolerances", "'tight'", "not a number"]),
])
def test_compare_refuses_bad_tolerances_before_building_anything(kwargs, words, monkeypatch, tmp_path):
    from filmflow import compare, coupling
    from filmflow.config import Config

    def no_model(config):
        raise AssertionError("the model was built before the tolerances were checked")

    monkeypatch.setattr(coupling.CoupledFilm, "from_config", staticmethod(no_model))
    with pytest.raises(ValueError) as err:
        compare.compare(Config.from_toml_string(GOOD), tmp_path / "out", **kwargs)
    assert all(w in str(err.value) for w in words), str(err.value)
    assert not (tmp_path / "out").exists()


def test_unwritable_parent_is_refused_with_one_line(tmp_path):
    # a directory where mkdir fails (read-only: not even root may write there)
    target = pathlib.Path("/proc/filmflow-run")
    code, message = run_case(tmp_path, ["filmflow", "demo", "--out", str(target)])
    assert code == 2 and "--out" in message and "not writable" in message, message
