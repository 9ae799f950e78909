"""3D finite-element check (scikit-fem) of the bonded layer and of the unit-cell punch."""

import math

import numpy as np
import pytest

pytest.importorskip("skfem")

from elastic import contact_modulus, fem, reference  # noqa: E402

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
    # measured (mixed P2-P1): 0.8% at d/8, 0.1% at d/16, 0.03% at d/24: ~h^3
    coarse = np.abs(fourier_mode_error(D / 8, poisson)).max()
    fine = np.abs(fourier_mode_error(D / 16, poisson)).max()
    assert coarse < 0.012
    assert fine < 0.0015
    assert fine < coarse / 3
