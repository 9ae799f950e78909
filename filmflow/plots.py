"""Figures of the paper's dewetting cases (Figs 5, 7, 8) from run directories on disk.

Each function reads the run directories written by :mod:`filmflow.paper` (diagnostics.csv,
snapshots, summary.json), draws with matplotlib's Agg backend and returns the PNG paths.
Times are shifted by the nucleation time t_nuc as in the paper. Units on the axes: um, s, kPa.
"""

import json
import pathlib

import numpy as np

from .config import Config
from .diagnostics import ANISOTROPY_LEVELS
from .io import list_snapshots, read_diagnostics, read_snapshot


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return matplotlib, plt


def _save(fig, path, tight=True):
    """Write ``fig`` to ``path`` (PNG), close it, return ``[path]``."""
    import matplotlib.pyplot as plt

    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def _snapshots_by_step(run_dir):
    """``{step: path}`` of a run's snapshots (the step is the diagnostics row index)."""
    return {int(p.stem.split("_")[1]): p for p in list_snapshots(run_dir)}


def _summary(run_dir):
    return json.loads((pathlib.Path(run_dir) / "summary.json").read_text())


def _full_plane(s):
    """x, y, fields of a snapshot mirrored onto the full square if it is a quarter."""
    x, y = s["x"], s["y"]
    out = {k: s[k] for k in ("h", "p", "topography")}
    if x[0] > 0:
        x, y = np.concatenate([-x[::-1], x]), np.concatenate([-y[::-1], y])
        for k, a in out.items():
            a = np.concatenate([a[::-1], a], axis=0)
            out[k] = np.concatenate([a[:, ::-1], a], axis=1)
    return x, y, out


def _label(name):
    return "flat" if name == "flat" else f"$d_p$ = {int(name[2:])} um"


def _snapshot_at_radius(run_dir, radius):
    """The first snapshot whose step has ``r_cl_axis >= radius`` (m), or None."""
    d = read_diagnostics(run_dir)
    hits = np.flatnonzero(d["r_cl_axis"] >= radius)
    if hits.size == 0:
        return None
    by_step = _snapshots_by_step(run_dir)
    later = [k for k in sorted(by_step) if k >= hits[0]]
    return read_snapshot(by_step[later[0]]) if later else None


def figure5(out_dir, names, pillar_height=1e-6, levels=ANISOTROPY_LEVELS):
    """Film-thickness maps when ``r_cl_axis / h_p`` = ``levels``, one row per case, one colour bar."""
    matplotlib, plt = _pyplot()
    out_dir = pathlib.Path(out_dir)
    fig, axes = plt.subplots(len(names), len(levels), figsize=(2.2 * len(levels), 2.2 * len(names)),
                             squeeze=False)
    # dry (~h*) to wet (a few 100 nm): the contrast that shows the spot
    norm = matplotlib.colors.LogNorm(vmin=3e-8, vmax=5e-7)
    mesh = None
    for row, name in zip(axes, names):
        # zoom onto the contact spot (1.2 Hertz radii), where the dry spot grows
        view = 1.2e6 * Config.from_toml(out_dir / name / "config.toml").hertz_contact_radius
        for ax, level in zip(row, levels):
            s = _snapshot_at_radius(out_dir / name, level * pillar_height)
            ax.set_xticks([])
            ax.set_yticks([])
            if s is None:
                ax.text(0.5, 0.5, "not reached", ha="center", va="center", transform=ax.transAxes)
            else:
                x, y, f = _full_plane(s)
                mesh = ax.pcolormesh(x * 1e6, y * 1e6, f["h"].T, shading="auto", cmap="viridis", norm=norm)
                ax.set_xlim(-view, view)
                ax.set_ylim(-view, view)
                ax.set_aspect("equal")
            if ax is row[0]:
                ax.set_ylabel(_label(name))
            if row is axes[0]:
                ax.set_title(f"$r_{{cl}}/h_p$ = {level}")
    if mesh is not None:
        fig.colorbar(mesh, ax=axes, label="h (m)", shrink=0.8)
    return _save(fig, out_dir / "figure5.png", tight=False)


def figure7(out_dir, names):
    """(a) r_cl along the axis (solid) and the diagonal (dashed) versus t - t_nuc; (b) sqrt(A_spot)
    (the dry spot grown from the defect, solid) and sqrt(A_dry) (all dry base plane, dotted)."""
    _, plt = _pyplot()
    out_dir = pathlib.Path(out_dir)
    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(10, 4))
    for i, name in enumerate(names):
        summary = _summary(out_dir / name)
        if summary.get("t_nuc") is None:
            continue
        d = read_diagnostics(out_dir / name)
        t = d["time"] - summary["t_nuc"]
        keep = t >= 0
        colour = "k" if name == "flat" else f"C{i}"
        ax_a.plot(t[keep], d["r_cl_axis"][keep] * 1e6, "-", color=colour, label=_label(name))
        ax_a.plot(t[keep], d["r_cl_diagonal"][keep] * 1e6, "--", color=colour)
        ax_b.plot(t[keep], np.sqrt(d["A_spot"][keep]) * 1e6, "-", color=colour, label=_label(name))
        ax_b.plot(t[keep], np.sqrt(d["A_dry"][keep]) * 1e6, ":", color=colour, lw=0.8)
    ax_a.set_xlabel("$t - t_{nuc}$ (s)")
    ax_a.set_ylabel("$r_{cl}$ (um): axis solid, diagonal dashed")
    ax_b.set_xlabel("$t - t_{nuc}$ (s)")
    ax_b.set_ylabel(r"$\sqrt{A}$ (um): spot from the defect solid, all dry dotted")
    ax_b.legend(fontsize=8)
    return _save(fig, out_dir / "figure7.png")


def before_nucleation(run_dir):
    """The last snapshot before the dry spot appears (t < t_nuc), or the last one if it never
    does; found from the diagnostics times, so only that snapshot is read."""
    t_nuc = _summary(run_dir).get("t_nuc")
    by_step = _snapshots_by_step(run_dir)
    steps = sorted(by_step)
    if t_nuc is not None:
        times = read_diagnostics(run_dir)["time"]
        steps = [k for k in steps if times[k] < t_nuc] or steps[:1]
    return read_snapshot(by_step[steps[-1]])


def figure8(out_dir, names):
    """h(x, 0) and p_f(x, 0) just before nucleation, for each case."""
    _, plt = _pyplot()
    out_dir = pathlib.Path(out_dir)
    fig, (ax_h, ax_p) = plt.subplots(2, 1, figsize=(6, 6), sharex=True)
    for i, name in enumerate(names):
        s = before_nucleation(out_dir / name)
        j = int(np.argmin(np.abs(s["y"])))
        ax_h.plot(s["x"] * 1e6, s["h"][:, j] * 1e6, label=f"{_label(name)}, t = {s['time']:.2g} s", color=f"C{i}")
        ax_p.plot(s["x"] * 1e6, s["p"][:, j] / 1e3, color=f"C{i}")
    ax_h.set_yscale("log")
    ax_h.set_ylabel("h(x, 0) (um)")
    ax_p.set_ylabel("$p_f$(x, 0) (kPa)")
    ax_p.set_xlabel("x (um)")
    ax_h.legend(fontsize=7)
    return _save(fig, out_dir / "figure8.png")


FIGURES = {5: figure5, 7: figure7, 8: figure8}
