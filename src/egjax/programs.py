"""The program cache, public (see `egjax._programs` for how programs are keyed and stored).

- `cache_dir()`: the cache directory (`$EGJAX_CACHE`, default `~/.cache/egjax`; None when off);
- `stats(name=None)`: per-program timings (trace, compile, run) and where the program came from
  (`traced`, `exported` from disk, or `memory`);
- `run(name, fn, *args, progress=None)`: call `fn(*args)` through the cache (one program per
  name, argument structure and shapes);
- `prepare(name, fn, *args, progress=None)`: build that program (trace, compile or load) without
  running it, e.g. on a second thread while another program compiles;
- `mode_bucket(n)`: the padded size of a mode axis of n modes;
- `say(msg)`: a progress line on stderr (stdout stays clean for `--json`).
"""

from ._programs import cache_dir, mode_bucket, prepare, run, say, stats

__all__ = ["cache_dir", "mode_bucket", "prepare", "run", "say", "stats"]
