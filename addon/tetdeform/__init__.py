# SPDX-License-Identifier: GPL-3.0-or-later
"""TetDeform: stretch-based tetrahedral mesh manipulation (Song & Liu) for Blender.

As a Blender add-on it adds a "TetDeform" tab to the 3D viewport sidebar. Outside Blender,
`import tetdeform` gives the plain numpy API of the api package (TetMesh, tetrahedralize, cage,
embed, deform, metrics) without importing bpy.
"""

bl_info = {
    "name": "TetDeform",
    "author": "tetdeform contributors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "3D Viewport > Sidebar > TetDeform",
    "description": "Flip-free stretch-based deformation of tet meshes and cages (LSD, IMR, ARAP)",
    "doc_url": "",
    "category": "Mesh",
}

import importlib.util  # noqa: E402

# The plain-Python API, re-exported as the package's own (bl_info must stay first, a literal
# Blender reads without running the module).
from .api import *  # noqa: E402,F401,F403
from .api import __all__  # noqa: E402

# The add-on half needs bpy: import it only inside Blender, so plain python3 gets just the API.
if importlib.util.find_spec("bpy") is not None:
    from . import (bake, binding, deformation_transfer, learning, live, morph, morph_bake,
                   operators, properties, ui)

    _modules = (properties, operators, binding, ui, learning, live, bake, morph, morph_bake,
                deformation_transfer)

    def register():
        for module in _modules:
            module.register()

    def unregister():
        for module in reversed(_modules):
            module.unregister()
