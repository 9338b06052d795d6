"""Compiled programs: traced once per scene structure, compiled once per shape, reused across
commands, calls and processes.

A user times egjax from pressing enter to the answer, so compilation counts. Three layers keep
it off the critical path:

1. **In memory.** A program is keyed by its name and the tree structure of its arguments (the
   scene's structure: material, electric coupling or none, convention; the method's static
   fields). Every number (P, V, J_m, tolerances, ...) is an array leaf, so new values never
   recompile. With `poly` (the search's kernels, `_kernels.py`) the leading axes of the arguments
   are symbolic: one trace serves every number of lanes and modes, and each concrete shape is one
   XLA compilation (`_Program.executable`); other programs are keyed by their shapes too.
2. **Exported programs on disk.** On first use the program is traced once and saved with
   `jax.export` (StableHLO, `<cache>/programs/`); a later process deserializes it instead of
   tracing the Python code again (tracing a solver program takes seconds).
3. **XLA's persistent compilation cache** (`<cache>/xla/`) holds the compiled executables, so
   a later process loads instead of compiling.

On a CPU the programs are compiled with `CPU_COMPILER_OPTIONS` (XLA's classic emitter and LLVM
optimisation level 1: about half the compilation of XLA's defaults for the same run time), the
continuation step and the Stroh tables on few lanes at level 0 (`CPU_OPT_LEVEL`). `prepare` builds a program
without running it, so a job can compile a program while another runs (`egjax.sensitivity`);
`BUILD_CLOCK` is the wall time spent building, however many builds ran side by side.

The cache directory is `$EGJAX_CACHE`, default `~/.cache/egjax`; `EGJAX_CACHE=""` switches
layers 2 and 3 off. Keys include the egjax, JAX and jaxlib versions, a hash of egjax's source
files and the backend, so an upgrade or an edit never loads a stale program. `egjax warmup`
fills the cache for the common structures (useful on clusters before a sweep).
"""

from __future__ import annotations

import hashlib
import os
import pathlib
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ._files import replacing

__all__ = ["Bound", "cache_dir", "mode_bucket", "prepare", "run", "stats", "TRACES"]

# name -> number of times the Python function of that program was traced (tests read this)
TRACES: dict[str, int] = {}
_MEMO: dict[str, Any] = {}
_FAST: dict[tuple, Any] = {}  # (name, treedefs, leaf shapes, in_memory) -> an executable of a `_MEMO` program
_LOCK = threading.Lock()
_STATE = {"configured": False}
BUCKETS = (4, 24, 64, 128, 256, 512, 1024)
# XLA options for egjax's programs on the CPU (benchmarks/README.md, both measured on the batched
# search's programs): XLA's classic elemental emitter (its newer CPU fusion emitters spend about a
# quarter more compilation on these loop-heavy programs for the same run time), and LLVM's
# optimisation level 1 instead of XLA's default 2, which nearly halves the compilation of a
# critical-ratio program (13.6 -> 7.6 s on a busy core) for the same run time to noise (0.40 vs
# 0.34 s for 12 points x 19 modes). Part of XLA's cache key; edit or clear to change.
CPU_COMPILER_OPTIONS: dict[str, Any] = {"xla_cpu_use_fusion_emitters": False, "xla_backend_optimization_level": 1}
# Programs whose LLVM optimisation barely matters for their run time on few lanes compile at level
# 0 there (about half of level 1's XLA seconds): the continuation step (0.48 against 0.32 ms per
# call for 16 lanes; its results agree to one unit in the last place) and the Stroh tables (0.60 ms
# both, bitwise equal). On many lanes level 0 does not vectorise and runs several times slower
# (384 lanes: 12.1 against 3.3 ms and 7.5 against 2.9 ms), and the residual's Diffrax loop runs
# 5.8x slower at 0 on any: those stay at 1. Measured on the Section 5.2 scene's kernels
# (benchmarks/README.md): a program name and the most lanes compiled at level 0.
CPU_OPT_LEVEL: dict[str, int] = {"base_step": 32, "stroh_tables": 32}


class _BuildClock:
    """Wall-clock seconds during which at least one program was being built (traced, compiled or
    loaded) in this process: builds run side by side on several threads, so their own durations
    add up to more than the time a user waited for them."""

    def __init__(self):
        self.lock, self.active, self.since, self.total = threading.Lock(), 0, 0.0, 0.0

    def __enter__(self):
        with self.lock:
            if self.active == 0:
                self.since = time.perf_counter()
            self.active += 1

    def __exit__(self, *exc):
        with self.lock:
            self.active -= 1
            if self.active == 0:
                self.total += time.perf_counter() - self.since

    def seconds(self) -> float:
        with self.lock:
            return self.total + (time.perf_counter() - self.since if self.active else 0.0)


