"""Run configuration: one frozen dataclass per TOML section, validated on construction.

A configuration file is TOML; every key is optional and takes the default written here.
SI units everywhere (Pa, m, s, N). ``Config.from_toml(path)`` reads and validates a file,
``Config.to_toml()`` writes the complete commented file back, and the two round-trip::

    >>> cfg = Config.from_dict({"domain": {"cells": 64}})
    >>> Config.from_toml_string(cfg.to_toml()) == cfg
    True

Every bad value raises ``ValueError`` naming ``section.key``, the value and the allowed range;
unknown sections and keys are errors too (with the near miss suggested), so a typo never
silently falls back to a default. Cross checks between sections (pillar resolution, contact
spot inside the domain, array inside the domain) run on the whole ``Config`` before any work.

``Config.warnings()`` lists what is valid but unwise (a contact-line zone the grid cannot resolve).
"""

import dataclasses
import difflib
import json
import math
import pathlib
import textwrap
import tomllib
from dataclasses import dataclass, field, fields

from elastic.reference import contact_modulus, hertz_contact_radius, hertz_peak_pressure

from .constants import (CONTACT_ANGLE, PILLAR_EDGE, PILLAR_HEIGHT, PILLAR_RADIUS, POISSON, SURFACE_TENSION,
                        VISCOSITY, YOUNG)
from .wetting import spreading_energy

# Cells required across the smooth pillar edge s_p for the topography to be resolved.
CELLS_PER_EDGE = 4
# The domain half width must exceed this multiple of the Hertz contact radius: the outer
# boundary (p = 0) has to lie where the film is thick.
DOMAIN_OVER_CONTACT = 1.5
# The precursor (dry) film must be thin against the pillar height.
PRECURSOR_OVER_PILLAR = 0.2
# Cells wanted across the contact-line zone E* h*^2 / W where Pi acts (docs/model.md section 5).
CELLS_PER_PROCESS_ZONE = 2.0
# solver.tolerance = 0 (the default) follows the time error: the fixed point is converged to this
# fraction of time.tolerance, the local error allowed per step. CVODE's ratio (its nonlinear
# convergence test, nlscoef = 0.1): the error the fixed point leaves in a step stays a tenth of
# the error the step is allowed, so it neither decides the step size through the error estimate
# nor asks for precision the step does not have. A fixed default did not follow time.tolerance:
# at 1e-6 against the default 1e-3 a hand-written paper-scale d_p = 25 um case stalled at its
# attainable precision and the step fell from 5e-7 to 2e-9 s, as reported (docs/numerics.md,
# "Default tolerances"). The paper settings set 1e-4, this ratio, explicitly.
NONLINEAR_OVER_LOCAL_ERROR = 0.1


class ResolutionWarning(UserWarning):
    """A configuration the grid resolves poorly (the messages of :meth:`Config.warnings`, and
    the rigid sphere's contact zone). Defined here, the lowest layer, so that the model
    modules that warn (coupling, fixedpoint, axisymmetric) import it without importing each
    other; re-exported as ``filmflow.ResolutionWarning`` and ``filmflow.coupling.ResolutionWarning``."""


def _param(default, unit, doc, *, low=None, high=None, low_open=True, high_open=False,
           allow_inf=False, choices=None, even=False):
    """A config key: default, unit and meaning (written as the TOML comment), allowed range.

    ``low``/``high`` bound numbers (open or closed ends); ``allow_inf`` admits +inf (e.g. a
    flat substrate's period); ``choices`` lists allowed strings; ``even`` requires an even int.
    """
    return field(default=default, metadata=dict(unit=unit, doc=doc, low=low, high=high, low_open=low_open,
                                                 high_open=high_open, allow_inf=allow_inf, choices=choices,
                                                 even=even))


def _range_text(meta):
    if meta["choices"]:
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    lo, hi = meta["low"], meta["high"]
    left = "(" if meta["low_open"] or lo is None else "["
    right = ")" if meta["high_open"] or hi is None else "]"
    hi_text = "inf" if hi is None else f"{hi:g}"
    if meta["allow_inf"] and hi is None:
        right = "]"
    return f"{left}{'-inf' if lo is None else f'{lo:g}'}, {hi_text}{right}"


