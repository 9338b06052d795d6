"""The reproduction report (`egjax report`), public: `compute()` solves every row (the Section 5.2
table in both conventions, the voltage relation, the misprints, where the consistent model
bifurcates) and `render(data)` writes the Markdown of docs/reproduction.md; `section_52()` is the
Section 5.2 table alone in both conventions (`egjax demo`). `PAPER_TABLE` is the Section 5.2
table: rows (Gv, Vbar, printed ratio, printed m_cr), also `egjax.SECTION_52`'s."""

from ._report import MODES, PAPER_TABLE, compute, render, section_52

__all__ = ["MODES", "PAPER_TABLE", "compute", "render", "section_52"]
