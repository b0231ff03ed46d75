"""The one rule of the design: a lower floor never imports a higher one."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "rsdac_drake"

FLOORS = {
    "params": 1, "law": 1, "dynamics": 1, "trajectories": 1,
    "uncertainty": 1, "robots": 1, "metrics": 1, "robust_term": 1,
    "controller": 2, "feedforward": 2, "baselines": 2, "sampling": 2,
    "certificate": 2, "events": 2, "sampling_check": 2, "regressor": 1,
    "slotine_li": 2, "logs": 2,
    "closed_loop": 3, "plots": 3,
    "scenarios": 4, "results": 4, "demo": 4, "campaign": 4,
    "campaign_worker": 4, "campaign_report": 4, "folders": 4, "tune": 4,
    "cli": 5, "__main__": 5, "__init__": 5,
}


def _imports(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            yield (node.module or "").split(".")[0]
        elif isinstance(node, ast.ImportFrom) and (
                node.module or "").startswith("rsdac_drake."):
            yield node.module.split(".")[1]


def test_every_module_has_a_floor():
    modules = {p.stem for p in PACKAGE.glob("*.py")}
    assert modules == set(FLOORS)


def test_no_module_imports_a_higher_floor():
    violations = []
    for path in PACKAGE.glob("*.py"):
        for imported in _imports(path):
            if FLOORS[imported] > FLOORS[path.stem]:
                violations.append(f"{path.stem} (floor {FLOORS[path.stem]})"
                                  f" imports {imported} (floor "
                                  f"{FLOORS[imported]})")
    assert not violations
