"""Figures and movies of runs on disk (their run.nc), and the paper's Figs 5, 7, 8.

Figures are drawn on ``matplotlib.figure.Figure`` objects with their own Agg canvas and saved
as PNG: no backend is switched and pyplot's state is never touched, so inline plots in a
notebook keep working. Lengths on the axes in µm, times in s, pressures in kPa; quarter-domain
runs are mirrored onto the full square.

- :func:`plot_run`: ``map_h.png``, ``map_p.png`` (the fields at one time with the dry spot
  outlined, the pillar tops drawn and the contact-spot edge marked), ``dewetting.png``
  (A_spot, r_cl_axis, r_cl_diagonal against time), ``profiles.png`` (h along the axis y = 0
  and the diagonal y = x at a few times).
- :func:`movie`: the film-thickness map at every snapshot with its time stamp, MP4
  (imageio-ffmpeg) or GIF.
- :func:`figure5`, :func:`figure7`, :func:`figure8`: the paper's figures from case directories.
"""

import json
import math
import pathlib
from types import SimpleNamespace

import numpy as np

from ._version import version
from .config import Config
from .diagnostics import (
    ANISOTROPY_LEVELS,
    axis_profile,
    diagonal_profile,
    dry_threshold,
    spot_mask,
)
from .io import open_run, snapshot_at_radius, snapshots

UM = 1e6


