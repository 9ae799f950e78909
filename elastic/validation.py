"""Input validation of the elastic operators, public so that filmflow checks its own inputs
the same way: every bad input raises a ``ValueError`` that names the argument, its value and
the allowed range."""

import math

import numpy as np


def positive(name, value):
    """Return ``value`` as float, requiring a finite number > 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


def poisson_ratio(value):
    """Poisson ratio nu in (-1, 0.5]."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"poisson must be a number in (-1, 0.5], got {value!r}") from None
    if not (-1.0 < v <= 0.5):
        raise ValueError(f"poisson must lie in (-1, 0.5], got {value!r}")
    return v


def grid_shape(shape, minimum=2):
    """A 2-tuple of integers >= ``minimum``."""
    try:
        nx, ny = (int(n) for n in shape)
        ok = all(float(n) == int(n) for n in shape)
    except (TypeError, ValueError):
        raise ValueError(f"shape must be a pair of integers (nx, ny), got {shape!r}") from None
    if not ok or nx < minimum or ny < minimum:
        raise ValueError(f"shape must be two integers >= {minimum}, got {shape!r}")
    return nx, ny


def grid_lengths(lengths):
    """A pair of positive lengths (Lx, Ly) in metres."""
    try:
        lx, ly = lengths
    except (TypeError, ValueError):
        raise ValueError(f"lengths must be a pair (Lx, Ly) in m, got {lengths!r}") from None
    return positive("lengths[0]", lx), positive("lengths[1]", ly)


def field(name, array, shape):
    """A finite float64 array of the operator's grid shape."""
    a = np.asarray(array, dtype=np.float64)
    if a.shape != tuple(shape):
        raise ValueError(f"{name} must have the grid shape {tuple(shape)}, got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return a


def output_dir(name, path):
    """Check that directory ``path`` exists or can be created, and can take files, before any
    work; return it as a ``pathlib.Path``. Creates nothing: the nearest existing ancestor is
    probed with a temporary sub-directory that is removed at once."""
    import os
    import pathlib
    import tempfile

    path = pathlib.Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{name} {str(path)!r} exists and is not a directory")
    ancestor = path
    while not ancestor.exists():  # ends at "." or "/" at the latest
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(f"{name} {str(path)!r} cannot be created: {str(ancestor)!r} is a file, not a directory")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".write-probe-", dir=ancestor))
    except OSError as err:
        raise ValueError(f"{name} {str(path)!r} is not writable: cannot create a directory in "
                         f"{str(ancestor)!r} ({err.strerror})") from None
    return path
