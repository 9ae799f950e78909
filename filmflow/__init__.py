"""The liquid film between a soft sphere and a rigid pillar array: configuration, the coupled
film-elastomer step (``filmflow.coupling``), diagnostics, output and the time-stepping driver.
SI units.

Only the light modules are imported here; ``filmflow.driver``, ``filmflow.io`` and the FiPy
numerics are imported where they are used.
"""

from .config import Config, demo_config, load_config
from .state import FilmState, StepResult

__all__ = ["Config", "load_config", "demo_config", "FilmState", "StepResult"]