def new_figure(width, height):
    """A matplotlib Figure of ``width`` x ``height`` inches with its own canvas (no pyplot)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height))


def _save(fig, path, tight=True):
    """Write ``fig`` to ``path`` (PNG); returns ``[path]``."""
    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=110, metadata={"Software": f"filmflow {version()}"})
    return [path]


def readable_ticks(ax, n=6):
    """At most about ``n`` major ticks on each axis, linear or log (they overlap otherwise)."""
    from matplotlib.ticker import LogLocator, MaxNLocator

    for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
        axis.set_major_locator(LogLocator(numticks=n) if scale == "log" else MaxNLocator(n))


def _config(ds):
    return Config.from_toml_string(ds.attrs["config"], source="run.nc")


def _summary(run_dir):
    return json.loads((pathlib.Path(run_dir) / "summary.json").read_text())


def _plane(frame):
    """Grid-like geometry (x, y) and the arrays (axis 0 = x) of one time of a dataset."""
    geometry = SimpleNamespace(x=frame["x"].values, y=frame["y"].values)
    fields = {k: frame[k].values.T for k in ("h", "p", "topography")}
    return geometry, fields


def _overlay(ax, frame, config, contact_radius):
    """Dry spot outline (red), pillar tops (white, thin) and the contact-spot edge (dashed)."""
    geometry, f = _plane(frame)
    x, y = geometry.x * UM, geometry.y * UM
    top = f["topography"]
    if top.max() > 0:
        ax.contour(x, y, top.T, levels=[0.5 * top.max()], colors="w", linewidths=0.6)
    threshold = dry_threshold(config)
    if threshold > 0:
        spot = spot_mask(geometry, f["h"], top, threshold)
        if spot.any():
            ax.contour(x, y, spot.T.astype(float), levels=[0.5], colors="r", linewidths=1.2)
    if contact_radius > 0 and math.isfinite(contact_radius):
        phi = np.linspace(0, 2 * np.pi, 200)
        ax.plot(contact_radius * UM * np.cos(phi), contact_radius * UM * np.sin(phi), "--", color="0.9", lw=0.8)


def _map(ds, k, name, path, config):
    frame = ds.isel(time=k)
    fig = new_figure(5.2, 4.4)
    ax = fig.add_subplot()
    if name == "h":
        from matplotlib.colors import LogNorm

        values, norm, label, cmap = frame["h"].values * UM, LogNorm(), "h (µm)", "viridis"
    else:
        values, norm, label, cmap = frame["p"].values / 1e3, None, "$p_f$ (kPa)", "magma"
    mesh = ax.pcolormesh(frame["x"] * UM, frame["y"] * UM, values, shading="auto", cmap=cmap, norm=norm)
    fig.colorbar(mesh, ax=ax, label=label)
    _overlay(ax, frame, config, float(frame["contact_radius"]))
    ax.set_aspect("equal")
    ax.set_xlabel("x (µm)")
    ax.set_ylabel("y (µm)")
    readable_ticks(ax)
    ax.set_title(f"t = {float(frame['time']):.3g} s; dry spot red, contact edge dashed", fontsize=9)
    return _save(fig, path)


def _pick_times(times, count):
    """Indices of ``count`` times spread in log time between the first and the last (and 0)."""
    pick = {0, len(times) - 1}
    positive = times[times > 0]
    if positive.size > 1:
        for target in np.geomspace(positive[0], positive[-1], max(count - 1, 1)):
            pick.add(int(np.argmin(np.abs(np.log(np.maximum(times, positive[0] * 1e-3)) - np.log(target)))))
    return sorted(pick)


def plot_run(run_dir, time=None, count=4):
    """The figures of a run directory (see the module docstring) at ``time`` (s; default
    the last snapshot); returns the PNG paths."""
    run_dir = pathlib.Path(run_dir)
    ds = open_run(run_dir, full_plane=True)
    config = _config(ds)
    snaps = snapshots(ds)
    if snaps.sizes["time"] == 0:
        raise ValueError(f"no field snapshot in {str(run_dir)!r}")
    times = snaps["time"].values
    k_snap = len(times) - 1 if time is None else int(np.argmin(np.abs(times - time)))
    written = []
    for name in ("h", "p"):
        written += _map(snaps, k_snap, name, run_dir / f"map_{name}.png", config)

    t = ds["time"].values
    fig = new_figure(9, 3.6)
    ax_r, ax_a = fig.subplots(1, 2)
    ax_r.plot(t, ds["r_cl_axis"].values * UM, "-", label="$r_{cl}$ along the axis y = 0")
    ax_r.plot(t, ds["r_cl_diagonal"].values * UM, "--", label="$r_{cl}$ along the diagonal y = x")
    ax_r.plot(t, ds["contact_radius"].values * UM, ":", color="0.4", label="contact-spot radius")
    ax_r.set_ylabel("radius (µm)")
    ax_r.legend(fontsize=7)
    ax_a.plot(t, ds["A_spot"].values * UM**2, "-", label="$A_{spot}$ (grown from the origin)")
    ax_a.plot(t, ds["A_dry"].values * UM**2, ":", label="$A_{dry}$ (all dry base plane)")
    ax_a.set_ylabel("area (µm$^2$)")
    ax_a.legend(fontsize=7)
    for ax in (ax_r, ax_a):
        ax.set_xlabel("t (s)")
        readable_ticks(ax)
    written += _save(fig, run_dir / "dewetting.png")

    fig = new_figure(9, 3.8)
    ax_x, ax_d = fig.subplots(1, 2, sharey=True)
    quarter = ds.sel(x=ds.x > 0, y=ds.y > 0)
    for i in _pick_times(times, count):
        frame = snapshots(quarter).isel(time=i)
        geometry, f = _plane(frame)
        for ax, profile in ((ax_x, axis_profile), (ax_d, diagonal_profile)):
            r, h = profile(geometry, f["h"])
            ax.plot(r * UM, h * UM, label=f"t = {times[i]:.3g} s")
    geometry, f = _plane(snapshots(quarter).isel(time=-1))
    for ax, profile in ((ax_x, axis_profile), (ax_d, diagonal_profile)):
        r, z = profile(geometry, f["topography"])
        if z.max() > 0:  # pillar tops as grey bands (h is measured from the local ground)
            ax.fill_between(r * UM, 0, 1, where=z > 0.5 * z.max(), color="0.88", transform=ax.get_xaxis_transform())
        readable_ticks(ax)
    ax_x.set_yscale("log")
    ax_x.set_ylabel("h (µm)")
    ax_x.set_xlabel("distance along y = 0 (µm)")
    ax_d.set_xlabel("distance along y = x (µm)")
    ax_x.legend(fontsize=7)
    written += _save(fig, run_dir / "profiles.png")
    return written


def _frames(ds, config):
    """RGB frames (uint8, 640 x 480 pixels: a multiple of 16, as H.264 wants) of the h map."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LogNorm

    snaps = snapshots(ds)
    h = snaps["h"].values
    norm = LogNorm(vmin=float(np.nanmin(h)) * UM, vmax=float(np.nanmax(h)) * UM)
    for k in range(snaps.sizes["time"]):
        frame = snaps.isel(time=k)
        fig = new_figure(6.4, 4.8)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        mesh = ax.pcolormesh(frame["x"] * UM, frame["y"] * UM, frame["h"].values * UM, shading="auto",
                             cmap="viridis", norm=norm)
        fig.colorbar(mesh, ax=ax, label="h (µm)")
        _overlay(ax, frame, config, float(frame["contact_radius"]))
        ax.set_aspect("equal")
        ax.set_xlabel("x (µm)")
        ax.set_ylabel("y (µm)")
        readable_ticks(ax)
        ax.set_title(f"t = {float(frame['time']):.4f} s", family="monospace")
        fig.tight_layout()
        canvas.draw()
        yield np.asarray(canvas.buffer_rgba())[..., :3].copy()


