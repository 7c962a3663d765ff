"""The README's 20-line script runs and its answer is within 1 % of the closed form; it
warns that the block starts from unloaded contacts, as the README says next to it."""

import contextlib
import io
import re
from pathlib import Path

import pytest

import blockdem as bd

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_script_prints_matching_displacements():
    text = README.read_text()
    block = text.split("## A 20-line script", 1)[1]
    script = re.search(r"```python\n(.*?)```", block, re.S).group(1)
    assert len(script.strip().splitlines()) <= 20
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.warns(bd.InputWarning,
                                                       match="Static before dynamic"):
        exec(compile(script, "README.md", "exec"), {})
    errors = [float(e) for e in re.findall(r"error ([0-9.]+)%", out.getvalue())]
    print(out.getvalue())
    assert len(errors) == 2 and max(errors) < 1.0