def _coerce(section, f, value):
    """Check one value against its field's type and range; return it in canonical form."""
    meta, name = f.metadata, f"{section}.{f.name}"
    kind = f.type
    if kind is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{name} must be true or false, got {value!r}")
        return value
    if kind is str:
        if not isinstance(value, str) or value not in meta["choices"]:
            raise ValueError(f"{name} = {value!r} is not allowed; use {_range_text(meta)}")
        return value
    if kind is tuple:
        # the only list-valued key: the disjoining-pressure exponents [n, m]
        if (not isinstance(value, (list, tuple)) or len(value) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
            raise ValueError(f"{name} must be a pair of numbers [n, m], got {value!r}")
        return tuple(float(v) for v in value)
    unit = f" {meta['unit']}" if meta["unit"] else ""
    if kind is int:
        what = "an even integer" if meta["even"] else "an integer"
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{name} must be {what} in {_range_text(meta)}{unit}, got {value!r}")
        if meta["even"] and value % 2:
            raise ValueError(f"{name} must be {what} in {_range_text(meta)}{unit}, got {value!r}")
    elif isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number in {_range_text(meta)}{unit}, got {value!r}")
    else:
        value = float(value)
    if math.isnan(value) or (math.isinf(value) and not (meta["allow_inf"] and value > 0)):
        raise ValueError(f"{name} = {value!r} is not allowed; allowed range {_range_text(meta)}{unit}")
    lo, hi = meta["low"], meta["high"]
    bad_lo = lo is not None and (value <= lo if meta["low_open"] else value < lo)
    bad_hi = hi is not None and (value >= hi if meta["high_open"] else value > hi)
    if bad_lo or bad_hi:
        raise ValueError(f"{name} = {value!r} is out of range; allowed {_range_text(meta)}{unit}")
    return value


def _spreading_energy(adhesion_energy, surface_tension, contact_angle):
    """``adhesion_energy`` if set (> 0), else ``gamma_L (1 - cos theta)`` (J/m^2,
    filmflow.wetting.spreading_energy)."""
    if adhesion_energy > 0:
        return adhesion_energy
    return spreading_energy(contact_angle, surface_tension)


class _Section:
    """Validation shared by the section dataclasses: type and range of every field from its
    metadata, then the section's own ``_check`` (relations between its keys)."""

    name = ""

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, _coerce(self.name, f, getattr(self, f.name)))
        self._check()

    def _check(self):
        pass


@dataclass(frozen=True)
class ElastomerConfig(_Section):
    """[elastomer]: the soft sphere (paper: E = 1.365 MPa, nu = 0.499)."""

    name = "elastomer"
    young: float = _param(YOUNG, "Pa", "Young's modulus E", low=0)
    poisson: float = _param(POISSON, "", "Poisson ratio nu", low=-1, high=0.5)
    radius: float = _param(0.56e-3, "m", "sphere radius R (0.56 mm keeps the paper's p0 = 145 kPa at a = 70 um)",
                           low=0)
    rigid: bool = _param(False, "", "rigid sphere (no elastic deformation; Taylor squeeze film)")
    operator: str = _param("free", "", "elastic surface operator: free half-space or periodic cell",
                           choices=("free", "periodic"))

    @property
    def contact_modulus(self):
        """``E* = E / (1 - nu^2)`` (Pa)."""
        return contact_modulus(self.young, self.poisson)


@dataclass(frozen=True)
class LiquidConfig(_Section):
    """[liquid]: the film (paper: eta = 0.2646 Pa s)."""

    name = "liquid"
    viscosity: float = _param(VISCOSITY, "Pa s", "dynamic viscosity eta", low=0)