BUILD_CLOCK = _BuildClock()

# XLA persistent-cache hits seen by this thread (JAX records the event in the compiling thread):
# an executable whose `compile` saw one was loaded, any other was compiled
_HITS = threading.local()


def _count_hit(event: str, **_) -> None:
    if event == "/jax/compilation_cache/cache_hits":
        _HITS.n = getattr(_HITS, "n", 0) + 1


jax.monitoring.register_event_listener(_count_hit)


def cpu_options(name: str, shapes=()) -> dict[str, Any]:
    """The XLA options a program of this name is compiled with on a CPU, for leaf shapes `shapes`
    ((shape, dtype) pairs: their largest leading axis is the program's lane count)."""
    lanes = max((s[0][0] for s in shapes if len(s[0])), default=0)
    if name in CPU_OPT_LEVEL and lanes <= CPU_OPT_LEVEL[name]:
        return dict(CPU_COMPILER_OPTIONS, xla_backend_optimization_level=0)
    return dict(CPU_COMPILER_OPTIONS)


def mode_bucket(n: int) -> int:
    """Padded length of a mode axis of n modes (a few sizes, so programs are shared)."""
    for b in BUCKETS:
        if n <= b:
            return b
    return int(2 ** np.ceil(np.log2(n)))


def cache_dir() -> pathlib.Path | None:
    """The cache directory (`$EGJAX_CACHE`, default `~/.cache/egjax`), or None when disabled."""
    d = os.environ.get("EGJAX_CACHE")
    if d is None:
        d = os.path.join(os.path.expanduser("~"), ".cache", "egjax")
    return pathlib.Path(d) if d else None


def _configure() -> None:
    """Point JAX's persistent compilation cache at `<cache>/xla` unless the user set one."""
    if _STATE["configured"]:
        return
    _STATE["configured"] = True
    d = cache_dir()
    if d is None or jax.config.jax_compilation_cache_dir:
        return
    (d / "xla").mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(d / "xla"))
    # (every kernel: one at LLVM optimisation level 0 compiles in 0.3-0.4 s; tiny programs of a few
    # operations stay out)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.1)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def _source_hash() -> str:
    if "source" not in _STATE:
        h = hashlib.sha256()
        root = pathlib.Path(__file__).parent
        for p in sorted(root.rglob("*.py")):  # the subpackages (_methods/, _energies/) too
            h.update(p.relative_to(root).as_posix().encode())
            h.update(p.read_bytes())
        _STATE["source"] = h.hexdigest()[:16]
    return _STATE["source"]


def _versions() -> str:
    if "versions" not in _STATE:
        from importlib.metadata import version

        _STATE["versions"] = ",".join(f"{p}={version(p)}" for p in
                                      ("jax", "jaxlib", "equinox", "diffrax", "optimistix", "lineax"))
    return _STATE["versions"]


def _canonical(x):
    """Array leaves with fixed dtypes (no weak types), so values never change the program. Host
    values stay NumPy arrays (a compiled program takes them as they are: no device copy per call)."""
    if isinstance(x, (bool, np.bool_)):
        return np.asarray(x, bool)
    if isinstance(x, (int, np.integer)):
        return np.asarray(x, np.int32)
    if isinstance(x, (float, np.floating)):
        return np.asarray(x, np.float64)
    if isinstance(x, np.ndarray):
        kind = x.dtype.kind
        if kind == "f" and x.dtype != np.float64:
            return x.astype(np.float64)
        if kind in "iu" and x.dtype != np.int32:
            return x.astype(np.int32)
        return x
    if isinstance(x, jax.Array):
        dt = x.dtype
        if jnp.issubdtype(dt, jnp.floating):
            return jnp.asarray(x, jnp.float64) if dt != jnp.float64 or x.weak_type else x
        if jnp.issubdtype(dt, jnp.integer):
            return jnp.asarray(x, jnp.int32) if dt != jnp.int32 or x.weak_type else x
        return jnp.asarray(x) if x.weak_type else x
    return x


# Modules whose code is covered by the key (egjax's source hash, the library versions). Code from
# anywhere else (a user's material class or energy function) is not: its program is never saved to
# or loaded from disk, since an edit of that code would leave the tree structure - and so the key -
# unchanged and load a stale program. (XLA's own cache stays safe: it is keyed by the traced HLO.)
_KNOWN = ("egjax", "jax", "jaxlib", "diffrax", "optimistix", "equinox", "lineax", "numpy", "builtins")


