"""Checkpoints: everything the driver needs to continue a run as if it had never stopped.

A checkpoint (``DIR/checkpoint.npz``) holds the last accepted :class:`filmflow.state.FilmState`
(h, p, w, q, apex, time), the step controller's state (its ``state_dict()``: the previous
state the predictor and the error estimate extrapolate from, the failure ceiling), the
driver's state (the next step size, the retries of the current step) and counters (accepted
and rejected steps, fixed-point iterations, the cumulative outflow, the diagnostics rows so
far, the snapshot steps written), the resolved configuration (TOML) and the filmflow version.
``model.step(state, dt, guess)`` is a pure function of its arguments: the Anderson history,
the FiPy operator and its AMG hierarchy are rebuilt inside every step, and no random number
is drawn after the model is built (the AMG set-up seeds its own), so nothing else carries
over from one step to the next.

It is written to a temporary file, flushed to disk and renamed, so a kill leaves the previous
checkpoint or the new one, never half of one; a SHA-256 digest of its content catches a file
damaged afterwards. :func:`load_matching` refuses a checkpoint of another configuration or
another filmflow version with a :class:`CheckpointError` naming what differs.
"""

import hashlib
import io as _io
import json
import os
import pathlib
import zipfile

import numpy as np

from ._version import version
from .diagnostics import COLUMNS
from .state import FIELDS

FORMAT = 2
_CONTROLLER = "controller."


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: missing, damaged, or of another run or version."""


def _digest(meta_text, arrays):
    sha = hashlib.sha256(meta_text.encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        sha.update(name.encode())
        sha.update(str(a.dtype).encode())
        sha.update(str(a.shape).encode())
        sha.update(a.tobytes())
    return sha.hexdigest()


def _plain(value):
    """numpy scalars and arrays in a controller's state as JSON numbers and lists (exact)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"the step controller's state must be JSON-able, got {type(value).__name__}")


def save(path, checkpoint):
    """Write ``checkpoint`` atomically to ``path``.

    ``checkpoint``: dict with ``state`` (FilmState), ``controller`` (the controller's
    ``state_dict()``: numbers and numpy arrays), ``driver`` (JSON-able dict), ``steps``,
    ``rejected``, ``iterations`` (int), ``outflow`` (m^3), ``rows`` (diagnostics dicts),
    ``snapshots`` (ints), ``config`` (Config), ``version`` (str); optional ``rejections``
    (JSON-able dicts) and ``wall_time`` (s, the run's so far).
    """
    from .state import FilmState

    state = checkpoint["state"]
    if not isinstance(state, FilmState):
        raise TypeError(f"checkpoint state must be a FilmState, got {type(state).__name__}")
    controller = dict(checkpoint["controller"])
    # the controller's arrays (fields of the previous state) go into the archive as arrays
    arrays = {_CONTROLLER + k: np.asarray(controller.pop(k)) for k in list(controller)
              if isinstance(controller[k], np.ndarray)}
    meta = {
        "format": FORMAT, "version": checkpoint["version"], "config": checkpoint["config"].to_toml(),
        "time": float(state.time), "apex": float(state.apex), "controller": controller,
        "driver": checkpoint["driver"],
        "steps": int(checkpoint["steps"]), "rejected": int(checkpoint["rejected"]),
        "iterations": int(checkpoint["iterations"]), "outflow": float(checkpoint["outflow"]),
        "snapshots": [int(k) for k in checkpoint["snapshots"]], "columns": list(COLUMNS),
        "rejections": list(checkpoint.get("rejections", [])), "wall_time": float(checkpoint.get("wall_time", 0.0)),
    }
    # floats through repr (json): round-trips exactly; the rows as one float64 table
    meta_text = json.dumps(meta, default=_plain)
    arrays.update({name: np.asarray(getattr(state, name), float) for name in FIELDS})
    arrays["rows"] = np.array([[float(r[c]) for c in COLUMNS] for r in checkpoint["rows"]], float).reshape(-1, len(COLUMNS))
    buffer = _io.BytesIO()
    np.savez(buffer, meta=np.array(meta_text), digest=np.array(_digest(meta_text, arrays)), **arrays)
    path = pathlib.Path(path)
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "wb") as f:
        f.write(buffer.getvalue())
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load(path):
    """Read and verify a checkpoint; returns the dict :func:`save` took (``config`` as TOML
    text). Raises :class:`CheckpointError` if it is missing or damaged."""
    from .state import FilmState

    path = pathlib.Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint to resume from: {str(path)!r} does not exist")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        meta_text = str(data.pop("meta"))
        digest = str(data.pop("digest"))
        meta = json.loads(meta_text)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as err:
        raise CheckpointError(f"the checkpoint {str(path)!r} is damaged and cannot be read "
                              f"({type(err).__name__}: {err}); start the run afresh") from None
    if not {*FIELDS, "rows"} <= set(data) or _digest(meta_text, data) != digest:
        raise CheckpointError(f"the checkpoint {str(path)!r} is damaged (its content does not match its "
                              f"digest); start the run afresh")
    if meta.get("format") != FORMAT or meta.get("columns") != list(COLUMNS):
        raise CheckpointError(f"the checkpoint {str(path)!r} has format {meta.get('format')!r}; this filmflow "
                              f"reads format {FORMAT} only")
    state = FilmState(meta["time"], *(data[name] for name in FIELDS), meta["apex"])
    rows = [{c: (int(v) if c == "fixed_point_iterations" else float(v)) for c, v in zip(COLUMNS, r)}
            for r in data["rows"]]
    controller = {**meta["controller"], **{k[len(_CONTROLLER):]: v for k, v in data.items()
                                           if k.startswith(_CONTROLLER)}}
    return {**{k: meta[k] for k in ("version", "config", "driver", "steps", "rejected", "iterations", "outflow",
                                    "snapshots")}, "controller": controller, "state": state, "rows": rows,
            # absent from checkpoints written before they were kept
            "rejections": meta.get("rejections", []), "wall_time": meta.get("wall_time", 0.0)}


def load_matching(path, config):
    """:func:`load`, then refuse a checkpoint written by another filmflow version or for a
    configuration other than ``config`` (the message names the differing keys)."""
    from .config import Config

    checkpoint = load(path)
    if checkpoint["version"] != version():
        raise CheckpointError(f"the checkpoint {str(path)!r} was written by filmflow {checkpoint['version']}, "
                              f"this is {version()}: a resumed run would not continue the same computation; "
                              f"start it afresh")
    saved = Config.from_toml_string(checkpoint["config"], source=str(path))
    if saved != config:
        a, b = saved.to_dict(), config.to_dict()
        diff = [f"{s}.{k}: {a[s][k]!r} in the checkpoint, {b[s][k]!r} now" for s in a for k in a[s]
                if a[s][k] != b[s][k]]
        raise CheckpointError(f"the checkpoint {str(path)!r} belongs to another configuration "
                              f"({'; '.join(diff)}); resume with the run's own config.toml or start afresh")
    checkpoint["config"] = saved
    return checkpoint
