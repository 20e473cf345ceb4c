"""The API's public names: tetdeform.api is a package of one module a topic, and `import
tetdeform as td` gives exactly the names it gave when the API was one file."""
import inspect

import tetdeform as td
from tetdeform import api

PUBLIC = ["TetMesh", "Embedding", "Deformation", "DeformResult", "CancelToken", "METRICS",
          "DEFAULT_VOLUME_STIFFNESS", "tetrahedralize", "cage", "embed", "deform", "metrics",
          "check_surface", "bar", "boundary_faces", "vertex_distortion", "region_scale",
          "CompatibleState", "MorphResult", "compatible_state", "fit_cage", "interpolate",
          "morph_sequence", "deformation_gradients", "transfer", "rigid_fit", "meshik",
          "Session",
          "DEFAULT_SMOOTHNESS"]  # issue 27: the smooth embedding's default


def test_the_public_names_are_those_of_before():
    assert sorted(api.__all__) == sorted(PUBLIC) and sorted(td.__all__) == sorted(PUBLIC)
    for name in PUBLIC:
        assert getattr(td, name) is getattr(api, name), name


def test_each_function_and_class_is_documented_where_it_lives():
    for name in PUBLIC:
        value = getattr(api, name)
        native = inspect.isclass(value) and value.__module__ == "tetdeform._native"
        if inspect.isfunction(value) or (inspect.isclass(value) and not native):
            assert value.__module__.startswith("tetdeform.api."), (name, value.__module__)
            assert inspect.getdoc(value), f"{name} has no docstring"
