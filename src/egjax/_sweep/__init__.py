"""Batched parameter sweeps: a TOML grid -> one labelled `xarray.Dataset` on disk (netCDF or zarr).

The grid is the Cartesian product of the swept scene parameters (the scene's numbers, the
convention, the energies' parameters) and the modes `m`. Four modules, one job each:

- `config`: the TOML tables, validated before anything is computed (`load_sweep_config`,
  `SweepConfig`, `ConfigError`);
- `points`: each point to its scene through the energy registry, the points grouped by the
  compiled solver they need, and the chunk engine (`solve_points`);
- `store`: checksummed parts, the lock, the preflight of the output, the final netCDF file;
- `driver`: `sweep()` (`egjax.sweep`), in process or as tasks on a pool of workers
  (`egjax._distributed`, which uses `config`, `points` and `store`, never `driver`).

The package itself imports `config` and `points` only, so that `egjax._distributed` can import
them while `driver` imports `egjax._distributed` without a cycle.
"""

from .config import ConfigError, SweepConfig, load_sweep_config
from .points import EXTREME, FIELDS, solve_points

__all__ = ["ConfigError", "EXTREME", "FIELDS", "SweepConfig", "load_sweep_config", "solve_points"]
