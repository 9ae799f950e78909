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


def assert_traction_makes_displacement(op, traction, displacement, rel=1e-9):
    """The displacement a contact solver returns is the one its traction produces,
    ``w = op.displacement(q)`` recomputed here, up to the rigid level (the mean of w is a
    rigid-body offset on periodic operators). The solver fixes mean(q) by rescaling, so
    asserting that mean would restate it; this equilibrium check can fail."""
    w = op.displacement(traction)
    scale = np.ptp(displacement)
    assert scale > 0
    assert np.abs((w - w.mean()) - (displacement - displacement.mean())).max() <= rel * scale


@pytest.fixture
def rng():
    return np.random.default_rng(20201)
