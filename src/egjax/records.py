"""Results as records, public (see `egjax._records`): JSON-safe dicts and one-line descriptions
that state the full scene, the solver and the egjax version.

- `envelope(kind, scene, solver=..., **results)`: the JSON document of a result, and one builder per
  kind of result (`base_record`, `limits_record`, `critical_record`, `events_record`, `cgr_record`,
  `sensitivity_record`, `sensitivity_map_record`, `sweep_record`, `demo_record`, `report_record`,
  `warmup_record`, `figures_record`);
- `render(record)`: its text, the human-readable output of the command line;
- `scene_record(scene)`, `describe_scene(scene)`, `describe_energy(energy)`: the scene as data and as text;
- `solver_record(settings or method=, search=)`, `describe_solver(record)`: the solver;
- `cgr_results(solution, Gv)`: the per-voltage, per-mode results of `critical_ratios`;
- `check_output(path, flag=...)`: refuse an output file before computing; `data_path(png)`: where
  the numbers of a figure go (`FILE.png.json`); `replacing(path)`: write an output whole (a
  temporary name renamed into place, removed if the write fails or is interrupted);
- `to_json(record)`: strict JSON (inf as "inf", NaN as null); `to_csv(record)`: its table as CSV
  under `# ` lines that state the version, the scene and the solver;
- `number(x)`: a finite float, or None;
- `STATUS`: the status names by name (`rec["status"] == STATUS.ok`), from `egjax.RESULTS`.
"""

from ._csv import to_csv
from ._energies import describe as describe_energy
from ._files import replacing
from ._records import (
    BASE_SOLVER,
    TRACE_SOLVER,
    base_record,
    cgr_record,
    cgr_results,
    check_output,
    critical_record,
    demo_record,
    describe_scene,
    envelope,
    events_record,
    figures_record,
    limits_record,
    number,
    report_record,
    scene_record,
    sensitivity_map_record,
    sensitivity_record,
    solver_record,
    sweep_record,
    to_json,
    warmup_record,
)
from ._render import describe_record, describe_solver, render
from ._results import STATUS
from ._savefig import data_path

__all__ = ["BASE_SOLVER", "STATUS", "TRACE_SOLVER", "base_record", "cgr_record", "cgr_results", "check_output",
           "critical_record", "data_path", "replacing",
           "demo_record", "describe_energy", "describe_record", "describe_scene", "describe_solver", "envelope",
           "events_record", "figures_record", "limits_record", "number", "render", "report_record", "scene_record",
           "to_csv", "sensitivity_map_record", "sensitivity_record", "solver_record", "sweep_record", "to_json",
           "warmup_record"]
