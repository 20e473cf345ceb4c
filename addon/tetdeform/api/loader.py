"""Loads the compiled module (tetdeform._native) and says why when it does not load."""
import os
import sys

__all__ = ["native", "load_failure"]  # native: the compiled module, for the API's modules


def load_failure(error):
    """What to tell the user when _native does not load, by its real cause: another copy of the
    add-on is loaded, a shared library the module needs is missing, or the module is not built
    for this Python (whose version is the one that counts; Blender's sys.executable is Blender
    itself, not an interpreter)."""
    import glob
    text = str(error)
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # the add-on folder
    if "is already registered" in text:  # pybind11's types are one per process
        return _second_copy(here)
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    built = [os.path.basename(p) for p in glob.glob(os.path.join(here, "_native*.so"))]
    # The dynamic loader names the library it could not use first ("libx.so.1: reason").
    library = os.path.basename(text.split(":")[0].strip())
    if ".so" in library and not library.startswith("_native"):
        return (f"tetdeform: the native module needs the shared library {library}, which this "
                f"machine lacks or cannot load ({text}). Install it (on Debian/Ubuntu: TetGen "
                "is libtet1.5, CHOLMOD libcholmod3, OpenMP libgomp1), or use a zip that "
                "bundles it")
    if not built:
        return (f"tetdeform: the native module _native is not built ({text}). Build it for "
                f"Python {version}: TETDEFORM_PYTHON=<a python{version}> bash scripts/setup.sh")
    return (f"tetdeform: cannot load the native module ({text}). Found {', '.join(built)}; this "
            f"Python is {version} ({sys.version.split()[0]}): a module loads only into the "
            f"Python minor version it was built for. Build it with TETDEFORM_PYTHON=<a "
            f"python{version}> bash scripts/setup.sh")


def _second_copy(here):
    """The message for a second copy of the add-on: the native module of another one already
    registered the same types, and a loaded module stays until Blender restarts."""
    own = __name__.rsplit(".", 2)[0] + "._native"
    others = [(name, module) for name, module in sys.modules.items()
              if name.endswith("._native") and name != own and hasattr(module, "TetMesh")]
    if not others:
        return ("tetdeform: another copy of TetDeform was loaded earlier in this Blender session "
                f"(this one is {here}). Keep one copy: disable and remove the other in "
                "Preferences > Add-ons, then restart Blender")
    name, module = others[0]
    package = name.rsplit(".", 1)[0]
    kind = "extension" if package.startswith("bl_ext.") else "legacy add-on"
    return (f"tetdeform: another copy of TetDeform is loaded: the {kind} '{package}' from "
            f"{os.path.dirname(os.path.abspath(module.__file__))} (this one is {here}). Only "
            f"one copy can load. Keep one: disable the {kind} '{package}' in Preferences > "
            "Add-ons and remove it, then restart Blender (its native module stays loaded until "
            "then)")


try:
    from .. import _native as native
except ImportError as error:
    raise ImportError(load_failure(error)) from error
