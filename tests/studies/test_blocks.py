"""The README's generated parts are what the code generates."""

from __future__ import annotations

import re
from pathlib import Path

from shimmy_env.physics import NLGParams

README = Path(__file__).resolve().parents[1] / "README.md"
#: The realistic-track study, which the README links to: its generated blocks are kept here too.
STUDY = README.parent / "pretrained" / "realistic_study.md"


def test_parameter_table_matches_the_dataclass() -> None:
    text = README.read_text()
    m = re.search(r"<!-- params-table -->\n(.*?)\n<!-- /params-table -->", text, re.S)
    assert m, "README lacks the params-table block"
    assert m.group(1).strip() == NLGParams.markdown_table().strip()


def test_readme_shows_the_two_commands_and_ci_calls_the_test_one() -> None:
    text = README.read_text()
    assert "make demo" in text and "make test" in text
    ci = (README.parent / ".ci" / "run").read_text()
    assert re.search(r"^make test\b", ci, re.M)


def test_results_table_comes_from_the_shipped_report() -> None:
    import json

    from agents.readme_results import DEFAULT, results_table

    text = README.read_text()
    m = re.search(r"<!-- results-table -->\n(.*?)\n<!-- /results-table -->", text, re.S)
    assert m, "README lacks the results-table block"
    assert m.group(1).strip() == results_table(json.loads(DEFAULT.read_text())).strip()


def test_realistic_ablation_table_comes_from_its_csv() -> None:
    from agents.realistic_ablation import DEFAULT, FIGURE, ablation_table, read_rows

    m = re.search(r"<!-- realistic-ablation -->\n(.*?)\n<!-- /realistic-ablation -->", STUDY.read_text(), re.S)
    assert m, "the study lacks the realistic-ablation block"
    rows = read_rows(DEFAULT)
    assert m.group(1).strip() == ablation_table(rows).strip()
    assert FIGURE.is_file()
    # every ablation config of the CSV is a file of configs/realistic_ablation/
    cfgs = {r["config"] for r in rows if r["kind"] == "policy"} - {"ppo_realistic"}
    folder = README.parent / "configs" / "realistic_ablation"
    assert cfgs == {p.stem for p in folder.glob("*.yaml")}


def test_excitation_replicate_table_comes_from_its_csv() -> None:
    from agents.excitation_replicates import DEFAULT, FIGURE, read_rows, replicate_table

    m = re.search(r"<!-- excitation-replicates -->\n(.*?)\n<!-- /excitation-replicates -->", STUDY.read_text(), re.S)
    assert m, "the study lacks the excitation-replicates block"
    rows = read_rows(DEFAULT)
    assert m.group(1).strip() == replicate_table(rows).strip()
    assert FIGURE.is_file()
    # the held-out grid itself is one of the replicates, and the tuning grid's seed is not
    seeds = {int(r["seed"]) for r in rows}
    assert 200001 in seeds and 100000 not in seeds and len(seeds) >= 3


def test_realistic_heldout_table_comes_from_its_csv() -> None:
    from agents.realistic_results import DEFAULT, read_rows, results_table

    m = re.search(r"<!-- realistic-heldout -->\n(.*?)\n<!-- /realistic-heldout -->", README.read_text(), re.S)
    assert m, "README lacks the realistic-heldout block"
    rows = read_rows(DEFAULT)
    assert m.group(1).strip() == results_table(rows).strip()
    # exactly one shipped seed, of the packaged config; every config has the seeds 0, 1, 2
    assert [(r["group"], r["seed"]) for r in rows if r["shipped"] == "1"] == [("ppo_realistic", "0")]
    for g in {r["group"] for r in rows if r["group"]}:
        assert sorted(int(r["seed"]) for r in rows if r["group"] == g) == [0, 1, 2]


def test_realistic_targets_block_comes_from_the_heldout_csv() -> None:
    from agents.realistic_results import DEFAULT, FIGURE, read_rows, targets_table

    m = re.search(r"<!-- realistic-targets -->\n(.*?)\n<!-- /realistic-targets -->", README.read_text(), re.S)
    assert m, "README lacks the realistic-targets block"
    assert m.group(1).strip() == targets_table(read_rows(DEFAULT)).strip()
    assert FIGURE.is_file() and FIGURE.name in README.read_text()


def test_realistic_variants_block_comes_from_its_csv() -> None:
    import json

    from agents import read_csv_rows
    from agents.realistic_results import VARIANT_COLUMNS, VARIANTS, variant_table

    m = re.search(r"<!-- realistic-variants -->\n(.*?)\n<!-- /realistic-variants -->", README.read_text(), re.S)
    assert m, "README lacks the realistic-variants block"
    rows = read_csv_rows(VARIANTS, VARIANT_COLUMNS)
    assert m.group(1).strip() == variant_table(rows).strip()
    kws = {r["variant"]: json.loads(r["env_kwargs"]) for r in rows}
    assert {"measurement_delay_steps": 1} in kws.values() and {"mr_saturation": 2.5} in kws.values()


def test_ramp_oracle_block_comes_from_its_csv() -> None:
    from agents.ramp_tuning import ORACLE, oracle_table, read_oracle

    m = re.search(r"<!-- ramp-oracle -->\n(.*?)\n<!-- /ramp-oracle -->", STUDY.read_text(), re.S)
    assert m, "the study lacks the ramp-oracle block"
    assert m.group(1).strip() == oracle_table(read_oracle(ORACLE)).strip()


def test_readme_and_study_link_each_other_and_their_images_exist() -> None:
    text, study = README.read_text(), STUDY.read_text()
    assert "(pretrained/realistic_study.md)" in text
    assert "The realistic track" in study and "## The realistic track" in text
    for doc, body in ((README, text), (STUDY, study)):
        for target in re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", body):
            assert (doc.parent / target).is_file(), f"{doc.name} shows a missing image {target}"
    # every section the README sends the reader to in the study is one of its headings
    heads = set(re.findall(r"^## (.+)$", study, re.M))
    for ref in re.findall(r'the study\'s "([^"]+)"', text.replace("\n  ", " ").replace("\n", " ")):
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


def test_readme_names_the_makefiles_extras_and_torch_pin() -> None:
    make = (README.parent / "Makefile").read_text()
    extras = re.search(r"^EXTRAS \?= (\S+)$", make, re.M)
    torch = re.search(r"^TORCH_SPEC \?= (\S+)$", make, re.M)
    assert extras and torch
    text = " ".join(README.read_text().split())  # line breaks do not matter
    assert f"`{extras.group(1)}` extras" in text and f"`{torch.group(1)}`" in text
