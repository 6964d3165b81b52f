"""The 20-line MuJoCo loop of docs/python.md runs as written and tracks as tdectl's own plant."""

import contextlib
import io
import os
import re
from pathlib import Path

import numpy as np
import pytest

import tdectl

ROOT = Path(__file__).resolve().parents[2]


def test_the_documented_mujoco_loop_tracks_as_tdectls_plant():
    pytest.importorskip("mujoco")
    text = (ROOT / "docs/python.md").read_text()
    code = re.search(r"```python\n(import numpy.*?)```", text, re.S).group(1)
    assert len(code.strip().splitlines()) <= 20
    out = io.StringIO()
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(out):
            exec(compile(code, "docs/python.md", "exec"), {})
    finally:
        os.chdir(cwd)
    printed = np.array([float(x) for x in re.findall(r"[-+]?\d*\.\d+(?:e[-+]?\d+)?", out.getvalue())])
    summary, _ = tdectl.run(ROOT / "scenarios/ch2/table2.1-aismc.toml", set={"duration": 10.0})
    own = np.degrees(summary["rms"])
    assert printed.shape == (3,)
    assert np.all(np.abs(printed - own) <= 0.05 * own), f"MuJoCo {printed} vs tdectl {own}"
