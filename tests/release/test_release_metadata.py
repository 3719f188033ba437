"""Release metadata (issue #15): SPDX license, one version source, classifiers, the sdist's
manifest, the changelog and citation agree with the package version."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

import shimmy_env

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def project() -> dict:
    if not (ROOT / "pyproject.toml").is_file():
        pytest.skip("not a source checkout")
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_license_is_spdx_with_its_file_and_no_license_classifier(project: dict) -> None:
    meta = project["project"]
    assert meta["license"] == "MIT"
    assert meta["license-files"] == ["LICENSE"]
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    assert not [c for c in meta["classifiers"] if c.startswith("License ::")]  # PEP 639
    req = " ".join(project["build-system"]["requires"])
    m = re.search(r"setuptools>=(\d+)", req)
    assert m and int(m.group(1)) >= 77, req


def test_classifiers_name_status_audience_os_topic_and_python(project: dict) -> None:
    cls = project["project"]["classifiers"]
    for prefix in ("Development Status ::", "Intended Audience ::", "Operating System ::", "Topic ::",
                   "Programming Language :: Python :: 3."):
        assert any(c.startswith(prefix) for c in cls), prefix
    lo = project["project"]["requires-python"].removeprefix(">=")
    assert f"Programming Language :: Python :: {lo}" in cls


def test_version_has_one_source(project: dict) -> None:
    meta = project["project"]
    assert "version" not in meta and "version" in meta["dynamic"]
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "shimmy_env.__version__"}
    assert re.fullmatch(r"\d+\.\d+\.\d+", shimmy_env.__version__)


def test_changelog_and_citation_carry_the_version_and_the_env_policy() -> None:
    v = shimmy_env.__version__
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert re.search(rf"^## .*\b{re.escape(v)}\b", changelog, re.M), f"CHANGELOG.md has no section for {v}"
    assert "Environment-version policy" in changelog
    cff = (ROOT / "CITATION.cff").read_text()
    assert re.search(rf"^version: {re.escape(v)}$", cff, re.M)
    assert "Lateral Response of Nonlinear Nose-Wheel Landing Gear Models with Torsional Free Play" in cff


def test_manifest_ships_no_tests_and_ci_checks_the_dist() -> None:
    manifest = (ROOT / "MANIFEST.in").read_text().split("\n")
    for d in ("tests", "benchmarks", "agents", "studies", "configs"):
        assert f"prune {d}" in manifest
    assert "bash .ci/check_dist.sh" in (ROOT / ".ci" / "run").read_text()


def test_pypi_page_is_the_readme_without_repository_files(project: dict) -> None:
    readme = project["project"]["readme"]
    assert readme == {"file": "docs/pypi.md", "content-type": "text/markdown"}
    page = (ROOT / "docs" / "pypi.md").read_text()
    assert "![" not in page and "](docs/" not in page and "](studies/" not in page and "../shared" not in page
    assert "Lateral Response of Nonlinear Nose-Wheel Landing Gear Models with Torsional Free Play" in page
    for name in ("v0-summary", "realistic-summary"):  # the README's tables, one per track
        block = re.compile(rf"<!-- {name} -->\n(.*?)\n<!-- /{name} -->", re.S)
        m_page, m_readme = block.search(page), block.search((ROOT / "README.md").read_text())
        assert m_page and m_readme and m_page.group(1) == m_readme.group(1)
    # every extra of pyproject and every packaged config is named
    for extra in project["project"]["optional-dependencies"]:
        assert f"`[{extra}]`" in page, extra
    for cfg in sorted((ROOT / "shimmy_env" / "configs").glob("*.yaml")):
        assert f"`{cfg.stem}`" in page, cfg.stem
    assert "pip install torch --index-url https://download.pytorch.org/whl/cpu" in page
    assert "include docs/pypi.md" in (ROOT / "MANIFEST.in").read_text()


def test_readme_names_the_paper_not_a_local_path() -> None:
    text = (ROOT / "README.md").read_text()
    assert "../shared/reference" not in text
    assert "Lateral Response of Nonlinear Nose-Wheel" in text


def test_docs_site_is_strict_and_its_pages_exist() -> None:
    import yaml

    cfg = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    assert cfg["strict"] is True
    handler = cfg["plugins"][1]["mkdocstrings"]["handlers"]["python"]
    assert handler["options"]["docstring_style"] == "numpy"

    def pages(nav: object) -> list[str]:
        if isinstance(nav, str):
            return [nav]
        if isinstance(nav, list):
            return [p for item in nav for p in pages(item)]
        if isinstance(nav, dict):
            return [p for v in nav.values() for p in pages(v)]
        return []

    for page in pages(cfg["nav"]):
        assert (ROOT / "docs" / page).is_file(), page
    assert "::: shimmy_env.envs.nlg_env.NLGShimmyEnv" in (ROOT / "docs" / "env.md").read_text()
    make = (ROOT / "Makefile").read_text()
    assert "docs/quickstart.py" in make and "mkdocs build --strict" in make
    assert "make docs" in (ROOT / ".ci" / "run").read_text()