def movie(run_dir, out=None, fps=8):
    """The film-thickness map at every snapshot of a run (dry spot outlined, time stamped) as
    ``movie.mp4`` (H.264 through imageio-ffmpeg) or, without a working ffmpeg, ``movie.gif``.
    ``out``: the file to write (its suffix chooses the format). Returns the path written."""
    import imageio.v2 as imageio

    run_dir = pathlib.Path(run_dir)
    ds = open_run(run_dir, full_plane=True)
    if snapshots(ds).sizes["time"] == 0:
        raise ValueError(f"no field snapshot in {str(run_dir)!r}")
    frames = list(_frames(ds, _config(ds)))
    path = pathlib.Path(out) if out is not None else run_dir / "movie.mp4"
    if path.suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401  (the ffmpeg binary it ships)

            imageio.mimwrite(path, frames, fps=fps, macro_block_size=16)
            return path
        except (ImportError, RuntimeError, OSError):
            path = path.with_suffix(".gif")
    imageio.mimwrite(path, frames, duration=1000 / fps, loop=0)
    return path


# ---------------------------------------------------------------------- the paper's figures

def _label(name):
    """A record's name as a legend label: ``dpNNN`` -> d_p = NNN um, ``flat`` -> flat; what
    follows an underscore is the variant, in brackets (``flat_rings`` -> flat (rings),
    ``dp025_defect8`` -> d_p = 25 um (defect8))."""
    base, _, variant = name.partition("_")
    label = "flat" if base == "flat" else f"$d_p$ = {int(base[2:])} µm"
    return f"{label} ({variant.replace('_', ' ')})" if variant else label


def figure5(out_dir, names, pillar_height=1e-6, levels=ANISOTROPY_LEVELS, labels=None):
    """Film-thickness maps when ``r_cl_axis / h_p`` = ``levels``, one row per case (``labels``
    their row titles, default from the names), one colour bar; the dry spot outlined in red,
    pillar tops in white, the time in each panel."""
    from matplotlib.colors import LogNorm

    out_dir = pathlib.Path(out_dir)
    fig = new_figure(2.2 * len(levels), 2.2 * len(names))
    axes = fig.subplots(len(names), len(levels), squeeze=False)
    # dry (~h*) to wet (a few 100 nm): the contrast that shows the spot
    norm = LogNorm(vmin=3e-8, vmax=5e-7)
    mesh = None
    for i, (row, name) in enumerate(zip(axes, names)):
        # zoom onto the contact spot (1.2 Hertz radii), where the dry spot grows
        config = Config.from_toml(out_dir / name / "config.toml")
        view = 1.2 * UM * config.hertz_contact_radius
        for ax, level in zip(row, levels):
            frame = snapshot_at_radius(out_dir / name, level * pillar_height)
            ax.set_xticks([])
            ax.set_yticks([])
            if frame is None:
                ax.text(0.5, 0.5, "not reached", ha="center", va="center", transform=ax.transAxes)
            else:
                mesh = ax.pcolormesh(frame["x"] * UM, frame["y"] * UM, frame["h"].values, shading="auto",
                                     cmap="viridis", norm=norm)
                # the spot's outline: in a small contact the whole film nears h* and the colour
                # alone does not show which part is dry
                _overlay(ax, frame, config, float(frame["contact_radius"]))
                ax.text(0.03, 0.97, f"{float(frame['time']):.2f} s", color="w", fontsize=7, va="top",
                        transform=ax.transAxes)
                ax.set_xlim(-view, view)
                ax.set_ylim(-view, view)
                ax.set_aspect("equal")
            if ax is row[0]:
                ax.set_ylabel(_label(name) if labels is None else labels[i], fontsize=8)
            if i == 0:
                ax.set_title(f"$r_{{cl}}/h_p$ = {level}")
    if mesh is not None:
        fig.colorbar(mesh, ax=axes, label="h (m)", shrink=0.8)
    return _save(fig, out_dir / "figure5.png", tight=False)


