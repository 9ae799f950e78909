"""Unit-cell contact mechanics of the pillar array (issue 3): force balance, linearity of case 1,
the (d_p - 2 r_p)^2 scaling, hard wall vs penalty, critical forces and the dry-contact
extents, the layer's absolute level, bad input and the command line."""

import json
import math

import numpy as np
import pytest
import scipy.optimize

import elastic
from elastic import unitcell
from elastic.cli import main
from conftest import assert_traction_makes_displacement

D17 = 17e-6
RP = 3.5e-6
E_STAR = elastic.contact_modulus(1.365e6, 0.499)


def test_case1_force_balance_punch_and_symmetry():
    r = elastic.solve_unitcell(period=D17, pressure=3e4, height=math.inf, cells=64)
    assert r.converged
    n = r.cells
    # equilibrium of the returned fields (mean(q) = p_av and F_p = p_av d_p^2 hold by the
    # solver's construction and are not asserted)
    op = elastic.PeriodicHalfSpace((n, n), (D17, D17), 1.365e6, 0.499)
    assert_traction_makes_displacement(op, r.traction, r.displacement)
    top = np.isinf(r.topography)
    assert (r.traction[~top] == 0).all() and (r.traction[top] > 0).all()
    # flat punch: w = delta on the whole top
    assert np.ptp(r.displacement[top]) <= 1e-5 * np.ptp(r.displacement)
    assert r.displacement[n // 2, n // 2] == r.delta
    # the cell's mirror symmetries x <-> y and x -> -x (about beta)
    w = r.displacement
    assert np.allclose(w, w.T, atol=1e-6 * np.ptp(w))
    assert np.allclose(w, np.roll(w[::-1], 1, axis=0), atol=1e-6 * np.ptp(w))
    assert r.protrusion_beta > r.protrusion_alpha > 0
    assert not r.contact_at_beta and r.base_contact_fraction == 0 and r.s_cl_axis == 0


def test_case1_delta_is_linear_in_pressure():
    a = elastic.solve_unitcell(period=D17, pressure=1e4, height=math.inf, cells=64)
    b = elastic.solve_unitcell(period=D17, pressure=3.7e4, height=math.inf, cells=64)
    # linear problem solved to rtol 1e-6 of the displacement range
    for key in ("delta", "protrusion_alpha", "protrusion_beta"):
        assert getattr(b, key) == pytest.approx(3.7 * getattr(a, key), rel=1e-5)


def test_case1_protrusion_scales_as_gap_width_squared_for_sparse_arrays():
    # d_p >> 2 r_p: an isolated flat punch, delta + dz -> F_p / (2 r_p E*) = p_av d_p^2 / (2 r_p E*)
    p = 1e4
    ratio, prot = [], []
    for d in (25e-6, 50e-6, 100e-6):
        r = elastic.solve_unitcell(period=d, pressure=p, height=math.inf, cells=256)
        prot.append(r.protrusion_beta)
        ratio.append(r.protrusion_beta / (p * d**2 / (2 * RP * E_STAR)))
    # the periodic images lower the protrusion by a relative O(r_p / d_p): ratio rises to 1
    assert ratio[0] < ratio[1] < ratio[2] < 1.0
    assert ratio[2] > 0.95, ratio   # measured 0.971
    exponent = math.log(prot[2] / prot[1]) / math.log((100e-6 - 2 * RP) / (50e-6 - 2 * RP))
    assert 1.8 < exponent < 2.05, exponent   # measured 1.885, tending to 2


def test_hard_wall_keeps_protrusion_below_pillar_height_and_balances_force():
    r = elastic.solve_unitcell(period=D17, pressure=1e5, contact="hard", cells=64)
    assert r.converged
    op = elastic.PeriodicHalfSpace((r.cells, r.cells), (D17, D17), 1.365e6, 0.499)
    assert_traction_makes_displacement(op, r.traction, r.displacement)
    # complementarity, from the fields: no penetration, no traction where the gap is open
    scale = np.ptp(r.displacement)
    assert r.gap.min() >= -1e-6 * scale and np.abs(r.gap[r.traction > 0]).max() <= 1e-6 * scale
    assert (r.traction >= 0).all()
    assert r.protrusion_beta <= 1e-6 * (1 + 1e-6) and r.protrusion_alpha <= 1e-6 * (1 + 1e-6)
    assert r.contact_at_beta and r.contact_at_alpha
    assert r.s_cl_axis == D17 / 2   # the axis contact ends at alpha, d_p/2


def test_penalty_converges_to_hard_wall_as_stiffness_grows():
    kw = dict(period=D17, pressure=5e4, cells=64)
    hard = elastic.solve_unitcell(contact="hard", **kw)
    diffs = []
    for c_f in (1e17, 1e18, 1e19):
        pen = elastic.solve_unitcell(contact="penalty", stiffness=c_f, **kw)
        assert pen.converged
        diffs.append(abs(pen.protrusion_beta - hard.protrusion_beta))
    # overlap ~ (q / C_f)^(2/3): each decade of C_f shrinks the difference by 10^(2/3) = 4.6
    assert diffs[0] > diffs[1] > diffs[2]
    assert diffs[0] / diffs[1] == pytest.approx(10 ** (2 / 3), rel=0.25), diffs
    assert diffs[2] < 1e-3 * hard.protrusion_beta


def test_critical_forces_ordered_and_contact_extents():
    kw = dict(period=D17, cells=64, contact="hard")
    cf = elastic.critical_forces(**kw)
    assert 0 < cf["F1"] < cf["F2"]
    p1, p2 = cf["p1"], cf["p2"]
    # bracketed to 1%: just below F1 no base contact, just above it contact at beta only
    below = elastic.solve_unitcell(pressure=0.99 * p1, **kw)
    above = elastic.solve_unitcell(pressure=1.01 * p1, **kw)
    assert not below.contact_at_beta and above.contact_at_beta and not above.contact_at_alpha
    assert elastic.solve_unitcell(pressure=0.99 * p2, **kw).contact_at_alpha is False
    at2 = elastic.solve_unitcell(pressure=1.01 * p2, **kw)
    assert at2.contact_at_alpha and at2.s_cl_axis == D17 / 2
    # s_cl grows with the force; along the axis it stops at d_p/2, along the diagonal it tends
    # to the base-plane edge of the pillar shoulder, sqrt(2)/2 d_p - r_base (r_base -> r_p as s_p -> 0)
    s_axis, s_diag = [], []
    for f in (1.02, 1.1, 1.3, 2.0, 10.0):
        r = elastic.solve_unitcell(pressure=f * p1, **kw)
        s_axis.append(r.s_cl_axis)
        s_diag.append(r.s_cl_diagonal)
    assert np.all(np.diff(s_axis) >= 0) and np.all(np.diff(s_diag) > 0)
    assert s_axis[-1] == D17 / 2
    assert s_diag[-1] < math.sqrt(2) / 2 * D17 - RP
    # at 10 F1 the contact fills the base up to the shoulder: the limit to 1% (the shoulder's
    # 0.01 h_p level is located by linear interpolation between diagonal samples, measured 0.2%)
    assert s_diag[-1] == pytest.approx(_diagonal_base_limit(D17, RP, 2.5e-6), rel=0.01)


def _diagonal_base_limit(period, radius, edge_width):
    """sqrt(2)/2 d_p - r_base, with z_p(r_base) = 0.01 h_p on the smoothed shoulder (the base-plane
    definition of the brief), solved independently of the library's constants."""
    def f(r):
        s = 2 * (radius - r) / edge_width
        return 0.5 + 15 * s / 16 - 5 * s**3 / 8 + 3 * s**5 / 16 - 0.01
    r_base = scipy.optimize.brentq(f, radius, radius + edge_width / 2)
    return math.sqrt(2) / 2 * period - r_base


def test_diagonal_extent_tends_to_paper_limit_for_sharp_pillars():
    # s_p = 0.5 um: the limit sqrt(2)/2 d_p - r_p is approached within the shoulder width
    r = elastic.solve_unitcell(period=D17, pressure=1e7, contact="hard", edge_width=0.5e-6, cells=160)
    limit = math.sqrt(2) / 2 * D17 - RP
    assert r.converged and limit - 0.5e-6 < r.s_cl_diagonal < limit


def test_bonded_layer_absolute_level_and_thick_limit():
    nu, H, p = 0.3, 5e-6, 1e4
    r = elastic.solve_unitcell(period=D17, pressure=p, height=math.inf, poisson=nu, thickness=H, cells=64)
    uniaxial = H * (1 + nu) * (1 - 2 * nu) / (1.365e6 * (1 - nu))
    assert r.displacement.mean() == pytest.approx(p * uniaxial, rel=1e-9)
    half = elastic.solve_unitcell(period=D17, pressure=p, height=math.inf, cells=64)
    thick = elastic.solve_unitcell(period=D17, pressure=p, height=math.inf, thickness=1e-3, cells=64)
    assert thick.protrusion_beta == pytest.approx(half.protrusion_beta, rel=1e-4)


@pytest.mark.parametrize("kwargs, match", [
    ({"radius": 9e-6}, "pillars overlap"),
    ({"radius": -1e-6}, "radius"),
    ({"period": 0.0}, "period"),
    ({"pressure": 0.0}, "pressure"),
    ({"pressure": -1e4}, "pressure"),
    ({"height": -1e-6}, "height"),
    ({"cells": 16}, r"cells across the pillar edge s_p .* use cells \(--cells\) >= 28"),
    ({"cells": 65}, "even integer"),
    ({"cells": 16, "height": math.inf}, r"pillar radius r_p .* >= 20"),
    ({"contact": "soft"}, "'hard' or 'penalty'"),
    ({"thickness": -1.0}, "thickness"),
    ({"period": math.inf}, "finite"),
])
def test_bad_input(kwargs, match):
    args = {"period": D17, "pressure": 1e4, "cells": 64, **kwargs}
    with pytest.raises(ValueError, match=match):
        elastic.solve_unitcell(**args)


def test_default_grid_resolves_the_edge():
    # 8 cells across s_p = 2.5 um, 16 across r_p = 3.5 um for tall pillars, powers of two >= 64
    assert unitcell.default_cells(D17) == 64
    assert unitcell.default_cells(100e-6) == 512
    assert unitcell.default_cells(100e-6, height=math.inf) == 512
    assert unitcell.default_cells(30e-6, height=math.inf) == 256
    assert elastic.solve_unitcell(period=D17, pressure=1e4).cells == 64


def test_cli_unitcell_json(capsys):
    assert main(["unitcell", "--period", "17e-6", "--pressure", "1e5", "--cells", "64", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in unitcell.SUMMARY_KEYS:
        assert key in out
    assert out["converged"] is True and out["contact_at_alpha"] is True
    # a thin layer: the library's answer for the same arguments
    lib = elastic.solve_unitcell(period=D17, pressure=1e5, cells=64).summary()
    assert {k: out[k] for k in ("delta", "protrusion_alpha", "s_cl_diagonal")} == \
        {k: lib[k] for k in ("delta", "protrusion_alpha", "s_cl_diagonal")}


def test_cli_unitcell_exits_1_when_not_converged(capsys):
    # p_av = 1e-30 Pa: the relative KKT residual stalls above rtol (measured 1.6e-5 after 2000)
    assert main(["unitcell", "--period", "17e-6", "--pressure", "1e-30", "--json"]) == 1
    captured = capsys.readouterr()
    assert json.loads(captured.out)["converged"] is False and "NOT converged" in captured.err


def test_cli_critical_forces_and_bad_input(capsys):
    assert main(["critical-forces", "--period", "17e-6", "--cells", "64", "--contact", "hard", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert 0 < out["F1"] < out["F2"]
    with pytest.raises(SystemExit) as exc:
        main(["unitcell", "--period", "17e-6", "--pressure", "1e5", "--cells", "16"])
    assert exc.value.code == 2
    assert "--cells" in capsys.readouterr().err


def test_cli_figures_quick(tmp_path, capsys):
    assert main(["figures", "--out", str(tmp_path), "--quick", "--cells", "64", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("fig9", "fig10a", "fig10b"):
        path = tmp_path / out[key].split("/")[-1]
        assert path.exists() and path.stat().st_size > 10_000
    f = out["critical_forces"]["17 um"]
    assert 0 < f["F1"] < f["F2"]


def test_cli_fem_check_passes_only_given_options(monkeypatch, capsys):
    # the FEM module is another piece of work: check the command's contract with a stand-in
    import sys
    import types

    calls = []
    fake = types.ModuleType("elastic.fem")

    def fem_check(**kwargs):
        calls.append(kwargs)
        point = {"delta": 1.0, "protrusion_alpha": 2.0, "protrusion_beta": 3.0}
        return {"spectral": point, "fem": point, "rel_error": 0.0}

    fake.fem_check = fem_check
    monkeypatch.setitem(sys.modules, "elastic.fem", fake)
    monkeypatch.setattr(elastic, "fem", fake, raising=False)
    assert main(["fem-check", "--period", "20e-6", "--pressure", "1e4", "--json"]) == 0
    assert calls == [{"period": 20e-6, "pressure": 1e4}]
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"spectral", "fem", "rel_error"}


def test_critical_forces_when_alpha_is_on_the_shoulder():
    # d_p/2 = 3.75 um < r_p + s_p/2: alpha sits on two pillar shoulders and is never base contact
    cf = elastic.critical_forces(period=7.5e-6, cells=64, contact="hard")
    assert cf["F1"] > 0 and cf["F2"] is None and "alpha lies on a pillar shoulder" in cf["note"]
