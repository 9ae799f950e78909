"""The calibration study's reduction of a run (filmflow.calibration.metrics) on synthetic
axisymmetric histories whose answers are known: a spot r = c (t - t0)^beta, a dry band outside it
that the front's liquid wets again before it arrives (not a merge), one that the spot reaches
(a merge at that step)."""

import math

import numpy as np
import pytest
import xarray as xr

from filmflow import calibration
from filmflow.diagnostics import dry_threshold

CONFIG = calibration.case(2.95e-3, (4.0, 3.0), 50e-9)
A = 250e-6
R = np.arange(0.3125e-6, 400e-6, 0.625e-6)
T_NUC = 0.15
SPEED = 4e-6  # m / s^1.5


def history(band, beta=1.5, swallow=None):
    """Rows and h profiles: the spot grows as SPEED (t - T_NUC)^beta up to A; ``band(t, r_cl)``
    gives the (inner, outer) radii (m) of a dry band outside it, or None; ``swallow`` = (inner,
    outer): once the spot reaches inner, its radius is at least outer (it took the band in)."""
    times = np.linspace(0.0, 20.0, 401)
    wet, dry = 300e-9, 50e-9
    scale = SPEED * 15.0 ** (1.5 - beta)  # every beta reaches ~A at about the same time
    r_cl = np.where(times > T_NUC, np.minimum(scale * np.maximum(times - T_NUC, 0) ** beta, A), 0.0)
    if swallow is not None:
        r_cl = np.where(r_cl >= swallow[0], np.maximum(r_cl, swallow[1]), r_cl)
    threshold = dry_threshold(CONFIG)
    h = np.full((len(times), 1, len(R)), wet)
    a_dry, a_spot = np.zeros(len(times)), np.zeros(len(times))
    for k, (t, rc) in enumerate(zip(times, r_cl)):
        h[k, 0, R < rc] = dry
        b = band(t, rc)
        if b is not None:
            h[k, 0, (R >= b[0]) & (R <= b[1])] = dry
        ring = 2 * np.pi * R * (R[1] - R[0])
        a_dry[k] = ring[h[k, 0] < threshold].sum()
        a_spot[k] = ring[R < rc].sum()
    ds = xr.Dataset(
        {"h": (("time", "y", "x"), h), "r_cl_axis": ("time", r_cl), "r_cl_diagonal": ("time", r_cl),
         "A_dry": ("time", a_dry), "A_spot": ("time", a_spot), "contact_radius": ("time", np.full(len(times), A))},
        coords={"time": times, "x": R, "y": [0.0]})
    return ds


def test_a_rim_band_wetted_again_ahead_of_the_front_is_not_a_merge():
    # the band opens at the rim at 3 s, widens inwards to 0.6 a, then recedes ahead of the front
    def band(t, rc):
        if t < 3.0:
            return None
        inner = max(0.6 * A, rc + 20e-6) if t > 8 else A - (A - 0.6 * A) * (t - 3) / 5
        return (inner, A) if inner < A else None

    m = calibration.metrics(history(band), CONFIG)
    assert m["t_merge"] is None
    assert m["own_fraction"] == pytest.approx(1.0)
    assert m["t_outside"] == pytest.approx(3.0, abs=0.06)
    assert m["ahead_fraction"] == pytest.approx(0.6, abs=0.01)
    # the first dry ring: when the spot reaches the first ring centre
    assert m["t_nuc"] == pytest.approx(T_NUC + (R[0] / SPEED) ** (1 / 1.5), abs=0.06)
    assert m["growth_exponent"] > 1.2  # accelerating


def test_the_growth_exponent_tells_acceleration_from_deceleration():
    # beta is fitted against t - t_nuc of the detected nucleation, as the paper's Fig. 7b plots
    fast = calibration.metrics(history(lambda t, rc: None, beta=1.5), CONFIG)["growth_exponent"]
    slow = calibration.metrics(history(lambda t, rc: None, beta=0.6), CONFIG)["growth_exponent"]
    assert fast > 1.2 and slow < 0.8, (fast, slow)


def test_a_spot_that_reaches_a_dry_band_merges_there():
    # a band fixed at 100-120 um from 2 s: the spot (r = 4 (t - 0.15)^1.5 um) reaches it at 8.7 s
    m = calibration.metrics(history(lambda t, rc: (100e-6, 120e-6) if t >= 2 else None,
                                    swallow=(100e-6, 120e-6)), CONFIG)
    t_reach = T_NUC + (100e-6 / SPEED) ** (1 / 1.5)
    assert m["t_merge"] == pytest.approx(t_reach, abs=0.06)
    assert m["own_fraction"] == pytest.approx(100e-6 / A, abs=0.03)
    # the speed of the own growth: from twice the defect radius to the band
    t0 = T_NUC + (2 * CONFIG.defect.radius / SPEED) ** (1 / 1.5)
    assert m["speed"] == pytest.approx((100e-6 - 10e-6) / (t_reach - t0), rel=0.05)


def test_the_criteria_and_the_zone():
    row = {"own_fraction": 0.9, "speed": 12e-6, "zone_cells": 2.46}
    assert calibration.passes(row) == {"own", "speed", "zone"}
    assert calibration.passes({"own_fraction": 0.5, "speed": 50e-6, "zone_cells": 1.2}) == set()
    w = CONFIG.wetting
    zone = CONFIG.elastomer.contact_modulus * w.precursor**2 / w.spreading_energy
    assert zone / calibration.PLANE_DX == pytest.approx(2.46, abs=0.01)
    assert math.isclose(CONFIG.wetting.spreading_energy, 2.95e-3)
