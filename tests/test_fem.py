"""3D finite-element check (scikit-fem) of the bonded layer and of the unit-cell punch."""

import math

import numpy as np
import pytest

from elastic import contact_modulus, fem, reference

D, H, E = 17e-6, 17e-6, 1.365e6


def fourier_mode_error(mesh_size, poisson, formulation="mixed", thickness=H):
    """Top displacement error of q = q0 [cos(kx) + cos(ky)], k = 2 pi / d, relative to the
    layer formula, at beta, alpha and the pillar centre (where w/w0 = 2, 0, -2)."""
    mesh = fem.cell_mesh(D, 3.5e-6, thickness, mesh_size=mesh_size, edge_size=mesh_size, grading=0)
    layer = fem.CellLayer(mesh, D, E, poisson, formulation=formulation)
    k, q0 = 2 * math.pi / D, 1e4
    u = layer.solve(load=layer.top_traction_load(lambda x, y: q0 * (np.cos(k * x) + np.cos(k * y))))
    w = layer.top_w(u, [(0, 0), (D / 2, 0), (D / 2, D / 2)])
    w0 = reference.fourier_mode_displacement(q0, k, contact_modulus(E, poisson), thickness=thickness,
                                             poisson=poisson)
    return (w - w0 * np.array([2.0, 0.0, -2.0])) / (2 * w0)


@pytest.mark.parametrize("poisson", [0.3, 0.499])
def test_fourier_mode_matches_layer_formula_and_converges(poisson):
    # measured (mixed P2-P1, nu = 0.499): 0.81% at d/8, 0.25% at d/12, 0.10% at d/16,
    # 0.03% at d/24 (~h^3); nu = 0.3: 0.40%, 0.19%, 0.10%
    coarse = np.abs(fourier_mode_error(D / 8, poisson)).max()
    fine = np.abs(fourier_mode_error(D / 12, poisson)).max()
    assert coarse < 0.012
    assert fine < 0.004
    assert fine < coarse / 1.8


def test_cell_mesh_fills_the_prism_and_has_the_points():
    mesh = fem.cell_mesh(D, 3.5e-6, H, mesh_size=D / 6)
    p, t = mesh.p, mesh.t
    a, b, c, d = (p[:, t[i]] for i in range(4))
    vol = np.abs(np.einsum("ij,ij->j", b - a, np.cross(c - a, d - a, axis=0))) / 6
    assert vol.min() > 0
    assert vol.sum() == pytest.approx(H * D**2 / 8, rel=1e-12)
    top = p[:, np.abs(p[2]) < 1e-15]
    for x, y in [(0, 0), (D / 2, 0), (D / 2, D / 2)]:
        assert np.hypot(top[0] - x, top[1] - y).min() < 1e-15
    # the punch edge is meshed: top vertices on the circle |r - P| = r_p
    rho = np.hypot(top[0] - D / 2, top[1] - D / 2)
    assert np.sum(np.abs(rho - 3.5e-6) < 1e-12) >= 4


def test_spectral_reference_agrees_with_solve_unitcell():
    import elastic

    ours = fem.spectral_flat_punch_cell(thickness=H, cells=128)
    theirs = elastic.solve_unitcell(period=D, radius=3.5e-6, height=math.inf, young=E, poisson=0.499,
                                    pressure=1e5, contact="hard", thickness=H, cells=128)
    for key in ("delta", "protrusion_alpha", "protrusion_beta"):
        assert getattr(theirs, key) == pytest.approx(ours[key], rel=1e-4)


def punch_errors(mesh_size, thickness=H, formulation="mixed", cells=512):
    spectral = fem.spectral_flat_punch_cell(thickness=thickness, cells=cells)
    f = fem.fem_flat_punch_cell(thickness=thickness, mesh_size=mesh_size, formulation=formulation)
    return np.array([f[k] / spectral[k] - 1 for k in ("delta", "protrusion_alpha", "protrusion_beta")])


def test_flat_punch_fem_matches_spectral_and_error_falls():
    # measured at H = d (spectral 512^2): -2.8%, -1.7%, -0.8% on delta at d/4, d/6, d/8;
    # the protrusions follow within 0.2%. The spectral value itself moves by ~0.2% from
    # 512^2 to 2048^2 (pixelated punch edge), which bounds what finer meshes can show.
    errors = [np.abs(punch_errors(D / div)).max() for div in (4, 6, 8)]
    assert errors[2] < 0.012
    assert errors[0] > errors[1] > errors[2]


@pytest.mark.slow
def test_flat_punch_error_keeps_falling():
    # measured (spectral 2048^2): -0.88%, -0.53%, -0.40% on delta at d/8, d/12, d/16
    errors = [np.abs(punch_errors(D / div, cells=2048)).max() for div in (8, 12, 16)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.006


def test_mixed_form_does_not_lock():
    # nu = 0.499: pure P2 displacement elements are 2.8% too stiff at d/8 (0.2% at nu = 0.3)
    mixed = punch_errors(D / 8)
    displacement = punch_errors(D / 8, formulation="displacement")
    assert np.abs(mixed[0]) < 0.5 * np.abs(displacement[0])


def test_fem_check_reports_both_solvers():
    out = fem.fem_check(thickness=H, mesh_size=D / 6, cells=256)
    for side in ("spectral", "fem"):
        assert set(out[side]) == {"delta", "protrusion_alpha", "protrusion_beta"}
    assert out["dofs"] > 1000 and out["wall_time"] > 0
    assert out["spectral_solver"] == "elastic.solve_unitcell"
    # both sides against the independent spectral punch (its own CG on the disc, not
    # elastic.contact): the report is about the right problem, and the FEM is within 3%
    ref_ = fem.spectral_flat_punch_cell(thickness=H, cells=256)
    for key in ("delta", "protrusion_alpha", "protrusion_beta"):
        assert out["spectral"][key] == pytest.approx(ref_[key], rel=1e-3)
        assert out["fem"][key] == pytest.approx(ref_[key], rel=0.03)
        assert out["rel_error"][key] == pytest.approx(out["fem"][key] / ref_[key] - 1, abs=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("ratio", [0.5, 1.0, 4.0])
def test_flat_punch_within_one_percent_at_d16(ratio):
    errors = punch_errors(D / 16, thickness=ratio * D, cells=1024)
    assert np.abs(errors).max() < 0.01
