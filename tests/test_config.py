"""Configuration: defaults, TOML round trip, validation messages, cross checks."""

import math

import pytest

from elastic import reference as ref

from filmflow.config import Config, demo_config, load_config


def test_defaults_keep_the_paper_contact_pressure():
    cfg = Config()
    # F = 1.5 mN on R = 0.56 mm: a ~ 70 um and p0 ~ 145 kPa (docs/model.md section 5)
    assert cfg.hertz_contact_radius == pytest.approx(70e-6, rel=0.01)
    assert cfg.hertz_peak_pressure == pytest.approx(145e3, rel=0.01)
    assert cfg.elastomer.contact_modulus == pytest.approx(1.818e6, rel=1e-3)
    assert math.isinf(cfg.substrate.period)
    # the formulas written out in config agree with the elastic references
    e_star = cfg.elastomer.contact_modulus
    a = ref.hertz_contact_radius(cfg.load.force, cfg.elastomer.radius, e_star)
    assert cfg.hertz_contact_radius == pytest.approx(a, rel=1e-14)
    assert cfg.hertz_peak_pressure == pytest.approx(ref.hertz_peak_pressure(a, cfg.elastomer.radius, e_star),
                                                    rel=1e-14)


@pytest.mark.parametrize("make", [Config, demo_config])
def test_toml_round_trip_is_exact(make, tmp_path):
    cfg = make()
    path = tmp_path / "c.toml"
    path.write_text(cfg.to_toml())
    assert load_config(path) == cfg


def test_every_key_is_commented_in_the_toml():
    text = Config().to_toml()
    lines = text.splitlines()
    keys = [i for i, line in enumerate(lines) if " = " in line and not line.startswith("#")]
    assert len(keys) == sum(len(vars(s)) for s in vars(Config()).values())
    assert all(lines[i - 1].startswith("# ") for i in keys)
    assert "period = inf" in text and "[m] pillar period" in text


