"""The README's example runs and the Quick start has exactly two commands."""

import re
from pathlib import Path

import numpy as np
import pytest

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


def _diagram_section():
    text = README.read_text(encoding="utf-8")
    return text.split("## Use it in your own diagram", 1)[1].split(
        "\n## ", 1)[0]


def _run(example):
    namespace = {}
    exec(compile(example, str(README), "exec"), namespace)
    return namespace


def _tracking_error(namespace):
    """max ‖e‖ over the run, from the example's own state log, checked
    against the plant's final state."""
    plant, context = namespace["plant"], namespace["context"]
    trajectory = namespace["trajectory"]
    log = namespace["state_log"].FindLog(context)
    t, x = log.sample_times(), log.data()
    assert t[0] == 0.0 and t[-1] == pytest.approx(2.0) and len(t) > 900
    n = plant.num_positions()
    e = x[:n].T - np.array([trajectory.eval(ti)[0] for ti in t])
    e_dot = x[n:].T - np.array([trajectory.eval(ti)[1] for ti in t])
    # It starts on the trajectory, positions and velocities.
    assert np.linalg.norm(e[0]) < 1e-12 and np.linalg.norm(e_dot[0]) < 1e-12
    np.testing.assert_allclose(
        x[:, -1], plant.GetPositionsAndVelocities(
            plant.GetMyContextFromRoot(context)), rtol=0, atol=1e-9)
    np.testing.assert_allclose(namespace["e"], e, rtol=0, atol=1e-12)
    torques = namespace["torque_log"].FindLog(context).data()
    assert torques.shape == (n, len(t)) and np.all(np.isfinite(torques))
    assert np.abs(torques).max() > 1.0
    return np.linalg.norm(e, axis=1).max()


def test_readme_example_runs_and_tracks(capsys):
    example, _ = _blocks("python")
    namespace = _run(example)
    a_hat, b_hat = namespace["a_hat"], namespace["b_hat"]
    assert a_hat.shape == (3,) and b_hat.shape == (3,)
    assert np.all(a_hat > 0.0)  # the bounds adapted
    assert _tracking_error(namespace) < 0.05
    assert "max ‖e‖ = " in capsys.readouterr().out


def test_readme_idc_swap_is_exact():
    """The README's substitution, done literally: replace the
    ``controller = ...`` line by the second block, leave out the last
    statement."""
    from pydrake.systems.controllers import InverseDynamicsController
    example, swap = _blocks("python")
    section = _diagram_section()
    assert "replace the\n`controller = ...` line by" in section
    assert "leave out the last\nstatement" in section
    lines = example.splitlines()
    (index,) = [i for i, line in enumerate(lines)
                if line.startswith("controller = ")]
    assert lines[index] == ("controller = builder.AddSystem("
                            "RobustAdaptiveController(nominal, RdacParams()))")
    last = max(i for i, line in enumerate(lines) if line.startswith("a_hat"))
    assert all(line.startswith(" ") for line in lines[last + 1:] if line)
    swapped = lines[:index] + swap.splitlines() + lines[index + 1:last]
    namespace = _run("\n".join(swapped))
    assert isinstance(namespace["controller"], InverseDynamicsController)
    error = _tracking_error(namespace)
    # Drake's controller on the same mismatched arm: it tracks, worse than
    # RDAC (the README's demo table: about 16 times the RMS error).
    assert 0.05 < error < 0.5


def test_public_api_table_lists_every_exported_name():
    import rsdac_drake
    text = README.read_text(encoding="utf-8")
    section = text.split("## Public API", 1)[1].split("\n## ", 1)[0]
    missing = [name for name in rsdac_drake.__all__
               if f"`{name}" not in section]
    assert not missing
