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


def assert_film_equilibrium(model, state, rel=1e-8):
    """Equilibrium of a soft-sphere film state, from its fields: the traction q carried by the
    elastomer, put through the forward elastic map (the FFT convolution, not the traction
    solve that made it), gives back the state's displacement w (m), and q carries the load F
    (N). The model makes integral q dA = F exactly by choosing the apex, so the load alone
    would restate the code; w(q) fails if the traction solve, the unit-load split of the apex
    or the fold onto the quarter is wrong."""
    g = model.grid
    w = model.operator.displacement(g.unfold(state.q))
    expected = g.unfold(state.w)
    assert np.abs(w - expected).max() <= rel * np.ptp(expected)
    assert g.integral(state.q) == pytest.approx(model.force, rel=1e-9)


@pytest.fixture
def rng():
    return np.random.default_rng(20201)
