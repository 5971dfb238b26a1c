"""The repository speaks of the product: no word of how it was made, a README for users,
citations to documents it holds."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
ORDINALS = ("first|second|third|fourth|fifth|sixth|seventh|eighth|ninth|tenth|next|last|"
            "previous|earlier|later|this|that|each|every|another|one")
#: How a project's making shows in its text: its working periods, tracker numbers, tuning
#: iterations, version-control lines. (The real robot's recording days are "recording days".)
PROCESS_WORDS = re.compile("|".join((
    r"\bsess" r"ions?\b",
    r"\biss" r"ues? ?#?\d+",
    rf"\b(?:{ORDINALS}) ro" r"unds?\b",
    r"\bro" r"unds? ?#?\d+\b",
    r"\bmerged tr" r"ee\b",
    r"\bbran" r"ch(?:es)?\b",
    r"(?-i:\bREFER" r"ENCE(?:\.md)? section)",  # a document outside the repository
)), re.IGNORECASE)
TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".csv", ".xml", ".cfg", ".ini", ".log", ".json",
                 ".yaml", ".yml", ""}


def _tracked_text_files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                             cwd=ROOT, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    files = []
    for name in out.splitlines():
        path = ROOT / name
        if path.suffix in TEXT_SUFFIXES and path.is_file() and not name.endswith(".lock"):
            files.append(path)
    return files


def test_no_word_of_how_it_was_made():
    hits = []
    for path in _tracked_text_files():
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            continue
        for i, line in enumerate(text.splitlines(), 1):
            if PROCESS_WORDS.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()[:120]}")
    assert not hits, f"{len(hits)} lines:\n" + "\n".join(hits)


def test_the_pattern_finds_what_it_should():
    assert PROCESS_WORDS.search("tuned in the third " "round")
    assert PROCESS_WORDS.search("see iss" "ue 12")
    assert PROCESS_WORDS.search("as in REFER" "ENCE section 8")
    assert not PROCESS_WORDS.search("a round trip through the published format")
    assert not PROCESS_WORDS.search("rounded to 1 mm")
    assert not PROCESS_WORDS.search("the pear's cells (docs/reference.md section 8)")


def test_readme_is_for_users():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 200, f"README.md has {len(lines)} lines (at most 200)"
    long = [i for i, line in enumerate(lines, 1) if len(line) > 200]
    assert not long, f"README.md lines over 200 characters: {long}"


def test_the_model_readme_is_a_derivation_and_licence():
    lines = (ROOT / "assets" / "icub_mjcf" / "README.md").read_text().splitlines()
    assert len(lines) <= 150, f"assets/icub_mjcf/README.md has {len(lines)} lines (at most 150)"


def test_cited_documents_are_in_the_repository():
    """Code and docs cite docs/*.md by path; every one cited exists."""
    cited = set()
    for path in _tracked_text_files():
        try:
            cited |= set(re.findall(r"\bdocs/[\w/.-]+\.md\b", path.read_text()))
        except UnicodeDecodeError:
            continue
    missing = sorted(c for c in cited if not (ROOT / c).is_file())
    assert not missing, missing