@dataclass(frozen=True)
class SubstrateConfig(_Section):
    """[substrate]: square pillar array centred on the origin (paper eqs 3-4); period = inf
    is a flat substrate (the other keys are then unused)."""

    name = "substrate"
    period: float = _param(math.inf, "m", "pillar period d_p (inf = flat substrate)", low=0, allow_inf=True)
    pillar_radius: float = _param(PILLAR_RADIUS, "m", "pillar radius r_p", low=0)
    pillar_height: float = _param(PILLAR_HEIGHT, "m", "pillar height h_p", low=0)
    edge_width: float = _param(PILLAR_EDGE, "m", "width s_p of the smoothed pillar edge", low=0)
    rows: int = _param(10, "", "pillar rows (= columns), even so that the origin is a unit-cell centre",
                       low=2, low_open=False, even=True)
    jitter_position: float = _param(0.0, "m", "imperfect array: pillar centres moved by up to +-this in x and y "
                                    "(uniform, seeded)", low=0, low_open=False)
    jitter_radius: float = _param(0.0, "m", "imperfect array: pillar radii r_p +- up to this (uniform)", low=0,
                                  low_open=False)
    jitter_height: float = _param(0.0, "m", "imperfect array: pillar heights h_p +- up to this (uniform)", low=0,
                                  low_open=False)
    seed: int = _param(0, "", "seed of the random jitter (pillars and contact-angle field)", low=0,
                       low_open=False)

    @property
    def flat(self):
        return math.isinf(self.period)

    @property
    def jittered(self):
        return not self.flat and (self.jitter_position > 0 or self.jitter_radius > 0 or self.jitter_height > 0)

    def _check(self):
        if self.flat:
            return
        widest = self.pillar_radius + self.jitter_radius + self.edge_width / 2
        if widest + self.jitter_position > self.period / 2:
            raise ValueError(
                f"substrate: pillars overlap: pillar_radius + jitter_radius + edge_width/2 + jitter_position = "
                f"{widest + self.jitter_position:g} m exceeds period/2 = {self.period / 2:g} m; "
                f"use a larger period, smaller pillars or less jitter")
        if self.jitter_radius >= self.pillar_radius:
            raise ValueError(f"substrate.jitter_radius = {self.jitter_radius:g} m must be < pillar_radius = "
                             f"{self.pillar_radius:g} m")
        if self.jitter_height >= self.pillar_height:
            raise ValueError(f"substrate.jitter_height = {self.jitter_height:g} m must be < pillar_height = "
                             f"{self.pillar_height:g} m")


@dataclass(frozen=True)
class LoadConfig(_Section):
    """[load]: constant normal force on the sphere (the experiment's dead load)."""

    name = "load"
    force: float = _param(1.5e-3, "N", "normal force F (1.5 mN: Hertz a = 70 um, p0 = 145 kPa at the defaults)",
                          low=0)


@dataclass(frozen=True)
class DomainConfig(_Section):
    """[domain]: the square [-L, L]^2 of the film, cells per side of the full square;
    symmetry = "quarter" solves [0, L]^2 (cells/2 per side) with mirror planes;
    symmetry = "axisymmetric" solves the flat substrate on the radius 0 <= r <= L (cells/2 rings
    of the same dx; filmflow.axisymmetric)."""

    name = "domain"
    half_width: float = _param(1.75e-4, "m", "half width L of the square domain [-L, L]^2", low=0)
    cells: int = _param(128, "", "cells per side of the full domain", low=4, low_open=False, even=True)
    symmetry: str = _param("none", "", "solve the full square, one quarter with mirror planes, or the "
                           "axisymmetric flat-substrate problem on one radius",
                           choices=("none", "quarter", "axisymmetric"))

    @property
    def dx(self):
        """Cell size (m), the same in x and y."""
        return 2 * self.half_width / self.cells


@dataclass(frozen=True)
class TimeConfig(_Section):
    """[time]: the run from t = 0 to end with adaptive steps in [dt_min, dt_max]."""

    name = "time"
    end: float = _param(10.0, "s", "end time of the run", low=0)
    initial_gap: float = _param(0.3e-6, "m", "start = undeformed: gap at the apex; start = hertz: film thickness "
                                "inside the contact", low=0)
    start: str = _param("hertz", "", "initial state: undeformed sphere or Hertz contact with a uniform film",
                        choices=("undeformed", "hertz"))
    dt_initial: float = _param(1e-6, "s", "first time step", low=0)
    dt_min: float = _param(1e-10, "s", "smallest step before the run stops with an error", low=0)
    dt_max: float = _param(1.0, "s", "largest step", low=0)
    tolerance: float = _param(1e-3, "", "local time-stepping error per step, relative to the film thickness "
                              "(sets the step size)", low=0, high=1, high_open=True)
    order: int = _param(2, "", "order of the backward-difference time integrator: 1 backward Euler, 2 BDF2 "
                        "(second order; the first two steps are backward Euler)", low=1, low_open=False, high=2)
    max_retries: int = _param(8, "", "retries of one step (each half as long) before the run stops with an "
                              "error", low=1, low_open=False)
    stop_at_edge: bool = _param(False, "", "end the run when the dry spot reaches the contact-spot edge "
                                "(wetting enabled)")
    spinodal_limit: float = _param(0.5, "", "largest product of the step (its backward-Euler length dt_eff) "
                                   "and the growth rate of the film's fastest spinodal mode (a dry spot "
                                   "nucleating); 0 = no limit", low=0, low_open=False)

    def _check(self):
        if not self.dt_min <= self.dt_initial <= self.dt_max:
            raise ValueError(f"time: need dt_min <= dt_initial <= dt_max, got dt_min = {self.dt_min:g}, "
                             f"dt_initial = {self.dt_initial:g}, dt_max = {self.dt_max:g} s")


