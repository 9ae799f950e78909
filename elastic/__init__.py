"""Elastic surface response of a soft solid: spectral (FFT) operators, analytic
reference solutions and contact mechanics. Knows nothing about liquids. SI units.

The operators and the unit-cell solver are loaded on first use (``elastic.FreeHalfSpace``):
importing a light module of the package (:mod:`elastic.reference`, :mod:`elastic.validation`,
:mod:`elastic.constants`) does not load the FFT operators and scipy's solvers, so that
filmflow's configuration can use the package's formulas and constants.
"""

import importlib

_EXPORTS = {
    "PeriodicHalfSpace": "operators", "FreeHalfSpace": "operators", "MirroredFreeHalfSpace": "operators",
    "BondedLayer": "operators", "contact_modulus": "reference", "solve_unitcell": "unitcell",
    "critical_forces": "unitcell",
}

__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
