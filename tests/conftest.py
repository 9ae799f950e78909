import numpy as np
import pytest


def centred_grid(n, length):
    """Cell-centre coordinates of an n x n grid of side ``length`` centred on the origin."""
    x = (np.arange(n) + 0.5 - n / 2) * length / n
    X, Y = np.meshgrid(x, x, indexing="ij")
    return X, Y


def disc_fraction(X, Y, radius, dx, sub=8):
    """Area fraction of each cell inside the disc |r| <= radius (sub x sub midpoint samples)."""
    off = ((np.arange(sub) + 0.5) / sub - 0.5) * dx
    frac = np.zeros_like(X)
    for ox in off:
        for oy in off:
            frac += np.hypot(X + ox, Y + oy) <= radius
    return frac / sub**2


@pytest.fixture
def rng():
    return np.random.default_rng(20201)