@dataclass(frozen=True)
class OutputConfig(_Section):
    """[output]: run.nc gets the diagnostics of every accepted step; the fields less often."""

    name = "output"
    every: int = _param(10, "", "write a field snapshot every N accepted steps (and at the end)",
                        low=1, low_open=False)


@dataclass(frozen=True)
class SolverConfig(_Section):
    """[solver]: the fixed-point iteration of one implicit step and its linear solves."""

    name = "solver"
    tolerance: float = _param(0.0, "", "relative RMS tolerance (residual and change of h) that stops the "
                              "fixed-point iteration; 0 = follow time.tolerance: "
                              f"{NONLINEAR_OVER_LOCAL_ERROR:g} x time.tolerance (CVODE's ratio)", low=0,
                              low_open=False, high=1, high_open=True)
    max_iterations: int = _param(60, "", "fixed-point iterations before the step is rejected", low=1,
                                 low_open=False)
    anderson_depth: int = _param(20, "", "Anderson mixing depth (0 = plain fixed point)", low=0, low_open=False)
    linear_tolerance: float = _param(1e-1, "", "relative tolerance of the film increment's GMRES (a defect correction: loose is enough)", low=0, high=1,
                                     high_open=True)

    def fixed_point_tolerance(self, time):
        """The tolerance the fixed point uses: ``tolerance`` if set (> 0), else
        ``NONLINEAR_OVER_LOCAL_ERROR * time.tolerance`` (``time`` a TimeConfig or a number)."""
        if self.tolerance > 0:
            return self.tolerance
        return NONLINEAR_OVER_LOCAL_ERROR * float(getattr(time, "tolerance", time))


@dataclass(frozen=True)
class WettingConfig(_Section):
    """[wetting]: disjoining pressure Pi(h) = B [(h*/h)^n - (h*/h)^m],
    B = (n-1)(m-1) W / ((n-m) h*) (filmflow.wetting); enabled = false is a fully
    wetting liquid. Choose h* and the grid together: the zone where Pi acts at a contact line,
    E* h*^2 / W, needs about two cells (a warning says when it does not)."""

    name = "wetting"
    enabled: bool = _param(False, "", "partial wetting by a disjoining pressure")
    contact_angle: float = _param(CONTACT_ANGLE, "deg", "equilibrium contact angle theta", low=0, high=180, high_open=True)
    surface_tension: float = _param(SURFACE_TENSION, "N/m", "liquid surface tension gamma_L", low=0)
    precursor: float = _param(20e-9, "m", "precursor (dry) film thickness h*", low=0)
    exponents: tuple = _param((3.0, 2.0), "", "exponents [n, m] of Pi, n > m > 1")
    adhesion_energy: float = _param(0.0, "J/m^2", "spreading energy W; 0 = gamma_L (1 - cos theta)", low=0,
                                    low_open=False)
    contact_angle_jitter: float = _param(0.0, "deg", "heterogeneous substrate: standard deviation of a smooth "
                                         "random contact-angle field (seeded by substrate.seed)", low=0,
                                         low_open=False, high=90)
    contact_angle_correlation: float = _param(10e-6, "m", "correlation length of the contact-angle field", low=0)

    @property
    def spreading_energy(self):
        """``W`` (J/m^2): ``adhesion_energy`` if set, else ``gamma_L (1 - cos theta)``."""
        return _spreading_energy(self.adhesion_energy, self.surface_tension, self.contact_angle)

    def _check(self):
        n, m = self.exponents
        if not n > m > 1:
            raise ValueError(f"wetting.exponents = [{n:g}, {m:g}] not allowed; need n > m > 1 "
                             f"(the integral of Pi from h* to infinity must be finite)")


