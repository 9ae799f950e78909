"""The Python entry point: run a configuration and get its dataset back::

    import filmflow
    result = filmflow.run(filmflow.demos.dewetting(), out="dewet")
    result.dataset.h.isel(time=-1).plot()

:func:`run` builds the model, runs it with a :class:`filmflow.io.RunWriter` (into ``out``, or
a temporary directory that is removed afterwards) and returns a :class:`RunResult`;
:func:`open_run` opens a run directory on disk, finished or killed.
"""

import json
import pathlib
import tempfile
from dataclasses import dataclass

from .config import Config
from .io import CHECKPOINT, check_output_dir, open_run


@dataclass
class RunResult:
    """``dataset`` the run's xarray.Dataset (in memory); ``summary`` the summary.json dict;
    ``final_state`` the last accepted :class:`filmflow.state.FilmState`; ``out`` the run
    directory (None for a run kept in memory only)."""

    dataset: object
    summary: dict
    final_state: object
    out: pathlib.Path = None


def _as_config(config):
    if isinstance(config, Config):
        return config
    if isinstance(config, (str, pathlib.Path)):
        return Config.from_toml(config)
    if isinstance(config, dict):
        return Config.from_dict(config)
    raise ValueError(f"config must be a Config, a TOML path or a dict of sections, got {type(config).__name__}")


def model_for(config):
    """The model a configuration describes: the plane problem (filmflow.coupling.CoupledFilm)
    or, with ``domain.symmetry = "axisymmetric"``, the rings of filmflow.axisymmetric. FiPy is
    imported here, once the input is known good."""
    if config.domain.symmetry == "axisymmetric":
        from .axisymmetric import AxisymmetricFilm

        return AxisymmetricFilm.from_config(config)
    from .coupling import CoupledFilm

    return CoupledFilm.from_config(config)


def run(config, out=None, progress=True, overwrite=False, resume=False, checkpoint_every=None):
    """Run ``config`` (a Config, a TOML path or a dict of sections) and return a :class:`RunResult`.

    ``out``: the run directory (None: a temporary one, removed once the dataset is in memory);
    ``progress``: a tqdm progress bar; ``overwrite``: replace a run already in ``out``;
    ``resume``: continue the killed run in ``out`` from its checkpoint (which must match
    ``config`` and this version of filmflow); ``checkpoint_every``: accepted steps between
    checkpoints (default ``output.every``). A run that fails raises
    :class:`filmflow.driver.RunError` (its ``summary`` says what was done; files are kept). In
    the main thread SIGTERM ends the run as Ctrl-C does (:class:`filmflow.io.Terminated`, a
    KeyboardInterrupt), after the last state, checkpoint and summary.json are written.
    Resolution warnings (:class:`filmflow.coupling.ResolutionWarning`) are shown, not hidden.
    """
    config = _as_config(config)
    if out is None:
        if resume:
            raise ValueError("resume=True needs the run directory out=...")
        with tempfile.TemporaryDirectory(prefix="filmflow-") as tmp:
            result = run(config, tmp, progress=progress, checkpoint_every=checkpoint_every)
        result.out = None
        return result
    out = pathlib.Path(out)
    from .checkpoint import load_matching

    if resume and (out / "summary.json").exists():
        status = json.loads((out / "summary.json").read_text()).get("status")
        if status == "completed":
            raise ValueError(f"the run in {str(out)!r} has completed; there is nothing to resume")
    checkpoint = load_matching(out / CHECKPOINT, config) if resume else None
    if not resume:
        check_output_dir(out, overwrite)
    from .driver import run as drive
    from .io import RunWriter, sigterm_as_interrupt

    model = model_for(config)
    continued = {} if checkpoint is None else {"resume_steps": checkpoint["steps"],
                                               "resume_snapshots": checkpoint["snapshots"]}
    extra = {k: v for k, v in (("checkpoint", checkpoint), ("checkpoint_every", checkpoint_every)) if v is not None}
    # a batch system's kill ends the run as Ctrl-C does: last state, checkpoint and summary kept
    with sigterm_as_interrupt(), RunWriter(out, config, overwrite=overwrite, **continued) as writer:
        summary = drive(model, writer, progress=progress, **extra)
    on_disk = json.loads((out / "summary.json").read_text())
    return RunResult(open_run(out), on_disk, summary.final_state, out)


__all__ = ["RunResult", "model_for", "open_run", "run"]
