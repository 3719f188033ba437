"""Every generated block of ``README.md``, the docs pages and the study READMEs, in one list.

A block is the text between ``<!-- NAME -->`` and ``<!-- /NAME -->`` lines of a markdown file;
:data:`BLOCKS` names, per file, each block and the function that generates it from the results
data (``docs/results/``, ``studies/*/``) or from the code (the parameter tables).

``python -m studies.results.blocks`` rewrites every block in place (``make docs`` runs it
before the build); the text is a function of the data alone, so on an unchanged checkout the
files stay byte for byte as they are.  ``--check`` rewrites nothing and exits 1 naming the
stale blocks; ``tests/studies/test_blocks.py`` does the same check.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from studies.common import REPO

__all__ = ["BLOCKS", "block", "generate", "main", "replace_block", "stale"]


def _v0_results() -> str:
    from studies.results import v0

    return v0.results_table(json.loads(v0.DEFAULT.read_text()))


def _v0_heldout() -> str:
    from studies.results import v0

    return v0.heldout_table(v0.read_heldout())


def _v0_summary() -> str:
    from studies.results import v0

    return v0.summary_table(v0.read_heldout())


def _realistic(which: str) -> Callable[[], str]:
    def gen() -> str:
        from studies.common import read_csv_rows
        from studies.results import realistic

        if which == "variants":
            return realistic.variant_table(read_csv_rows(realistic.VARIANTS, realistic.VARIANT_COLUMNS))
        rows = realistic.read_rows()
        table = {"heldout": realistic.results_table, "targets": realistic.targets_table,
                 "summary": realistic.summary_table}[which]
        return table(rows)
    return gen


def _params() -> str:
    from shimmy_env.physics import NLGParams

    return NLGParams.markdown_table()


def _preset() -> str:
    from shimmy_env.envs import realistic

    return realistic.preset_table()


def _ablation() -> str:
    from studies import realistic_ablation

    return realistic_ablation.ablation_table(realistic_ablation.read_rows())


def _replicates() -> str:
    from studies import excitation_replicates

    return excitation_replicates.replicate_table(excitation_replicates.read_rows())


def _oracle() -> str:
    from studies import ramp_tuning

    return ramp_tuning.oracle_table(ramp_tuning.read_oracle())


def _families() -> str:
    from studies import law_families

    return law_families.families_table(law_families.read_rows())


def _cem() -> str:
    from studies import cem_law

    return cem_law.cem_table(cem_law.read_rows(), cem_law.ramp_efforts())


_STUDY = "studies/realistic_rounds/README.md"
_DOCS_STUDY = "docs/studies/realistic.md"
#: (file relative to the repository, block name, generator), in file order.
BLOCKS: tuple[tuple[str, str, Callable[[], str]], ...] = (
    ("README.md", "v0-summary", _v0_summary),
    ("README.md", "realistic-summary", _realistic("summary")),
    ("docs/results/v0.md", "results-table", _v0_results),
    ("docs/results/v0.md", "v0-heldout", _v0_heldout),
    ("docs/results/realistic.md", "realistic-heldout", _realistic("heldout")),
    ("docs/results/realistic.md", "realistic-targets", _realistic("targets")),
    ("docs/results/realistic.md", "realistic-variants", _realistic("variants")),
    ("docs/pypi.md", "v0-summary", _v0_summary),
    ("docs/pypi.md", "realistic-summary", _realistic("summary")),
    ("docs/model.md", "params-table", _params),
    ("docs/model.md", "realistic-preset-table", _preset),
    (_STUDY, "excitation-replicates", _replicates),
    (_STUDY, "realistic-ablation", _ablation),
    (_STUDY, "ramp-oracle", _oracle),
    (_STUDY, "law-families", _families),
    (_STUDY, "cem-law", _cem),
    (_DOCS_STUDY, "realistic-ablation", _ablation),
    (_DOCS_STUDY, "excitation-replicates", _replicates),
    (_DOCS_STUDY, "ramp-oracle", _oracle),
    (_DOCS_STUDY, "law-families", _families),
    (_DOCS_STUDY, "cem-law", _cem),
)


def _pattern(name: str) -> re.Pattern[str]:
    return re.compile(rf"^<!-- {re.escape(name)} -->\n(.*?)^<!-- /{re.escape(name)} -->$", re.S | re.M)


def block(text: str, name: str) -> str:
    """The text between the ``<!-- name -->`` and ``<!-- /name -->`` lines of ``text`` (without
    its final newline); ValueError if the markers are missing or appear twice."""
    found = _pattern(name).findall(text)
    if len(found) != 1:
        raise ValueError(f"expected one <!-- {name} --> block, found {len(found)}")
    return str(found[0]).removesuffix("\n")


def replace_block(text: str, name: str, body: str) -> str:
    """``text`` with the ``name`` block's body replaced by ``body``."""
    block(text, name)  # exactly one
    return _pattern(name).sub(lambda m: f"<!-- {name} -->\n{body.strip()}\n<!-- /{name} -->", text)


def generate(repo: Path = REPO) -> dict[str, str]:
    """Every file of :data:`BLOCKS` (relative path -> text) with its blocks regenerated."""
    out: dict[str, str] = {}
    for rel, name, gen in BLOCKS:
        text = out.get(rel)
        if text is None:
            text = (repo / rel).read_text(encoding="utf-8")
        out[rel] = replace_block(text, name, gen())
    return out


def stale(repo: Path = REPO) -> list[str]:
    """``FILE: NAME`` of every block whose text differs from what its generator gives."""
    return [f"{rel}: {name}" for rel, name, gen in BLOCKS
            if block((repo / rel).read_text(encoding="utf-8"), name).strip() != gen().strip()]


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.results.blocks",
                                 description="Regenerate the generated blocks of README.md, docs/ and studies/.")
    ap.add_argument("--check", action="store_true", help="rewrite nothing; exit 1 if a block is stale")
    ns = ap.parse_args(sys.argv[1:] if argv is None else argv)
    if ns.check:
        bad = stale()
        for b in bad:
            print(f"stale block: {b} (run python -m studies.results.blocks)", file=sys.stderr)
        return 1 if bad else 0
    for rel, text in generate().items():
        path = REPO / rel
        if path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
            print(f"rewrote {rel}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