def test_partial_file_takes_defaults_and_int_for_float(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[time]\nend = 2\n[substrate]\nperiod = inf\n")
    cfg = load_config(path)
    assert cfg.time.end == 2.0 and isinstance(cfg.time.end, float)
    assert cfg.domain == Config().domain


@pytest.mark.parametrize("data, words", [
    ({"domain": {"cell": 64}}, ["domain", "'cell'", "did you mean 'cells'"]),
    ({"elastomr": {}}, ["section", "'elastomr'", "did you mean 'elastomer'"]),
    ({"elastomer": {"poisson": 0.6}}, ["elastomer.poisson", "0.6", "(-1, 0.5]"]),
    ({"elastomer": {"young": -1.0}}, ["elastomer.young", "-1.0", "(0, inf)"]),
    ({"elastomer": {"young": "1 MPa"}}, ["elastomer.young", "number", "Pa"]),
    ({"elastomer": {"rigid": 1}}, ["elastomer.rigid", "true or false"]),
    ({"elastomer": {"operator": "fre"}}, ["elastomer.operator", "'free'", "'periodic'"]),
    ({"domain": {"cells": 127}}, ["domain.cells", "even", "127"]),
    ({"domain": {"cells": 128.0}}, ["domain.cells", "integer"]),
    ({"substrate": {"rows": 7}}, ["substrate.rows", "even"]),
    ({"liquid": {"viscosity": math.nan}}, ["liquid.viscosity", "nan"]),
    ({"time": {"end": math.inf}}, ["time.end", "inf"]),
    ({"time": {"dt_initial": 10.0}}, ["dt_initial", "dt_max"]),
    ({"time": {"spinodal_limit": -0.5}}, ["time.spinodal_limit", "-0.5", "[0, inf)"]),
    ({"wetting": {"exponents": [2, 3]}}, ["wetting.exponents", "n > m > 1"]),
    ({"wetting": {"exponents": [3]}}, ["wetting.exponents", "pair"]),
    ({"solver": {"tolerance": -1e-6}}, ["solver.tolerance", "-1e-06", "[0, 1)"]),
    ({"solver": {"tolerance": 1.0}}, ["solver.tolerance", "1.0", "[0, 1)"]),
])
def test_bad_values_name_the_key_value_and_range(data, words):
    with pytest.raises(ValueError) as err:
        Config.from_dict(data)
    for word in words:
        assert word in str(err.value)


def test_cross_check_pillar_resolution_names_the_fix():
    with pytest.raises(ValueError, match=r"does not resolve the pillars.*domain.cells >= 560"):
        Config.from_dict({"substrate": {"period": 25e-6, "rows": 10}})
    # the same array on a fine enough grid is accepted
    Config.from_dict({"substrate": {"period": 25e-6, "rows": 10}, "domain": {"cells": 560}})


def test_cross_check_array_must_fit_and_contact_spot_inside_domain():
    with pytest.raises(ValueError, match=r"array does not fit.*rows \* period"):
        Config.from_dict({"substrate": {"period": 25e-6, "rows": 16}, "domain": {"cells": 560}})
    with pytest.raises(ValueError, match=r"domain is too small.*Hertz contact radius"):
        Config.from_dict({"domain": {"half_width": 100e-6}})
    # a rigid sphere has no Hertz spot: no such check
    Config.from_dict({"domain": {"half_width": 100e-6}, "elastomer": {"rigid": True}, "time": {"start": "undeformed"}})


def test_pillars_must_not_overlap():
    with pytest.raises(ValueError, match="pillars overlap"):
        Config.from_dict({"substrate": {"period": 8e-6, "rows": 2}, "domain": {"cells": 560}})


def test_bad_file_errors_name_the_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[domain\ncells = 3\n")
    with pytest.raises(ValueError, match=r"bad.toml.*not valid TOML"):
        load_config(path)
    path.write_text("[domain]\ncells = 3\n")
    with pytest.raises(ValueError, match=r"bad.toml.*domain.cells"):
        load_config(path)
    with pytest.raises(ValueError, match="cannot read"):
        load_config(tmp_path / "missing.toml")


def test_updated_merges_and_validates():
    cfg = Config().updated({"domain": {"cells": 64}})
    assert cfg.domain.cells == 64 and cfg.domain.half_width == Config().domain.half_width
    with pytest.raises(ValueError, match="domain.cells"):
        cfg.updated({"domain": {"cells": 63}})


def test_sections_are_frozen():
    with pytest.raises(Exception):
        Config().domain.cells = 64


def test_spreading_energy_default_from_contact_angle():
    w = Config().wetting
    # gamma_L (1 - cos 30 deg) = 2.95 mJ/m^2 (docs/model.md section 3)
    assert w.spreading_energy == pytest.approx(2.95e-3, rel=2e-3)
    assert Config.from_dict({"wetting": {"adhesion_energy": 1e-2}}).wetting.spreading_energy == 1e-2


def test_solver_tolerance_follows_the_time_tolerance_unless_set():
    # solver.tolerance = 0 (the default) is a tenth of time.tolerance, CVODE's ratio; the model
    # is built with the value it resolves to, and it keeps following time.tolerance through
    # updated() and the TOML round trip; a value set is kept
    from filmflow.config import NONLINEAR_OVER_LOCAL_ERROR
    from filmflow.coupling import CoupledFilm

    cfg = Config.from_dict({"domain": {"cells": 16}})
    assert cfg.solver.tolerance == 0.0 and NONLINEAR_OVER_LOCAL_ERROR == 0.1
    assert cfg.solver.fixed_point_tolerance(cfg.time) == pytest.approx(1e-4, rel=1e-12)
    assert CoupledFilm.from_config(cfg).tolerance == pytest.approx(1e-4, rel=1e-12)
    loose = cfg.updated({"time": {"tolerance": 1e-2}})
    again = Config.from_toml_string(loose.to_toml())
    assert again == loose and CoupledFilm.from_config(again).tolerance == pytest.approx(1e-3, rel=1e-12)
    fixed = loose.updated({"solver": {"tolerance": 1e-6}})
    assert Config.from_toml_string(fixed.to_toml()) == fixed and CoupledFilm.from_config(fixed).tolerance == 1e-6
    # the file says what 0 means
    solver = cfg.to_toml().split("\n[solver]\n")[1]
    assert "\ntolerance = 0.0\n" in solver and "0 = follow time.tolerance" in solver