def figure7(out_dir, names):
    """(a) r_cl along the axis (solid) and the diagonal (dashed) versus t - t_nuc; (b) sqrt(A_spot)
    (the dry spot grown from the defect, solid) and sqrt(A_dry) (all dry base plane, dotted)."""
    out_dir = pathlib.Path(out_dir)
    fig = new_figure(10, 4)
    ax_a, ax_b = fig.subplots(1, 2)
    for i, name in enumerate(names):
        summary = _summary(out_dir / name)
        if summary.get("t_nuc") is None:
            continue
        ds = open_run(out_dir / name)
        t = ds["time"].values - summary["t_nuc"]
        keep = t >= 0
        colour = "k" if name.startswith("flat") else f"C{i}"
        ax_a.plot(t[keep], ds["r_cl_axis"].values[keep] * UM, "-", color=colour, label=_label(name))
        ax_a.plot(t[keep], ds["r_cl_diagonal"].values[keep] * UM, "--", color=colour)
        ax_b.plot(t[keep], np.sqrt(ds["A_spot"].values[keep]) * UM, "-", color=colour, label=_label(name))
        ax_b.plot(t[keep], np.sqrt(ds["A_dry"].values[keep]) * UM, ":", color=colour, lw=0.8)
    ax_a.set_xlabel("$t - t_{nuc}$ (s)")
    ax_a.set_ylabel("$r_{cl}$ (µm): axis solid, diagonal dashed")
    ax_b.set_xlabel("$t - t_{nuc}$ (s)")
    ax_b.set_ylabel(r"$\sqrt{A}$ (µm): spot from the defect solid, all dry dotted")
    if ax_b.lines:
        ax_b.legend(fontsize=8)
    for ax in (ax_a, ax_b):
        readable_ticks(ax)
    return _save(fig, out_dir / "figure7.png")


def before_nucleation(run_dir):
    """The last snapshot before the dry spot appears (t < t_nuc), or the last one if it never
    does, as a dataset at one time (the solved region)."""
    t_nuc = _summary(run_dir).get("t_nuc")
    snaps = snapshots(open_run(run_dir))
    times = snaps["time"].values
    k = len(times) - 1
    if t_nuc is not None:
        before = np.flatnonzero(times < t_nuc)
        k = int(before[-1]) if before.size else 0
    return snaps.isel(time=k)


def figure8(out_dir, names):
    """h(x, 0) and p_f(x, 0) just before nucleation, for each case."""
    out_dir = pathlib.Path(out_dir)
    fig = new_figure(6, 6)
    ax_h, ax_p = fig.subplots(2, 1, sharex=True)
    for i, name in enumerate(names):
        s = before_nucleation(out_dir / name)
        j = int(np.argmin(np.abs(s["y"].values)))
        x = s["x"].values * UM
        ax_h.plot(x, s["h"].values[j] * UM, label=f"{_label(name)}, t = {float(s['time']):.2g} s", color=f"C{i}")
        ax_p.plot(x, s["p"].values[j] / 1e3, color=f"C{i}")
    ax_h.set_yscale("log")
    ax_h.set_ylabel("h(x, 0) (µm)")
    ax_p.set_ylabel("$p_f$(x, 0) (kPa)")
    ax_p.set_xlabel("x (µm)")
    ax_h.legend(fontsize=7)
    readable_ticks(ax_p)
    return _save(fig, out_dir / "figure8.png")


FIGURES = {5: figure5, 7: figure7, 8: figure8}
