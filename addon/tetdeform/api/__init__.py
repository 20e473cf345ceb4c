"""Plain-Python API of tetdeform: numpy in, numpy out, no bpy.

    import numpy as np, tetdeform as td
    mesh = td.tetrahedralize(V, F)                       # or td.cage(V, F) for open meshes
    result = td.deform(mesh, anchors=bottom, handles=top, targets=top_positions)
    result.positions, result.stats["volume_ratio"]
    # volume kept under axial load too, and a region grown 1.5x (the paper's Fig. 5):
    U = td.region_scale(mesh, weights, 1.5)              # weights (#V,) in [0, 1]
    result = td.deform(mesh, bottom, top, top_positions, tet_scale=U,
                       volume_stiffness=td.DEFAULT_VOLUME_STIFFNESS)

Every function checks its input here, in Python, and raises ValueError naming the problem before
anything reaches the native solver (shapes, dtypes, index ranges, finite values, anchors that
are also handles). Index arrays are int32 and positions float64 C-contiguous arrays on the native
side, so converted arrays are handed over without a further copy.

One module a topic, as the native headers are: mesh (TetMesh), embedding, meshing
(tetrahedralize, cage, check_surface), deform (Deformation, deform, metrics), session, morph
(compatible states, blends, sequences), transfer, learning (the examples' checks), meshik; the
checks they share are in validate, and loader loads the compiled module.
"""
from .deform import (DEFAULT_VOLUME_STIFFNESS, CancelToken, DeformResult, Deformation, deform,
                     metrics, region_scale, vertex_distortion)
from .embedding import DEFAULT_SMOOTHNESS, Embedding, embed
from .mesh import TetMesh, bar, boundary_faces
from .meshik import meshik
from .meshing import cage, check_surface, tetrahedralize
from .morph import (CompatibleState, MorphResult, compatible_state, fit_cage, interpolate,
                    morph_sequence)
from .session import Session
from .transfer import deformation_gradients, rigid_fit, transfer
from .validate import METRICS

__all__ = ["TetMesh", "Embedding", "Deformation", "DeformResult", "CancelToken", "METRICS",
           "DEFAULT_VOLUME_STIFFNESS", "DEFAULT_SMOOTHNESS", "tetrahedralize", "cage", "embed",
           "deform", "metrics",
           "check_surface", "bar", "boundary_faces", "vertex_distortion", "region_scale",
           "CompatibleState", "MorphResult", "compatible_state", "fit_cage", "interpolate",
           "morph_sequence", "deformation_gradients", "transfer", "rigid_fit", "meshik",
           "Session"]
