"""Loads the compiled module (tetdeform._native) and says why when it does not load."""
import sys

__all__ = ["native", "load_failure"]  # native: the compiled module, for the API's modules


def load_failure(error):
    """What to tell the user when _native does not load, by its real cause: a shared library
    the module needs is missing, or the module is not built for this Python (whose version is
    the one that counts; Blender's sys.executable is Blender itself, not an interpreter)."""
    import glob
    import os
    text = str(error)
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # the add-on folder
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


try:
    from .. import _native as native
except ImportError as error:
    raise ImportError(load_failure(error)) from error