@dataclass(frozen=True)
class DefectConfig(_Section):
    """[defect]: a chemical defect, a disc (at the origin by default) with a larger contact
    angle, hence a larger W, that seeds nucleation; its edge is smoothed like the pillars'."""

    name = "defect"
    enabled: bool = _param(False, "", "a nucleation defect (needs wetting.enabled)")
    radius: float = _param(6e-6, "m", "defect radius", low=0)
    contact_angle: float = _param(60.0, "deg", "contact angle on the defect", low=0, high=180, high_open=True)
    adhesion_energy: float = _param(0.0, "J/m^2", "spreading energy on the defect; 0 = gamma_L (1 - cos theta_d)",
                                    low=0, low_open=False)
    edge_width: float = _param(2e-6, "m", "width of the smoothed defect edge", low=0)
    x: float = _param(0.0, "m", "x of the defect centre", low=None)
    y: float = _param(0.0, "m", "y of the defect centre", low=None)

    def spreading_energy(self, surface_tension):
        """``W_d`` (J/m^2) on the defect."""
        return _spreading_energy(self.adhesion_energy, surface_tension, self.contact_angle)


SECTIONS = {cls.name: cls for cls in (ElastomerConfig, LiquidConfig, SubstrateConfig, LoadConfig, DomainConfig,
                                      TimeConfig, OutputConfig, SolverConfig, WettingConfig, DefectConfig)}


def _unknown(kind, name, allowed):
    near = difflib.get_close_matches(name, allowed, n=1)
    hint = f" (did you mean {near[0]!r}?)" if near else ""
    return ValueError(f"unknown {kind} {name!r}{hint}; allowed: {', '.join(allowed)}")


