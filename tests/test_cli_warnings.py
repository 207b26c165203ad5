"""The CLI's warning hook: the model's ConvergenceWarning in one line, the model not loaded
for it."""

from __future__ import annotations

import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import sys, warnings
    from railldv.cli import main
    try:
        main(["config", "--help"])
    except SystemExit:
        pass
    print("dynamics loaded:", "railldv.dynamics" in sys.modules)
    warnings.warn("other advice", UserWarning)
    from railldv.dynamics.convergence import ConvergenceWarning
    warnings.warn("rail.n_modes = 25 is too few", ConvergenceWarning)
""")


def test_convergence_warning_is_one_line_and_the_model_is_loaded_only_when_used():
    done = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                          timeout=300, check=True)
    assert "dynamics loaded: False" in done.stdout
    lines = done.stderr.splitlines()
    # the model's advice: one line, no Python file:line form
    assert any(line.startswith("warning:") and "rail.n_modes = 25 is too few" in line
               for line in lines), done.stderr
    assert not any("ConvergenceWarning" in line for line in lines), done.stderr
    # any other warning keeps Python's form
    assert any("UserWarning: other advice" in line for line in lines), done.stderr
