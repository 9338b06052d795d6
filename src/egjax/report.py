"""The reproduction report (`egjax report`), public: `compute()` solves every row (the Section 5.2
table in both conventions, the voltage relation, the misprints, where the consistent model
bifurcates) and `render(data)` writes the Markdown of docs/reproduction.md. `PAPER_TABLE` is
the Section 5.2 table: rows (Gv, Vbar, printed ratio, printed m_cr)."""

from ._report import PAPER_TABLE, compute, render

__all__ = ["PAPER_TABLE", "compute", "render"]
