"""Packaging conventions (issue 25 item 1): one version source, a licence the metadata states, a
citation file with the two papers, a changelog, ``py.typed`` in every package."""
import tomllib
from importlib.metadata import metadata, version
from pathlib import Path

import pytest
import yaml

import microcal
import puttstat
import reports
import swarmfit
from swarmfit._version import DISTRIBUTION

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
PACKAGES = ("swarmfit", "puttstat", "microcal", "reports")


def test_every_package_and_command_reports_the_one_version_of_pyproject():
    assert PYPROJECT["project"]["name"] == DISTRIBUTION
    written = PYPROJECT["project"]["version"]
    assert version(DISTRIBUTION) == written
    assert {m.__version__ for m in (swarmfit, puttstat, microcal, reports)} == {written}


@pytest.mark.parametrize("package", PACKAGES)
def test_no_package_writes_a_version_of_its_own(package):
    written = PYPROJECT["project"]["version"]
    hits = [p.relative_to(ROOT).as_posix() for p in (ROOT / package).rglob("*.py")
            if f'__version__ = "{written}"' in p.read_text()]
    assert hits == []


def test_the_licence_is_in_the_file_and_the_metadata():
    assert (ROOT / "LICENSE").read_text().startswith("BSD 3-Clause License")
    assert PYPROJECT["project"]["license"] == "BSD-3-Clause"
    meta = metadata(DISTRIBUTION)
    assert "BSD-3-Clause" in (meta.get("License-Expression") or meta.get("License") or "")


def test_the_citation_file_cites_the_software_and_both_papers():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software" and cff["license"] == "BSD-3-Clause"
    titles = [r["title"] for r in cff["references"]]
    assert titles == ["A methodology for detection and estimation in the analysis of golf putting",
                      "Particle Swarm Optimisation in Practice: Multiple Applications in a Digital Microscope System"]
    papers = (ROOT.parent / "shared" / "papers")
    if papers.is_dir():                       # the titles are the papers' own
        texts = {p.name: p.read_text(errors="replace") for p in papers.glob("*.txt")}
        assert all(any(t in text for text in texts.values()) for t in titles)


def test_a_changelog_with_an_unreleased_section():
    text = (ROOT / "CHANGELOG.md").read_text()
    assert text.startswith("# Changelog") and "## Unreleased" in text


@pytest.mark.parametrize("package", PACKAGES)
def test_every_package_is_marked_typed_and_ships_the_marker(package):
    assert (ROOT / package / "py.typed").is_file()
    assert "py.typed" in PYPROJECT["tool"]["setuptools"]["package-data"]["*"]
