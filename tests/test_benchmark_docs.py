"""The benchmark numbers on the pages are the benchmark's own: the latency tables of
docs/methods.md and benchmarks/README.md are rendered from `benchmarks/results/latency.json`
(`benchmarks/tables.py`), and the charts shown on the methods page are the committed benchmark
charts, byte for byte."""

import json
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import tables  # noqa: E402 - from benchmarks/, put on the path first


def test_latency_tables_on_the_pages_are_rendered_from_the_results():
    res = json.loads((ROOT / "benchmarks" / "results" / "latency.json").read_text())
    for path in (ROOT / "docs" / "methods.md", ROOT / "benchmarks" / "README.md"):
        page = path.read_text()
        assert "<!-- latency-table -->" in page, path
        assert tables.render(page, res) == page, path


def test_latency_table_states_every_job_and_the_numba_ratio():
    res = json.loads((ROOT / "benchmarks" / "results" / "latency.json").read_text())
    text = tables.latency_table(res)
    for name in ("map", "sweep1000"):
        d = res["jobs"][name]
        assert d["numba_steady_s"] > 0 and d["egjax_run_s"] > 0
        assert f"{d['numba_steady_s'] / d['egjax_run_s']:.2f}" in text


def test_charts_on_the_page_are_the_benchmark_charts():
    for name in ("latency.png", "work_precision.png"):
        assert (ROOT / "docs" / "figures" / name).read_bytes() == (ROOT / "benchmarks" / "results" / name).read_bytes()