def _foreign(obj, depth: int = 0) -> bool:
    """True if `obj` holds a module or function from outside `_KNOWN` (user code)."""
    if depth > 8:
        return False
    if isinstance(obj, (list, tuple)):
        return any(_foreign(o, depth + 1) for o in obj)
    if isinstance(obj, dict):
        return any(_foreign(o, depth + 1) for o in obj.values())
    if isinstance(obj, type) or callable(obj) and not hasattr(obj, "__dataclass_fields__"):
        mod = getattr(obj, "__module__", None) or ""
        return bool(mod) and mod.split(".")[0] not in _KNOWN
    if hasattr(obj, "__dataclass_fields__"):  # eqx.Module and other dataclasses
        if type(obj).__module__.split(".")[0] not in _KNOWN:
            return True
        return any(_foreign(getattr(obj, f, None), depth + 1) for f in obj.__dataclass_fields__)
    return False


class _Program:
    """One program: traced (or loaded from disk) once, compiled once per concrete shape.

    `specs` are the argument shapes the program is traced for; with symbolic dimensions (`poly` of
    `_program`: the lane and mode axes of a search's kernels) one exported module serves every
    lane count and mode bucket, and each concrete shape is only an XLA compilation (itself cached
    on disk by XLA's persistent cache)."""

    def __init__(self, name, fn, treedef, specs, key, disk: bool = True):
        self.name, self.fn, self.treedef, self.specs, self.key = name, fn, treedef, specs, key
        self.disk = disk
        self.lock = threading.Lock()  # one build per program; different programs build side by side
        self.exported = None
        self.traced = False
        self.executables: dict[tuple, Any] = {}  # concrete (shape, dtype) of every leaf -> compiled
        self.info: dict[str, Any] = {"trace_s": 0.0, "compile_s": 0.0, "shapes": 0}

    @property
    def compiled(self):
        """The executable of the program's own specs (non-symbolic programs), or None."""
        return self.executables.get(tuple((s.shape, s.dtype) for s in self.specs))

    def _flat(self, *leaves):
        TRACES[self.name] = TRACES.get(self.name, 0) + 1
        return self.fn(*jax.tree.unflatten(self.treedef, leaves))

    def ensure_exported(self, shapes, progress=None) -> None:
        """Trace (or load) the exported module, so that `executable` only compiles (a build can
        trace one program on this thread while others compile on other threads)."""
        with self.lock, BUILD_CLOCK:
            if not self.traced and shapes not in self.executables:
                self._export(progress)

    def _export(self, progress):
        """Trace (or load) the exported module, once."""
        t0 = time.perf_counter()
        d = cache_dir() if self.disk else None
        path = None if d is None else d / "programs" / f"{self.name}-{self.key}.exported"
        if path is not None and path.exists():
            try:
                self.exported = jax.export.deserialize(bytearray(path.read_bytes()))
                self.info["source"] = "disk"
            except Exception:  # a damaged or foreign file: trace again
                self.exported = None
        if self.exported is None:
            if progress:
                progress(f"tracing {self.name}")
            try:
                self.exported = jax.export.export(jax.jit(self._flat))(*self.specs)
                if path is not None:
                    path.parent.mkdir(parents=True, exist_ok=True)
                    with replacing(path) as tmp, open(tmp, "wb") as f:
                        f.write(self.exported.serialize())
            except Exception:  # not exportable here: compile per shape with jax.jit
                self.exported = None
            self.info["source"] = "traced"
        self.traced = True
        self.info["trace_s"] += time.perf_counter() - t0

    def executable(self, shapes: tuple, progress: Callable[[str], None] | None):
        """The compiled program for concrete leaf shapes `shapes` ((shape, dtype) per leaf)."""
        progress = _progress(progress)
        with self.lock, BUILD_CLOCK:  # held while building: a second caller waits for this build, others go on
            ex = self.executables.get(shapes)
            if ex is not None:
                return ex
            if not self.traced:
                self._export(progress)
            t0 = time.perf_counter()
            if progress:
                progress(f"compiling {self.name}" if self.info["source"] == "traced" else f"loading {self.name}")
            target = jax.jit(self.exported.call) if self.exported is not None else jax.jit(self._flat)
            lowered = target.lower(*(jax.ShapeDtypeStruct(s, d) for s, d in shapes))
            options = cpu_options(self.name, shapes) if jax.default_backend() == "cpu" else {}
            hits = getattr(_HITS, "n", 0)
            try:
                ex = lowered.compile(compiler_options=dict(options) or None)
            except jax.errors.JaxRuntimeError:  # an XLA without these options: its defaults
                ex = lowered.compile()
            loaded = getattr(_HITS, "n", 0) > hits
            self.info["xla_loaded" if loaded else "xla_compiled"] = self.info.get(
                "xla_loaded" if loaded else "xla_compiled", 0) + 1
            self.info["compile_s"] += time.perf_counter() - t0
            self.info["shapes"] += 1
            self.executables[shapes] = ex
            return ex


