"""Results as records, public (see `egjax._records`): JSON-safe dicts and one-line descriptions
that state the full scene, the solver and the egjax version.

- `envelope(kind, scene, solver=..., **results)`: the JSON document of a result;
- `scene_record(scene)`, `describe_scene(scene)`, `describe_energy(energy)`: the scene as data and as text;
- `solver_record(settings or method=, search=)`, `describe_solver(record)`: the solver;
- `cgr_results(solution, Gv)`: the per-voltage, per-mode results of `critical_ratios`;
- `check_output(path, flag=...)`: refuse an output file before computing;
- `number(x)`: a finite float, or None.
"""

from ._energies import describe as describe_energy
from ._records import (
    BASE_SOLVER,
    TRACE_SOLVER,
    cgr_results,
    check_output,
    describe_scene,
    describe_solver,
    envelope,
    number,
    scene_record,
    solver_record,
)

__all__ = ["BASE_SOLVER", "TRACE_SOLVER", "cgr_results", "check_output", "describe_energy", "describe_scene",
           "describe_solver", "envelope", "number", "scene_record", "solver_record"]