@dataclass(frozen=True)
class Config:
    """The whole run configuration; sections as attributes (``cfg.domain.cells``)."""

    elastomer: ElastomerConfig = field(default_factory=ElastomerConfig)
    liquid: LiquidConfig = field(default_factory=LiquidConfig)
    substrate: SubstrateConfig = field(default_factory=SubstrateConfig)
    load: LoadConfig = field(default_factory=LoadConfig)
    domain: DomainConfig = field(default_factory=DomainConfig)
    time: TimeConfig = field(default_factory=TimeConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    wetting: WettingConfig = field(default_factory=WettingConfig)
    defect: DefectConfig = field(default_factory=DefectConfig)

    def __post_init__(self):
        for f in fields(self):
            if not isinstance(getattr(self, f.name), SECTIONS[f.name]):
                raise ValueError(f"section {f.name!r} must be a {SECTIONS[f.name].__name__}")
        self._check()

    # -- derived scales ------------------------------------------------------------------------

    @property
    def hertz_contact_radius(self):
        """Hertz contact radius ``a = (3 F R / (4 E*))^(1/3)`` (m) of the dry sphere."""
        return hertz_contact_radius(self.load.force, self.elastomer.radius, self.elastomer.contact_modulus)

    @property
    def hertz_peak_pressure(self):
        """Hertz peak pressure ``p0 = 2 E* a / (pi R)`` (Pa)."""
        return hertz_peak_pressure(self.hertz_contact_radius, self.elastomer.radius, self.elastomer.contact_modulus)

    def _check(self):
        s, d = self.substrate, self.domain
        if self.elastomer.rigid:
            # the rigid sphere has no elastic state: no Hertz flattening, and a disjoining
            # pressure would need the elastomer to carry Pi (filmflow.coupling refuses both)
            if self.time.start == "hertz":
                raise ValueError('time.start = "hertz" needs a deformable elastomer; with elastomer.rigid = true '
                                 'use time.start = "undeformed"')
            if self.wetting.enabled:
                raise ValueError("wetting.enabled = true needs a deformable elastomer (elastomer.rigid = false); "
                                 "the rigid sphere models a fully wetting film only")
        if not s.flat:
            cells_across = s.edge_width / d.dx
            if cells_across < CELLS_PER_EDGE:
                need = 2 * math.ceil(CELLS_PER_EDGE * d.half_width / s.edge_width)
                raise ValueError(
                    f"the grid does not resolve the pillars: domain.cells = {d.cells} over 2*half_width = "
                    f"{2 * d.half_width:g} m gives dx = {d.dx:g} m, {cells_across:.2f} cells across "
                    f"substrate.edge_width = {s.edge_width:g} m (need >= {CELLS_PER_EDGE}); "
                    f"use domain.cells >= {need}, a smaller domain.half_width or a wider edge_width")
            if s.rows * s.period > 2 * d.half_width * (1 + 1e-12):
                raise ValueError(
                    f"the pillar array does not fit the domain: substrate.rows * period = {s.rows} * {s.period:g} = "
                    f"{s.rows * s.period:g} m > 2 * domain.half_width = {2 * d.half_width:g} m; "
                    f"use fewer rows or a larger half_width")
        if not self.elastomer.rigid:
            a = self.hertz_contact_radius
            if d.half_width <= DOMAIN_OVER_CONTACT * a:
                raise ValueError(
                    f"the domain is too small for the contact: domain.half_width = {d.half_width:g} m must exceed "
                    f"{DOMAIN_OVER_CONTACT} x the Hertz contact radius a = {a:g} m (load.force = {self.load.force:g} N, "
                    f"elastomer.radius = {self.elastomer.radius:g} m); use half_width > "
                    f"{DOMAIN_OVER_CONTACT * a:.3g} m or a smaller force")
        wet, defect = self.wetting, self.defect
        if wet.enabled and self.time.initial_gap <= wet.precursor:
            raise ValueError(f"time.initial_gap = {self.time.initial_gap:g} m must exceed wetting.precursor = "
                             f"{wet.precursor:g} m (the precursor is the dry film; start wetter)")
        if wet.enabled and not s.flat and wet.precursor > PRECURSOR_OVER_PILLAR * s.pillar_height:
            raise ValueError(f"wetting.precursor = {wet.precursor:g} m is comparable with substrate.pillar_height = "
                             f"{s.pillar_height:g} m; need h* <= {PRECURSOR_OVER_PILLAR:g} h_p = "
                             f"{PRECURSOR_OVER_PILLAR * s.pillar_height:g} m, or the 'dry' film fills the valleys")
        heterogeneous = [name for name, on in (("substrate jitter", s.jittered),
                                               ("wetting.contact_angle_jitter", wet.enabled and
                                                wet.contact_angle_jitter > 0),
                                               ("a defect off the origin", defect.enabled and
                                                (defect.x != 0 or defect.y != 0)))
                         if on]
        if d.symmetry == "axisymmetric":
            needs = [why for why, bad in (("a flat substrate (substrate.period = inf)", not s.flat),
                                          ("a deformable elastomer (elastomer.rigid = false)", self.elastomer.rigid),
                                          ('elastomer.operator = "free"', self.elastomer.operator != "free"))
                     if bad]
            if needs:
                raise ValueError(f"domain.symmetry = 'axisymmetric' needs {' and '.join(needs)}")
        if heterogeneous and d.symmetry != "none":
            raise ValueError(f"domain.symmetry = {d.symmetry!r} assumes mirror symmetry, broken by "
                             f"{' and '.join(heterogeneous)}; use domain.symmetry = \"none\"")
        if defect.enabled:
            if not wet.enabled:
                raise ValueError("defect.enabled = true needs wetting.enabled = true (the defect is a change of W)")
            reach = max(abs(defect.x), abs(defect.y)) + defect.radius + defect.edge_width / 2
            if reach >= d.half_width:
                raise ValueError(f"the defect lies outside the domain: max(|defect.x|, |defect.y|) + radius + "
                                 f"edge_width/2 = {reach:g} m must be < domain.half_width = {d.half_width:g} m")

    def warnings(self):
        """Valid but unwise settings, as messages (empty when there is nothing to say)."""
        out = []
        wet = self.wetting
        if wet.enabled:
            # the background W: the defect only seeds the spot, the contact line then runs on it
            zone = self.elastomer.contact_modulus * wet.precursor**2 / wet.spreading_energy
            if zone < CELLS_PER_PROCESS_ZONE * self.domain.dx:
                out.append(
                    f"the contact-line zone E* h*^2 / W = {zone:.3g} m spans {zone / self.domain.dx:.2f} cells "
                    f"(dx = {self.domain.dx:.3g} m; want >= {CELLS_PER_PROCESS_ZONE}): the grid will pin the "
                    f"contact line; refine the grid or raise wetting.precursor (zone ~ h*^2)")
        return out

    # -- dictionaries and TOML ------------------------------------------------------------------

    @classmethod
    def default(cls):
        """The default configuration (every key at its default)."""
        return cls()

    @classmethod
    def from_dict(cls, data):
        """Build from ``{section: {key: value}}``; missing keys take their defaults."""
        if not isinstance(data, dict):
            raise ValueError(f"a configuration must be a table of sections, got {type(data).__name__}")
        sections = {}
        for name, values in data.items():
            if name not in SECTIONS:
                raise _unknown("section", name, list(SECTIONS))
            if not isinstance(values, dict):
                raise ValueError(f"[{name}] must be a table of keys, got {values!r}")
            keys = [f.name for f in fields(SECTIONS[name])]
            for key in values:
                if key not in keys:
                    raise _unknown(f"key in [{name}]", key, keys)
            sections[name] = SECTIONS[name](**values)
        return cls(**sections)

    @classmethod
    def from_toml_string(cls, text, source="<string>"):
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ValueError(f"{source}: not valid TOML: {err}") from None
        return cls.from_dict(data)

    @classmethod
    def from_toml(cls, path):
        """Read and validate a TOML file; errors name the file."""
        path = pathlib.Path(path)
        try:
            text = path.read_text()
        except OSError as err:
            raise ValueError(f"cannot read the configuration {str(path)!r}: {err.strerror}") from None
        try:
            return cls.from_toml_string(text, source=str(path))
        except ValueError as err:
            msg = str(err)
            raise ValueError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None

    def to_dict(self):
        return {f.name: dataclasses.asdict(getattr(self, f.name)) for f in fields(self)}

    def updated(self, changes):
        """A new Config with ``{section: {key: value}}`` merged over this one (validated)."""
        data = self.to_dict()
        for name, values in changes.items():
            if name not in data:
                raise _unknown("section", name, list(SECTIONS))
            data[name] = {**data[name], **values}
        return Config.from_dict(data)

    def to_toml(self, header="filmflow configuration"):
        """The complete configuration as commented TOML (units, meaning and range per key)."""
        lines = [f"# {header}. SI units (Pa, m, s, N). Every key is optional: a missing key",
                 "# takes its default, an unknown key is an error."]
        for f in fields(self):
            section = getattr(self, f.name)
            doc = " ".join(type(section).__doc__.replace("``", "").split())
            lines += [""] + textwrap.wrap(doc, 95, initial_indent="# ", subsequent_indent="# ")
            lines.append(f"[{f.name}]")
            for key in fields(section):
                meta = key.metadata
                unit = f"[{meta['unit']}] " if meta["unit"] else ""
                allowed = "" if key.type in (bool, tuple) else f"; allowed {_range_text(meta)}"
                lines.append(f"# {unit}{meta['doc']}{allowed}")
                lines.append(f"{key.name} = {_toml_value(getattr(section, key.name))}")
        return "\n".join(lines) + "\n"


def _toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, tuple):
        return "[" + ", ".join(_toml_value(int(v) if float(v).is_integer() else v) for v in value) + "]"
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return repr(value)


