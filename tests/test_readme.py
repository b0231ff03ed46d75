"""The README's example runs and the Quick start has exactly two commands."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks(language):
    text = README.read_text(encoding="utf-8")
    return re.findall(rf"```{language}\n(.*?)```", text, flags=re.S)


def test_quick_start_is_two_commands():
    text = README.read_text(encoding="utf-8")
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    commands = re.findall(r"```bash\n(.*?)```", section, flags=re.S)[0]
    lines = [line for line in commands.splitlines() if line.strip()]
    assert len(lines) == 2
    assert "scripts/demo.py" in lines[0]
    assert "pytest" in lines[1]


def test_readme_example_runs_and_tracks():
    (example,) = _blocks("python")
    namespace = {}
    exec(compile(example, str(README), "exec"), namespace)
    a_hat, b_hat = namespace["a_hat"], namespace["b_hat"]
    assert a_hat.shape == (3,) and b_hat.shape == (3,)
    assert np.all(a_hat > 0.0)  # the bounds adapted
    plant, context = namespace["plant"], namespace["context"]
    q = plant.GetPositions(plant.GetMyContextFromRoot(context))
    q_d = namespace["trajectory"].eval(2.0)[0]
    assert np.linalg.norm(q - q_d) < 0.05


def test_public_api_table_lists_every_exported_name():
    import rsdac_drake
    text = README.read_text(encoding="utf-8")
    section = text.split("## Public API", 1)[1].split("\n## ", 1)[0]
    missing = [name for name in rsdac_drake.__all__
               if f"`{name}" not in section]
    assert not missing
