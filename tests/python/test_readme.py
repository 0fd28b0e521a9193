"""The README's Python example runs and finishes (keeps the README true)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def test_readme_python_example_finishes():
    code = re.search(r"```python\n(.*?)```", README.read_text(), re.S).group(1)
    loop = 'while planner.step() != "finished":'
    assert loop in code
    # Bound the example's loop so that a regression fails instead of hanging.
    code = code.replace(loop, 'for _ in range(5000):\n    if planner.step() == "finished":\n        break')
    scope: dict = {}
    exec(compile(code, str(README), "exec"), scope)
    assert scope["planner"].diagnostics["status"] == "finished"
    assert scope["planner"].diagnostics["min_clearance_m"] > 0.0
