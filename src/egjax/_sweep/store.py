"""The durable store of a sweep: checksummed parts, a lock, the preflight of the output, and the
final netCDF file with its attributes.

Each finished chunk is written atomically (temporary file + `os.replace`) to `<path>.parts/`,
with its SHA-256 in `manifest.json`; a rerun of the same configuration skips the chunks already
there (a damaged one is recomputed), so an interrupted sweep loses at most the chunk in flight. The
final store is written to a temporary name and renamed, so it is never half written; the parts are
removed afterwards. `PATH.lock` keeps a second process from writing the same store.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil

import jax
import numpy as np

from .._files import replacing
from .._results import STATUS_NAMES
from .._settings import refine_rtol
from .config import ConfigError, SweepConfig, json_default
from .points import EXTREME, FIELDS, dtype_fill, fields, sweep_method

__all__ = ["Lock", "Manifest", "assemble", "atomic_save", "dataset_attrs", "preflight", "sha256", "variable_attrs"]


def atomic_save(path: str, **arrays) -> None:
    with replacing(path, suffix=".npz") as tmp:  # np.savez adds ".npz" to a name without it
        np.savez(tmp, **arrays)


def sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class Manifest:
    """`manifest.json` in the parts folder: the config hash and the SHA-256 of every finished part.

    A part is reused only if its file is there and its checksum matches (a part truncated or
    damaged, e.g. by a full disk, is recomputed, never merged); the manifest itself is rewritten
    atomically after each part."""

    def __init__(self, path: str, digest: str, cfg: SweepConfig):
        self.path = path
        if os.path.exists(path):
            try:
                with open(path) as f:
                    data = json.load(f)
            except (OSError, json.JSONDecodeError):
                data = {}  # a damaged manifest: start the parts over (the checksums are gone with it)
            if data and data.get("config_hash") != digest:
                raise ConfigError(f"{os.path.dirname(path)} holds chunks of a different sweep; "
                                  "remove it or use --force")
            self.data = data or dict(config_hash=digest, config=json.loads(cfg.to_json()), parts={})
        else:
            self.data = dict(config_hash=digest, config=json.loads(cfg.to_json()), parts={})
        self.data.setdefault("parts", {})
        self._write()

    def _write(self):
        with replacing(self.path) as tmp, open(tmp, "w") as f:
            json.dump(self.data, f)
            f.flush()
            os.fsync(f.fileno())

    def record(self, name: str, sha: str):
        self.data["parts"][name] = sha
        self._write()

    def verified(self, path: str, name: str) -> bool:
        sha = self.data["parts"].get(name)
        if sha is None or not os.path.exists(path):
            return False
        if sha256(path) != sha:
            os.remove(path)  # damaged: recompute
            del self.data["parts"][name]
            self._write()
            return False
        return True


HELD: set[str] = set()  # the locks this process holds (the command line's Ctrl-C handler removes them)


class Lock:
    """`PATH.lock`: one `egjax sweep` per output at a time. The file holds host and pid; a lock
    left by a process that no longer runs on this host is stale and taken over."""

    def __init__(self, path: str):
        self.path = path

    def __enter__(self):
        import socket

        me = f"{socket.gethostname()} {os.getpid()}"
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    with open(self.path) as f:
                        host, pid = f.read().split()
                except (OSError, ValueError):
                    host, pid = "", "0"
                if host == socket.gethostname() and not _alive(int(pid)):
                    os.remove(self.path)  # stale: its process is gone
                    continue
                raise ConfigError(f"another egjax sweep (pid {pid} on {host or 'an unknown host'}) is writing "
                                  f"{self.path[:-5]}; wait for it, or remove {self.path} if it is no longer "
                                  "running") from None
            with os.fdopen(fd, "w") as f:
                f.write(me)
            HELD.add(self.path)
            return self
        raise ConfigError(f"could not take the lock {self.path}")

    def __exit__(self, *exc):
        HELD.discard(self.path)
        try:
            os.remove(self.path)
        except FileNotFoundError:
            pass
        return False


def _alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def preflight(final: str, n_points: int, n_modes: int) -> None:
    """Refuse before computing if the output cannot be written: an unwritable directory, or less
    free space than the store and its parts need (with a margin)."""
    folder = os.path.dirname(os.path.abspath(final)) or "."
    if not os.path.isdir(folder):
        raise ConfigError(f"output.path: the directory {folder} does not exist")
    probe = os.path.join(folder, f".egjax-write-test-{os.getpid()}")
    try:
        with open(probe, "wb") as f:
            f.write(b"0" * 4096)
        os.remove(probe)
    except OSError as e:
        raise ConfigError(f"output.path: cannot write in {folder} ({e.strerror})") from None
    need = 3 * (n_points * n_modes * len(FIELDS) + n_points * len(EXTREME)) * 8 + (1 << 20)
    free = shutil.disk_usage(folder).free
    if free < need:
        raise ConfigError(f"output.path: {free} bytes free in {folder}, the sweep needs about {need}")


_LONG_NAMES = dict(
    ratio="critical growth ratio eta/gamma (Eq. 59, path of Section 5.1)",
    eta_end="eta where the search of a mode without a root ended: the end of the path (no_bifurcation), a fold "
            "or Gent locking (no_equilibrium, gent_locking), or the failed grid point; NaN where ok",
    extreme_ratio="extreme CGR over m (Eq. 63): max for Gv < 1, min for Gv > 1",
    m_cr="mode of the extreme CGR (-1 where extreme_status is not ok)",
    m_cr_at_edge="1 where m_cr is an end of the modes searched (the highest, or the lowest above m = 2): the "
                 "extreme of the modes searched only, a mode beyond them may give a larger (smaller) ratio",
    first_m_at_edge="1 where first_m is an end of the modes searched: a mode beyond them may wrinkle first",
    gap="distance of the extreme to the runner-up mode (derivative jumps where small)",
    critical_load="first critical load along the path per mode (Vbar or Pbar, egjax.critical_loads)",
    folds_before="folds of the traced branch before the mode's root along the path",
    first_load="the load of the first event along the path (wrinkling, fold, Gent locking or the end)",
    first_m="the mode of the first event where it is wrinkling (-1 otherwise)",
)


def variable_attrs(field: str) -> dict:
    """The attributes of a store variable: CF status flags (the codes of `RESULTS`), long names."""
    if field in ("status", "extreme_status"):
        return dict(flag_values=np.arange(len(STATUS_NAMES), dtype=np.int8), flag_meanings=" ".join(STATUS_NAMES))
    if field == "first_event":
        from .._events import EVENTS

        return dict(flag_values=np.arange(len(EVENTS), dtype=np.int8), flag_meanings=" ".join(EVENTS),
                    long_name="the first event along the path")
    return {"long_name": _LONG_NAMES[field]} if field in _LONG_NAMES else {}


def dataset_attrs(cfg: SweepConfig, digest: str, method=None) -> dict:
    """The attributes of a store: the configuration and its hash, versions, the method."""
    from .. import __version__

    if method is None:  # the method the sweep's points are solved with ("auto": from their shells)
        method = sweep_method(cfg)
    return dict(config=cfg.to_json(), config_hash=digest, egjax_version=__version__, method=repr(method),
                newton_rtol=refine_rtol(cfg.solver["rtol"]), jax_version=jax.__version__,
                fixed=json.dumps({k: v for k, v in cfg.scene.items()}, default=json_default))


def assemble(cfg, digest, final, parts, names, points, pdims, shape, modes, M, method):
    import xarray as xr

    # Assemble the store from the parts (all of them: a resumed run reads what an earlier one did).
    n = len(points)
    per, point = fields(cfg.along)
    per_mode = {f: np.full((n, M), np.nan) for f in per}
    per_point = {f: np.full((n,), np.nan) for f in point}
    for name in names:
        with np.load(os.path.join(parts, name)) as z:
            idx = z["index"]
            for f in per:
                per_mode[f][idx] = z[f]
            for f in point:
                per_point[f][idx] = z[f]
    coords = {d: np.asarray(cfg.grid[d]) for d in pdims}
    coords["m"] = np.asarray(modes)
    data = {}
    for f in per:
        arr = per_mode[f].reshape(*shape, M)
        data[f] = xr.DataArray(arr.astype(dtype_fill(f)[0]), dims=[*pdims, "m"], attrs=variable_attrs(f))
    for f in point:
        arr = per_point[f].reshape(shape).astype(dtype_fill(f)[0])
        data[f] = xr.DataArray(arr, dims=pdims, attrs=variable_attrs(f))
    attrs = dataset_attrs(cfg, digest, method)
    ds = xr.Dataset(data, coords=coords, attrs=attrs).transpose(*cfg.dims)
    with replacing(final) as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")
    shutil.rmtree(parts, ignore_errors=True)
    return ds