def _symbolic(poly, args, leaves_per_arg):
    """The specs of `args` with symbolic leading dimensions: `poly[i]` names the leading axes of
    every array leaf of argument i (e.g. ("L",) for a lane axis, ("L", "M") for lanes x modes),
    one shared scope of names for the whole program."""
    names = sorted({n for p in poly for n in p})
    dims = dict(zip(names, jax.export.symbolic_shape(", ".join(names)), strict=True)) if names else {}
    specs = []
    for names_i, leaves in zip(poly, leaves_per_arg, strict=True):
        for x in leaves:
            shape = tuple(np.shape(x))
            k = min(len(names_i), len(shape))
            specs.append(jax.ShapeDtypeStruct(tuple(dims[n] for n in names_i[:k]) + shape[k:], x.dtype))
    return tuple(specs)


def _program(name: str, fn: Callable, args, in_memory: bool, progress, poly=None):
    """The program for (name, structure and shapes of args), the flat array arguments and their
    concrete shapes. `poly`: per argument, the names of its leaves' symbolic leading axes (the
    program is then shared by every size of those axes)."""
    _configure()
    progress = _progress(progress)
    leaves, treedef = jax.tree.flatten(args)
    leaves = [x if in_memory and isinstance(x, jax.Array) else _canonical(x) for x in leaves]
    shapes = tuple((np.shape(x), x.dtype) for x in leaves)
    if poly is not None and not in_memory:
        per_arg = [[_canonical(x) for x in jax.tree.leaves(a)] for a in args]
        specs = _symbolic(poly, args, per_arg)
    else:
        specs = tuple(jax.ShapeDtypeStruct(s, d) for s, d in shapes)
    ident = "|".join([name, str(treedef), repr([(str(s.shape), str(s.dtype)) for s in specs]), _versions(),
                      _source_hash(), jax.default_backend(), str(jax.config.jax_enable_x64), str(in_memory)])
    key = hashlib.sha256(ident.encode()).hexdigest()[:20]
    with _LOCK:
        prog = _MEMO.get(key)
        if prog is None:
            try:
                disk = not _foreign(args)
            except Exception:  # when in doubt, keep the program off the disk
                disk = False
            prog = _MEMO[key] = _Program(name, fn, treedef, specs, key, disk=disk)
    if in_memory:
        with prog.lock:
            if shapes not in prog.executables:
                prog.executables[shapes] = jax.jit(prog._flat)
                prog.info["source"] = "jit"
    return prog, leaves, shapes


def prepare(name: str, fn: Callable, *args, progress: Callable[[str], None] | None = None, poly=None) -> None:
    """Build (trace, compile or load) the program `run(name, fn, *args)` would use, without running it.

    Only the structure and shapes of `args` matter, so a job can compile a program it needs later
    while another program compiles or runs on a second thread (XLA releases the GIL)."""
    prog, _, shapes = _program(name, fn, args, False, progress, poly)
    prog.executable(shapes, progress)


def run(name: str, fn: Callable, *args, progress: Callable[[str], None] | None = None,
        in_memory: bool = False) -> dict:
    """Run `fn(*args)` (a pure function returning a dict of arrays) as a cached compiled program.

    Every leaf of `args` becomes an array argument; the tree structure (which holds the static
    fields of scenes, methods and searches) and the leaf shapes select the program.
    `in_memory=True` (sharded arguments) uses `jax.jit` only: no export, placement as given."""
    prog, leaves, shapes = _program(name, fn, args, in_memory, progress)
    ex = prog.executable(shapes, progress) if not in_memory else prog.executables[shapes]
    t0 = time.perf_counter()
    out = jax.block_until_ready(ex(*leaves))
    prog.info["run_s"] = time.perf_counter() - t0
    return out


