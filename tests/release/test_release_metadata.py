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
    for d in ("tests", "benchmarks", "agents", "pretrained"):
        assert f"prune {d}" in manifest
    assert "bash .ci/check_dist.sh" in (ROOT / ".ci" / "run").read_text()
