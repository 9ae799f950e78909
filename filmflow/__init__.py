"""The liquid film between a soft sphere and a rigid pillar array: configuration, the coupled
film-elastomer step (``filmflow.coupling``), diagnostics, output and the time-stepping driver.
SI units. The Python entry point::

    import filmflow
    result = filmflow.run(filmflow.demos.dewetting(), out="dewetting")   # -> RunResult
    ds = filmflow.open_run("dewetting")                                   # -> xarray.Dataset

Only the light modules are imported here; ``filmflow.driver`` and the FiPy numerics are
imported when a run starts.
"""

from . import demos
from ._version import __version__
from .api import RunResult, open_run, run
from .config import Config, ResolutionWarning, demo_config, load_config
from .io import snapshots, unfold
from .state import FilmState, StepResult

__all__ = [
    "Config",
    "FilmState",
    "ResolutionWarning",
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