class Bound:
    """`run(name, fn, *fixed, *args)` for many calls with the same leading arguments `fixed` (a
    search's scenes and method): those are flattened and converted once, so that a call costs one
    flatten of `args` and a dict lookup (the kernels of a host-driven search are called a few
    times per iteration). `poly`: the symbolic leading axes of every argument (fixed ones first),
    as for `_program`. The outputs are not waited for (a caller that reads them on the host
    waits then; one that passes them to the next kernel does not)."""

    def __init__(self, name: str, fn: Callable, *fixed, in_memory: bool = False, poly=None):
        self.name, self.fn, self.fixed, self.in_memory, self.poly = name, fn, fixed, in_memory, poly
        leaves, self.tree = jax.tree.flatten(fixed)
        self.leaves = [x if in_memory and isinstance(x, jax.Array) else _canonical(x) for x in leaves]
        self.shapes = tuple((np.shape(x), x.dtype) for x in self.leaves)

    def program(self, *args):
        """(the program, the concrete leaf shapes) a call with `args` would run (nothing built)."""
        prog, _, shapes = _program(self.name, self.fn, self.fixed + args, self.in_memory, None, self.poly)
        return prog, shapes

    def _get(self, args, progress):
        leaves, tree = jax.tree.flatten(args)
        leaves = [x if self.in_memory and isinstance(x, jax.Array) else _canonical(x) for x in leaves]
        key = (self.name, self.tree, tree, self.shapes, tuple((np.shape(x), x.dtype) for x in leaves), self.in_memory)
        ex = _FAST.get(key)
        if ex is None:
            prog, _, shapes = _program(self.name, self.fn, self.fixed + args, self.in_memory, progress, self.poly)
            ex = _FAST[key] = prog.executable(shapes, progress) if not self.in_memory else prog.executables[shapes]
        return ex, leaves

    def build(self, *args, progress: Callable[[str], None] | None = None) -> None:
        """Compile (or load) the program for arguments like `args`, without running it."""
        self._get(args, progress)

    def __call__(self, *args, progress: Callable[[str], None] | None = None):
        ex, leaves = self._get(args, progress)
        return ex(*self.leaves, *leaves)


def stats(name: str | None = None) -> dict:
    """Build information of the programs used in this process (trace/compile seconds, source, the
    number of shapes compiled): all, or those of one kind (`name`, e.g. "residual"), by name (the
    programs of one name for several scene structures are summed)."""
    out: dict[str, dict] = {}
    for p in _selected(name):
        info = out.setdefault(p.name, {"trace_s": 0.0, "compile_s": 0.0, "shapes": 0, "structures": 0})
        info["structures"] += 1
        for k, v in p.info.items():
            if k == "source":
                info["source"] = ",".join(sorted(set(filter(None, info.get("source", "").split(","))) | {v}))
            elif isinstance(v, (int, float)):
                info[k] = info.get(k, 0) + v
    return out


def _selected(name):
    return [p for p in list(_MEMO.values()) if name is None or p.name == name or p.name.startswith(name + "_")]


def programs() -> list[dict]:
    """Every program of this process: name, key (the structure it was built for), source, seconds."""
    return [dict(name=p.name, key=p.key, **p.info) for p in list(_MEMO.values())]


def build_summary(name: str | None = None) -> dict:
    """The programs of one kind (all by default) together: summed `trace_s` and `compile_s` (XLA's
    compilation, as `stats` reports it; builds run side by side, so these add up to more than the
    wait), `source` their origins ("traced", "disk", ..., joined by commas), `programs` and
    `executables` their numbers, `xla_compiled` and `xla_loaded` how many of those executables XLA
    compiled and how many it loaded from its persistent cache, and `wall_s` the wall-clock seconds
    of all builds of the process (`BUILD_CLOCK`)."""
    info = [p.info for p in _selected(name)]
    return dict(trace_s=sum(v.get("trace_s", 0.0) for v in info), compile_s=sum(v.get("compile_s", 0.0) for v in info),
                source=",".join(sorted({v.get("source", "") for v in info})), programs=len(info),
                executables=sum(v.get("shapes", 0) for v in info),
                xla_compiled=sum(v.get("xla_compiled", 0) for v in info),
                xla_loaded=sum(v.get("xla_loaded", 0) for v in info), wall_s=BUILD_CLOCK.seconds())


def say(msg: str) -> None:
    """Progress line on stderr (stdout stays clean for --json)."""
    sys.stderr.write(f"egjax: {msg}\n")
    sys.stderr.flush()


# what a call without a progress callback reports: nothing, or `say` (`show_progress`, EGJAX_PROGRESS=1)
_SHOW = {"on": os.environ.get("EGJAX_PROGRESS", "") not in ("", "0")}


def show_progress(on: bool = True) -> None:
    """Report the building of every program (tracing, compiling, loading: the minutes of a cold
    call) on stderr also where the caller passed no `progress` callback (the Python API's
    default is silence). `EGJAX_PROGRESS=1` in the environment does the same from the start."""
    _SHOW["on"] = bool(on)


def _progress(progress: Callable[[str], None] | None) -> Callable[[str], None] | None:
    return progress if progress is not None else (say if _SHOW["on"] else None)
