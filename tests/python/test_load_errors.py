"""When the native module cannot load, the error names the real cause."""
import os
import shutil
import subprocess
import sys

import pytest

import tetdeform as td
from tetdeform.api.loader import load_failure

ADDON = os.path.dirname(os.path.dirname(os.path.abspath(td.__file__)))


def test_missing_library_is_named():
    error = ImportError("libtet.so.1.5: cannot open shared object file: No such file or directory")
    message = load_failure(error)
    assert "libtet.so.1.5" in message and "lacks" in message
    assert "built for" not in message  # not sent after the wrong problem


def test_python_mismatch_names_the_version():
    message = load_failure(ImportError("No module named 'tetdeform._native'"))
    assert f"{sys.version_info.major}.{sys.version_info.minor}" in message
    assert sys.executable not in message


def _native_library(name):
    out = subprocess.run(["ldd", td._native.__file__], capture_output=True, text=True).stdout
    for line in out.splitlines():
        if line.strip().startswith(name) and "=>" in line:
            return os.path.realpath(line.split("=>")[1].split("(")[0].strip())
    return None


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("unshare") is None,
                    reason="hiding a library needs root and unshare (a mount namespace)")
def test_hidden_library_is_reported_by_name():
    library = _native_library("libtet")
    assert library is not None
    script = (f"mount --bind /dev/null {library} && "
              f"PYTHONPATH={ADDON} {sys.executable} -c 'import tetdeform'")
    run = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True)
    assert run.returncode != 0
    assert "libtet.so" in run.stderr and "lacks" in run.stderr, run.stderr[-2000:]


def test_second_copy_names_the_loaded_one(tmp_path):
    """The legacy add-on loaded, then the extension (bl_ext.user_default.tetdeform): the error
    names the other copy and says how to remove it, not a Python version."""
    copy = tmp_path / "bl_ext" / "user_default" / "tetdeform"
    shutil.copytree(os.path.join(ADDON, "tetdeform"), copy,
                    ignore=shutil.ignore_patterns("__pycache__"))
    script = ("import tetdeform\n"
              "try:\n"
              "    import bl_ext.user_default.tetdeform\n"
              "except ImportError as error:\n"
              "    print(error)\n")
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": f"{ADDON}{os.pathsep}{tmp_path}"})
    folder = os.path.join(ADDON, "tetdeform")
    assert run.stdout.strip() == (
        f"tetdeform: another copy of TetDeform is loaded: the legacy add-on 'tetdeform' from "
        f"{folder} (this one is {copy}). Only one copy can load. Keep one: disable the legacy "
        "add-on 'tetdeform' in Preferences > Add-ons and remove it, then restart Blender (its "
        "native module stays loaded until then)"), run.stdout + run.stderr[-2000:]


def test_second_copy_already_gone_still_says_restart():
    message = load_failure(ImportError('generic_type: type "TetMesh" is already registered!'))
    assert "another copy of TetDeform was loaded earlier" in message
    assert "restart Blender" in message and "built for" not in message
