"""mkdocs hooks: pages generated from the code, so that they cannot drift from it.

- `cli.md`: the marker `<!-- cli-reference -->` becomes the `--help` text of `egjax` and of
  every subcommand, taken from `egjax.cli.build_parser()`;
- `energies.md`: the marker `<!-- energy-registry -->` becomes the table of every registered
  material and dielectric (`egjax.MATERIALS`, `egjax.DIELECTRICS`: name, class, energy,
  parameters with their defaults and ranges).
- the benchmark charts (`benchmarks/results/*.png`) are served as `figures/<name>.png`.
"""

from __future__ import annotations

import argparse
import pathlib

from mkdocs.structure.files import File

ROOT = pathlib.Path(__file__).resolve().parent.parent
MARKER = "<!-- cli-reference -->"
ENERGIES = "<!-- energy-registry -->"


def cli_reference() -> str:
    """The help of `egjax` and of each subcommand, in the order the parser defines them."""
    from egjax.cli import build_parser

    parser = build_parser()
    parser.prog = "egjax"
    out = ["```text", parser.format_help().rstrip(), "```", ""]
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, sub in subs.choices.items():
        sub.prog = f"egjax {name}"
        out += [f"## `egjax {name}`", "", "```text", sub.format_help().rstrip(), "```", ""]
    return "\n".join(out)


def energy_table() -> str:
    """The registry's Markdown table (`egjax._energies._registry.table_markdown`)."""
    from egjax._energies._registry import table_markdown

    return table_markdown()


def on_page_markdown(markdown: str, page, config, files) -> str:
    if page.file.src_uri == "cli.md" and MARKER in markdown:
        return markdown.replace(MARKER, cli_reference())
    if page.file.src_uri == "energies.md" and ENERGIES in markdown:
        return markdown.replace(ENERGIES, energy_table())
    return markdown


def on_files(files, config):
    for png in sorted((ROOT / "benchmarks" / "results").glob("*.png")):
        files.append(File.generated(config, f"figures/{png.name}", abs_src_path=str(png)))
    return files
