"""The liquid film between a soft sphere and a rigid pillar array: configuration, the coupled
film-elastomer step (``filmflow.coupling``), diagnostics, output and the time-stepping driver.
SI units. The Python entry point::

    import filmflow
    result = filmflow.run(filmflow.demos.dewetting(), out="dewetting")   # -> RunResult
    ds = filmflow.open_run("dewetting")                                   # -> xarray.Dataset

Only the light modules are imported here; ``filmflow.driver`` and the FiPy numerics are
imported when a run starts.
"""

from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("filmflow")
except _metadata.PackageNotFoundError:  # a source tree that was not installed
    __version__ = "0+unknown"

from . import demos
from .api import RunResult, open_run, run
from .config import Config, demo_config, load_config
from .io import snapshots, unfold
from .state import FilmState, StepResult

__all__ = [
    "Config",
    "FilmState",
    "RunResult",
    "StepResult",
    "__version__",
    "demo_config",
    "demos",
    "load_config",
    "open_run",
    "run",
    "snapshots",
    "unfold",
]
