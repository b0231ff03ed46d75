"""The project names no file outside its own tree: the paper is cited by
its title, the iiwa data by its public source, and tests keep their own
reference data (tests/reference/)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUFFIXES = {".py", ".md", ".urdf", ".sdf", ".xml", ".yaml", ".toml", ".csv",
            ".txt", ".cfg", ".ini", ""}
# Built from pieces so that this file does not match itself.
FORBIDDEN = [re.compile(pattern) for pattern in (
    r"\.\./" + "shared", "/" + "work/", "shared/" + r"(paper|data)",
    "NOTES" + r"\.md", "seed-" + "paper", r"/home/\w+", r"/Users/\w+")]
PAPER = ("Robust Decentralized Adaptive Controller for Trajectory Tracking "
         "Control of Uncertain Robotic Manipulators")


def _project_files():
    for path in ROOT.rglob("*"):
        parts = path.relative_to(ROOT).parts
        if any(p.startswith(".") and p not in (".ci",) for p in parts) or \
                "__pycache__" in parts or any(
                    p.endswith(".egg-info") for p in parts):
            continue
        if path.is_file() and path.suffix in SUFFIXES and \
                path.stat().st_size < 2_000_000:
            yield path


def test_no_file_names_a_path_outside_the_project():
    hits = []
    for path in _project_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for number, line in enumerate(text.splitlines(), 1):
            for pattern in FORBIDDEN:
                if pattern.search(line):
                    hits.append(f"{path.relative_to(ROOT)}:{number}: {line}")
    assert not hits, "\n".join(hits)


def test_paper_cited_by_its_title():
    for name in ("README.md", "docs/theory.md"):
        text = " ".join((ROOT / name).read_text(encoding="utf-8").split())
        assert PAPER in text.replace("*", ""), name


def test_iiwa_models_cite_the_public_source_and_commit():
    commit = "deee02d4d79937e112cb428e638e7ee44d51305f"
    for name in ("models/iiwa14/iiwa14_nominal.urdf",
                 "models/iiwa14/iiwa14_true.urdf", "docs/models.md",
                 "tests/reference/iiwa14.md"):
        text = (ROOT / name).read_text(encoding="utf-8")
        assert commit in text and "RobotLocomotion/models" in text, name
