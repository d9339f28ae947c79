"""The compiled inner loops survive a numba disk cache written under another module name."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import handcoach.learning._compiled as compiled

_CALL = "import {0}._compiled as c; c.warm_up(); print('warm', c.__name__)"


def _run(root: Path, package: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["PYTHONPATH"] = str(root)
    return subprocess.run([sys.executable, "-c", _CALL.format(package)], cwd=root, env=env,
                          capture_output=True, text=True, timeout=300)


def test_a_cache_written_under_another_module_name_is_dropped_and_recompiled(tmp_path):
    # One copy of _compiled.py reachable as `learning._compiled` (a shell in the checkout's
    # folder) and as `other._compiled` (the installed package's name) from two roots: numba
    # keys its cache by the file, so the second import meets the first one's machine code.
    source = tmp_path / "a" / "learning"
    source.mkdir(parents=True)
    (source / "__init__.py").write_text("")
    shutil.copy(compiled.__file__, source / "_compiled.py")
    other = tmp_path / "b" / "other"
    other.mkdir(parents=True)
    (other / "__init__.py").write_text(f"__path__ = [{str(source)!r}]\n")

    first = _run(tmp_path / "a", "learning")
    assert first.returncode == 0, first.stderr
    cached = list((source / "__pycache__").glob("_compiled.*.nbc"))
    assert len(cached) == 2 and all(b"learning._compiled" in f.read_bytes() for f in cached)

    second = _run(tmp_path / "b", "other")  # `learning` is not importable from here
    assert second.returncode == 0, second.stderr
    assert "warm other._compiled" in second.stdout
    assert all(b"other._compiled" in f.read_bytes()
               for f in (source / "__pycache__").glob("_compiled.*.nbc"))
