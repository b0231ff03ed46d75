"""The one rule of the design, read from the imports themselves: a lower
wing never imports a higher one, and nothing below the experiment wing
(``study``) reads YAML or writes files."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "rsdac_drake"

WINGS = {"control": 1, "baselines": 2, "analysis": 3, "sim": 4, "study": 5}
"""The wings, from the ground floor up (README.md, "Layout")."""

TOP = 6
"""``rsdac_drake/__init__.py`` (the public API) and ``__main__.py``."""

WRITERS = {"write_text", "write_bytes", "savefig", "savez",
           "savez_compressed", "save", "to_parquet", "to_csv", "to_json",
           "mkdir", "mkdtemp", "mkstemp", "rmtree", "unlink", "rename",
           "replace", "dump"}
"""Calls that write files (checked on modules below ``study``); ``replace``
and ``save`` are checked only as attributes of os/np/Path-like names, see
:func:`_writes`."""


def _floor(path: Path) -> int:
    parts = path.relative_to(PACKAGE).parts
    return WINGS[parts[0]] if len(parts) > 1 else TOP


def _modules():
    return sorted(PACKAGE.rglob("*.py"))


def _imported_wings(path: Path):
    """(line, wing) for every import of a rsdac_drake module in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    inside = path.relative_to(PACKAGE).parts[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(inside[:len(inside) - (node.level - 1)])
                target = base + (node.module.split(".") if node.module
                                 else [])
                names = [a.name for a in node.names]
            elif (node.module or "").split(".")[0] == "rsdac_drake":
                target = node.module.split(".")[1:]
                names = [a.name for a in node.names]
            else:
                continue
            if target:
                yield node.lineno, target[0]
            else:  # from . import wing / from rsdac_drake import name
                for name in names:
                    if name in WINGS:
                        yield node.lineno, name
        elif isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "rsdac_drake" and len(parts) > 1:
                    yield node.lineno, parts[1]


def test_every_module_is_in_a_wing():
    loose = [p.name for p in PACKAGE.glob("*.py")
             if p.name not in ("__init__.py", "__main__.py")]
    assert not loose, f"modules outside the wings: {loose}"
    assert {p.name for p in PACKAGE.iterdir() if p.is_dir()
            and p.name != "__pycache__"} <= set(WINGS) | {"models"}


def test_no_module_imports_a_higher_wing():
    violations = []
    for path in _modules():
        for line, wing in _imported_wings(path):
            if wing in WINGS and WINGS[wing] > _floor(path):
                violations.append(f"{path.relative_to(PACKAGE)}:{line} "
                                  f"imports the higher wing {wing}")
    assert not violations


def _writes(tree) -> list[str]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            func = node.func
            if isinstance(func, ast.Name) and func.id == "open":
                mode = node.args[1] if len(node.args) > 1 else next(
                    (k.value for k in node.keywords if k.arg == "mode"),
                    None)
                if isinstance(mode, ast.Constant) and any(
                        c in str(mode.value) for c in "wax+"):
                    found.append(f"{node.lineno}: open(..., {mode.value!r})")
            elif isinstance(func, ast.Attribute) and func.attr in WRITERS:
                owner = func.value
                name = owner.id if isinstance(owner, ast.Name) else ""
                if func.attr in ("replace", "save", "dump") and name not in (
                        "os", "np", "numpy", "json", "yaml", "pickle"):
                    continue  # str.replace, dataclasses.replace, ...
                found.append(f"{node.lineno}: .{func.attr}()")
    return found


def _reads_yaml(tree) -> list[str]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [f"{node.lineno}: import {a.name}" for a in node.names
                      if a.name.split(".")[0] == "yaml"]
        elif isinstance(node, ast.ImportFrom) and node.module and (
                node.module.split(".")[0] == "yaml"
                or node.module == "pydrake.common.yaml"):
            found.append(f"{node.lineno}: from {node.module}")
    return found


def test_nothing_below_study_reads_yaml_or_writes_files():
    violations = []
    for path in _modules():
        if _floor(path) >= WINGS["study"]:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        violations += [f"{path.relative_to(PACKAGE)}:{hit}"
                       for hit in _reads_yaml(tree) + _writes(tree)]
    assert not violations


def test_the_checks_see_a_violation():
    """The checks above would fail on the code they are meant to catch."""
    bad = ast.parse("import yaml\nfrom pathlib import Path\n"
                    "Path('x').write_text('y')\nopen('f', 'w')\n")
    assert len(_reads_yaml(bad)) == 1 and len(_writes(bad)) == 2
    fake = PACKAGE / "control" / "fake.py"
    assert _floor(fake) == 1 and _floor(PACKAGE / "__init__.py") == TOP
