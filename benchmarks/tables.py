"""The benchmark tables of the docs, rendered from the committed results.

    python benchmarks/tables.py          # rewrite the tables of the pages
    python benchmarks/tables.py --check  # exit 1 if a page differs from the results

`latency_table(results)` renders `results/latency.json` (`bench_latency.py`) as the Markdown table
between the markers `<!-- latency-table -->` and `<!-- /latency-table -->` of docs/methods.md and
benchmarks/README.md; `tests/test_benchmark_docs.py` checks that the committed pages hold exactly
that table, so a number on a page is the number the benchmark measured.
"""

from __future__ import annotations

import json
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
PAGES = [os.path.join(HERE, "..", "docs", "methods.md"), os.path.join(HERE, "README.md")]
LATENCY = os.path.join(HERE, "results", "latency.json")
LABELS = {
    "demo": "`egjax demo` (Section 5.2, modes 2-12, both conventions)",
    "cgr": "`egjax cgr`, one point, modes 2-12",
    "map": "map, 20 voltages x modes 2-20, rtol 1e-8",
    "sweep": "`egjax sweep`, 40 points, modes 3-8",
    "sweep1000": "`egjax sweep`, 1000 points, modes 2-20, rtol 1e-8",
    "sensitivity": "`egjax sensitivity` (six derivatives)",
    "base": "`egjax base`",
    "cgr_default": "`egjax cgr --modes 2-20`, default scene (egjax alone)",
    "limits": "`egjax limits --along V`, default scene (egjax alone)",
    "events": "`egjax events`, 5 voltages x 3 radii, modes 2-12 (egjax alone)",
}
COLUMNS = [("egjax cold", "egjax_cold_s"), ("egjax warm", "egjax_warm_s"),
           ("egjax after compilation", "egjax_run_s"), ("Numba first call", "numba_first_call_s"),
           ("Numba cached", "numba_cached_s"), ("Numba steady", "numba_steady_s"), ("SciPy", "scipy_s")]


def _s(v, est=False):
    if v is None:
        return ""
    return (f"{v:.3g} s" if v < 100 else f"{v:.0f} s") + (" (est.)" if est else "")


def latency_table(res: dict) -> str:
    """The latency table (seconds; best of the runs) and the ratios to the Numba peer."""
    head = "| job | " + " | ".join(c for c, _ in COLUMNS) + " | after compilation: Numba / egjax |"
    rows = [head, "|" + "---|" * (len(COLUMNS) + 2)]
    for name, label in LABELS.items():
        d = res["jobs"].get(name)
        if d is None:
            continue
        cells = [_s(d.get(k), est=(k == "scipy_s" and d.get("scipy_scaled"))) for _, k in COLUMNS]
        ratio = d.get("after_compilation_vs_numba_steady")
        rows.append(f"| {label} | " + " | ".join(cells) + f" | {'' if ratio is None else f'{ratio:.2f}'} |")
    m = res["machine"]
    rows.append("")
    rows.append(f"Measured by `python benchmarks/bench_latency.py` on {m['machine']}, JAX {m['jax']}, "
                f"egjax {m.get('egjax', '?')}; best of {res.get('repeat', 1)} runs per cell "
                f"(`benchmarks/results/latency.json`).")
    return "\n".join(rows)


def render(page: str, res: dict) -> str:
    pat = re.compile(r"(<!-- latency-table -->\n)(?:.*?\n)?(<!-- /latency-table -->)", re.S)
    if not pat.search(page):
        raise SystemExit("the page has no <!-- latency-table --> markers")
    return pat.sub(lambda mt: mt.group(1) + latency_table(res) + "\n" + mt.group(2), page)


def main() -> int:
    with open(LATENCY) as f:
        res = json.load(f)
    differ = []
    for path in PAGES:
        with open(path) as f:
            page = f.read()
        new = render(page, res)
        if new != page:
            differ.append(path)
            if "--check" not in sys.argv:
                with open(path, "w") as f:
                    f.write(new)
    return 1 if differ and "--check" in sys.argv else 0


if __name__ == "__main__":
    sys.exit(main())
