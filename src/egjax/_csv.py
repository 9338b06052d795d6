"""A record's table as CSV (`egjax ... --csv FILE.csv`): one row per result, the record's own
numbers, under comment lines that state what it is.

The first lines start with `# `: the egjax version and kind, the full scene (`describe_record`),
the solver; then a header and the rows (`pandas.read_csv(path, comment="#")` or
`numpy.genfromtxt(path, delimiter=",", names=True)` read it). A missing number (a mode without a
root) is an empty field; a status is its name. Which rows a kind has is the table `ROWS` below.
Imports only egjax's record renderer and the status names.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Iterable
from typing import Any

from ._render import describe_record, describe_solver
from ._results import STATUS

__all__ = ["ROWS", "table", "to_csv"]


def _cgr(rec: dict) -> Iterable[dict]:
    for r in rec["results"]:
        ex = r["extreme"]
        for mm in r["modes"]:
            yield dict(V=r["V"], **mm, m_cr=ex["status"] == STATUS.ok and mm["m"] == ex["m"],
                       at_edge=bool(ex.get("at_edge")) and mm["m"] == ex["m"])


def _events(rec: dict) -> Iterable[dict]:
    yield from rec["points"]


def _critical(rec: dict) -> Iterable[dict]:
    yield from rec["modes"]


def _limits(rec: dict) -> Iterable[dict]:
    yield from rec["points"]


def _base(rec: dict) -> Iterable[dict]:
    prof = rec.get("profile") or {}
    keys = list(prof)
    for i in range(len(prof[keys[0]]) if keys else 0):
        yield {k: prof[k][i] for k in keys}


def _sensitivity_map(rec: dict) -> Iterable[dict]:
    yield from rec["map"]


def _sensitivity(rec: dict) -> Iterable[dict]:
    yield dict(m=rec["m"], status=rec["status"], ratio=rec["ratio"], **rec["grad"])


# kind -> the record's rows, one dict per row (the columns: the keys of the first row)
ROWS: dict[str, Callable[[dict], Iterable[dict]]] = dict(
    cgr=_cgr, events=_events, critical=_critical, limits=_limits, base=_base, sensitivity_map=_sensitivity_map,
    sensitivity=_sensitivity)


def table(rec: dict) -> tuple[list[str], list[list[Any]]]:
    """(columns, rows) of a record (`ROWS[rec["kind"]]`); a column that holds a list or a dict in
    the record (a mode's method details) is left out."""
    rows = list(ROWS[rec["kind"]](rec))
    cols = [k for k in (rows[0] if rows else {}) if not any(isinstance(r.get(k), (list, dict)) for r in rows)]
    return cols, [[r.get(k) for k in cols] for r in rows]


_NOT_GIVEN = ("egjax_version", "kind", "seconds", "png", "csv", "convention")


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return repr(v)  # every digit (the JSON's number)
    return str(v)


def to_csv(rec: dict) -> str:
    """The record as CSV text, its scene and solver in `# ` comment lines above the header."""
    out = io.StringIO()
    out.write(f"# egjax {rec['egjax_version']}: {rec['kind']}\n")
    if "scene" in rec:
        out.write(f"# scene: {describe_record(rec['scene'])}\n")
    if rec.get("solver"):
        out.write(f"# solver: {describe_solver(rec['solver'])}\n")
    given = {k: v for k, v in rec.items() if k not in _NOT_GIVEN and isinstance(v, (str, int, float, bool))}
    if given:  # the rest of what the result is of (a growth, the traced load) and its scalar results
        out.write("# " + ", ".join(f"{k} = {_cell(v)}" for k, v in given.items()) + "\n")
    cols, rows = table(rec)
    w = csv.writer(out, lineterminator="\n")
    w.writerow(cols)
    w.writerows([[_cell(v) for v in row] for row in rows])
    return out.getvalue()
