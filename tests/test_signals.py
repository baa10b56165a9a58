"""SIGTERM at every phase of a command (while modules import, while the input is read, while the map is
computed, while the output is renamed into place): exit status 143, one line, nothing left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from normalkit.io import write_image

from .conftest import periodic_height

SCRIPT = r'''
import importlib, importlib.abc, os, signal, sys
phase = sys.argv[1]
from normalkit import _signals
_signals.install_signal_handlers()  # as the console script does, first

def hit():
    os.kill(os.getpid(), signal.SIGTERM)

if phase == "import":
    class Finder(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path, target=None):
            if name == "normalkit.ops.maps":
                hit()
            return None
    sys.meta_path.insert(0, Finder())
elif phase == "write":
    real = os.replace
    def replace(a, b):
        hit()
        return real(a, b)
    os.replace = replace
else:
    module, name = {"read": ("normalkit.io", "read_image"), "compute": ("normalkit.generate", "normals_from_height"),
                    "finaliser": ("normalkit.generate", "normals_from_height")}[phase]
    mod = importlib.import_module(module)
    real_fn = getattr(mod, name)
    def wrapped(*a, **k):
        out = real_fn(*a, **k)
        if phase == "finaliser":  # the exception raised where Python ignores it: the signal must not be lost
            class Victim:
                def __del__(self):
                    hit()
            Victim()
        else:
            hit()
        return out
    setattr(mod, name, wrapped)
from normalkit.cli import entry
sys.argv = ["normalkit", *sys.argv[2:]]
entry()
'''


@pytest.mark.parametrize("phase", ["import", "read", "compute", "write", "finaliser"])
def test_sigterm_at_every_phase_leaves_nothing_and_says_so(tmp_path, phase):
    src = write_image(tmp_path / "h.png", np.round(periodic_height(64, seed=1) * 255).astype(np.uint8))
    out = tmp_path / "n.png"
    p = subprocess.run([sys.executable, "-c", SCRIPT, phase, "generate", str(src), "-o", str(out)],
                       capture_output=True, text=True, timeout=120, env={**os.environ, "NORMALKIT_DEBUG": ""})
    assert p.returncode == 128 + signal.SIGTERM, (p.returncode, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert "interrupted" in lines[-1] and "Traceback" not in p.stderr, p.stderr
    if phase != "finaliser":  # there the output was complete when the signal came: it may stay
        assert sorted(f.name for f in tmp_path.iterdir()) == ["h.png"], list(tmp_path.iterdir())
    else:
        assert not [f for f in tmp_path.iterdir() if f.name.startswith(".")]