def load_config(path):
    """``Config.from_toml(path)``."""
    return Config.from_toml(path)


def demo_config():
    """The built-in demo (``filmflow demo``): squeeze-out from a Hertz start onto a pillar array,
    scaled down to run in about a minute. The one place to tune the demo.

    a = 35 um with R = 0.28 mm keeps the paper's contact pressure (a/R = 0.125, p0 = 145 kPa);
    F = 4 E* a^3 / (3 R) = 0.37 mN. d_p = 25 um (force per pillar above F1 in the paper); the
    edge is widened to 5 um so that 128 cells over 160 um (dx = 1.25 um) resolve it, and the
    quarter domain (64^2 cells) halves the work twice. It ends at 3 ms: the liquid has been
    squeezed off the pillar tops to films of ~0.1 um (from 0.3 um) while the valleys keep
    theirs; later the pillar-top films thin without bound (no disjoining pressure yet) and
    the steps shrink.
    """
    return Config.from_dict({
        "elastomer": {"radius": 0.28e-3},
        "load": {"force": 3.7e-4},
        "substrate": {"period": 25e-6, "rows": 6, "edge_width": 5e-6},
        "domain": {"half_width": 80e-6, "cells": 128, "symmetry": "quarter"},
        "time": {"end": 3e-3, "start": "hertz", "initial_gap": 0.3e-6, "dt_initial": 1e-5, "dt_max": 0.1},
        "output": {"every": 5},
        "solver": {"max_iterations": 80},
    })
