"""The generated blocks of README.md, the docs pages and the study READMEs are what their
generators give from the results data (``studies.results.blocks``), and the data behind them
is what the tables say it is."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from studies.results import blocks

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
#: The realistic-track study record and its docs page.
STUDY = ROOT / "studies" / "realistic_rounds" / "README.md"
REALISTIC_PAGE = ROOT / "docs" / "results" / "realistic.md"


@pytest.mark.parametrize(("rel", "name"), [(r, n) for r, n, _ in blocks.BLOCKS], ids=lambda x: str(x))
def test_block_is_generated(rel: str, name: str) -> None:
    gen = next(g for r, n, g in blocks.BLOCKS if (r, n) == (rel, name))
    assert blocks.block((ROOT / rel).read_text(), name).strip() == gen().strip()


def test_blocks_tool_rewrites_nothing_on_a_current_checkout(tmp_path: Path) -> None:
    assert blocks.stale() == []
    # and it does rewrite a stale block (on a copy), then finds nothing stale
    rel = "docs/results/v0.md"
    copy = tmp_path / rel
    copy.parent.mkdir(parents=True)
    text = (ROOT / rel).read_text()
    copy.write_text(blocks.replace_block(text, "v0-heldout", "| stale |"))
    assert blocks.block(copy.read_text(), "v0-heldout") == "| stale |"
    regenerated = blocks.replace_block(copy.read_text(), "v0-heldout", blocks._v0_heldout())
    assert regenerated == text
    with pytest.raises(ValueError, match="expected one"):
        blocks.block("no markers", "v0-heldout")


def test_pypi_page_shows_the_readme_tables() -> None:
    page, text = (ROOT / "docs" / "pypi.md").read_text(), README.read_text()
    for name in ("v0-summary", "realistic-summary"):
        assert blocks.block(page, name) == blocks.block(text, name)


def test_realistic_ablation_configs_are_the_csvs() -> None:
    from studies.realistic_ablation import DEFAULT, FIGURE, read_rows

    rows = read_rows(DEFAULT)
    assert FIGURE.is_file()
    # every ablation config of the CSV is a file of studies/realistic_ablation/configs/
    cfgs = {r["config"] for r in rows if r["kind"] == "policy"} - {"ppo_realistic"}
    folder = ROOT / "studies" / "realistic_ablation" / "configs"
    assert cfgs == {p.stem for p in folder.glob("*.yaml")}


def test_excitation_replicates_cover_the_heldout_seed() -> None:
    from studies.excitation_replicates import DEFAULT, FIGURE, read_rows

    rows = read_rows(DEFAULT)
    assert FIGURE.is_file()
    # the held-out grid itself is one of the replicates, and the tuning grid's seed is not
    seeds = {int(r["seed"]) for r in rows}
    assert 200001 in seeds and 100000 not in seeds and len(seeds) >= 3


def test_realistic_heldout_rows() -> None:
    from studies.results.realistic import DEFAULT, FIGURE, read_rows

    rows = read_rows(DEFAULT)
    # exactly one shipped seed, of the packaged config; every config has the seeds 0, 1, 2
    assert [(r["group"], r["seed"]) for r in rows if r["shipped"] == "1"] == [("ppo_realistic", "0")]
    for g in {r["group"] for r in rows if r["group"]}:
        assert sorted(int(r["seed"]) for r in rows if r["group"] == g) == [0, 1, 2]
    assert FIGURE.is_file() and f"realistic/{FIGURE.name}" in REALISTIC_PAGE.read_text()


def test_realistic_variants_rows() -> None:
    from studies.common import read_csv_rows
    from studies.results.realistic import VARIANT_COLUMNS, VARIANTS

    rows = read_csv_rows(VARIANTS, VARIANT_COLUMNS)
    kws = {r["variant"]: json.loads(r["env_kwargs"]) for r in rows}
    assert {"measurement_delay_steps": 1} in kws.values() and {"mr_saturation": 2.5} in kws.values()


def test_v0_heldout_rows() -> None:
    from studies.results.v0 import read_heldout

    rows = read_heldout()
    assert {int(r["episodes"]) for r in rows} == {696}
    # C_max suppresses every held-out episode, so a miss is an unsuppressed episode
    cmax = next(r for r in rows if r["label"] == "passive:200")
    assert cmax["suppressed"] == cmax["episodes"]
    for r in rows:
        assert int(r["suppressed"]) + int(r["missed_vs_passive_max"]) == 696
    assert [r["label"] for r in rows if r["shipped"] == "1"] == ["ppo_default"]


def test_study_and_docs_link_each_other_and_their_images_exist() -> None:
    study, page = STUDY.read_text(), REALISTIC_PAGE.read_text()
    assert "studies/realistic_rounds/README.md" in page
    assert "docs/results/realistic.md" in study
    for doc in (STUDY, *ROOT.glob("studies/*/README.md"), *ROOT.glob("docs/**/*.md")):
        body = doc.read_text()
        for target in re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", body):
            assert (doc.parent / target).is_file(), f"{doc} shows a missing image {target}"
    # every section the results page sends the reader to in the study is one of its headings
    heads = set(re.findall(r"^## (.+)$", study, re.M))
    for ref in re.findall(r'the study\'s "([^"]+)"', " ".join(page.split())):
        assert any(h.startswith(ref) or ref in h for h in heads), f"the study has no section {ref!r}"


def test_realistic_preset_table_is_generated_from_the_preset() -> None:
    import dataclasses

    from shimmy_env.envs import realistic

    m = re.search(r"<!-- --8<-- \[start:realistic-preset\] -->\n(.*?)\n<!-- --8<-- \[end:realistic-preset\] -->",
                  README.read_text(), re.S)
    assert m, "README lacks the realistic-preset block"
    assert m.group(1).strip() == realistic.preset_table().strip()
    # the values are read from the config, not written in
    other = realistic.preset_table(dataclasses.replace(realistic.REALISTIC, c_min=10.0, encoder_bits=12))
    assert "| 10 N m s/rad (5 % of c_max) |" in other and "12 bit: 2π/2^12 = 1.5e-3 rad quantum" in other
    # the env docstring's table gives the same values
    c, doc = realistic.REALISTIC, realistic.__doc__ or ""
    for text in (f"{c.actuator_tau_s:g} s", f"{c.c_min:g} N m s/rad", f"{c.encoder_bits} (quantum",
                 f"{realistic._e(c.sensor_noise.theta_rad)} rad",
                 f"{realistic._e(c.sensor_noise.theta_dot_radps)} rad/s",
                 f"{c.sensor_noise.hub_accel_g * 1e3:g} mg", f"{realistic._e(c.track_rms_m)} m",
                 f"{c.track_length_m:g} m"):
        assert text in doc, text


def test_every_study_folder_has_a_readme_and_an_index_line() -> None:
    index = (ROOT / "studies" / "README.md").read_text()
    folders = [p for p in (ROOT / "studies").iterdir() if p.is_dir() and p.name not in ("__pycache__", "results")]
    assert len(folders) >= 8
    for folder in folders:
        readme = (folder / "README.md").read_text()
        assert f"`{folder.name}/`" in index, folder.name
        for part in ("## Question", "## Rule", "## Reproduce", "## Result"):
            assert part in readme, (folder.name, part)
