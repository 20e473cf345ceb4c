// Surface checks, voxel and box cages and the embedding of points in a cage.
#include "bindings.h"
#include "tetdeform/cage.h"
#include "tetdeform/embedding.h"
#include "tetdeform/surface_check.h"

namespace tetdeform::python {

namespace {

py::tuple resultTuple(TetrahedralizeResult&& r) {
  return py::make_tuple(std::move(r.vertices), std::move(r.tets), r.num_surface_vertices);
}

// The cage builders' shared signature: surface in, (vertices, tets, #surface) out.
template <typename Build>
py::tuple buildReleased(Build build) {
  TetrahedralizeResult r;
  {
    py::gil_scoped_release release;
    r = build();
  }
  return resultTuple(std::move(r));
}

void bindSurfaceCheck(py::module_& m) {
  py::class_<SurfaceReport>(m, "SurfaceReport", "Problems found on a triangle surface.")
      .def_readonly("vertices", &SurfaceReport::vertices)
      .def_readonly("faces", &SurfaceReport::faces)
      .def_readonly("boundary_edges", &SurfaceReport::boundary_edges)
      .def_readonly("nonmanifold_edges", &SurfaceReport::nonmanifold_edges)
      .def_readonly("nonmanifold_vertices", &SurfaceReport::nonmanifold_vertices)
      .def_readonly("degenerate_faces", &SurfaceReport::degenerate_faces)
      .def_readonly("duplicate_faces", &SurfaceReport::duplicate_faces)
      .def_readonly("duplicate_vertices", &SurfaceReport::duplicate_vertices)
      .def_readonly("self_intersections", &SurfaceReport::self_intersections)
      .def_readonly("bad_indices", &SurfaceReport::bad_indices)
      .def_readonly("nonfinite_vertices", &SurfaceReport::nonfinite_vertices)
      .def_property_readonly(
          "intersecting_faces",
          [](const SurfaceReport& r) {
            const auto n = static_cast<py::ssize_t>(r.intersecting_faces.size());
            py::array_t<int> pairs({n, py::ssize_t{2}});
            auto out = pairs.mutable_unchecked<2>();
            for (py::ssize_t i = 0; i < n; ++i)
              for (py::ssize_t k = 0; k < 2; ++k) out(i, k) = r.intersecting_faces[i][k];
            return pairs;
          },
          "(#pairs, 2) the self-intersecting pairs of face indices, the lower first, in order")
      .def_property_readonly("closed_manifold", &SurfaceReport::closedManifold)
      .def_property_readonly("ok", &SurfaceReport::ok)
      .def_property_readonly("message", &SurfaceReport::message)
      .def("__repr__",
           [](const SurfaceReport& r) { return "<SurfaceReport: " + r.message() + ">"; });

  m.def("check_surface", &checkSurface, py::arg("V"), py::arg("F"), py::arg("weld_tolerance") = 0.0,
        py::arg("check_self_intersections") = true, py::call_guard<py::gil_scoped_release>(),
        "Report on a triangle surface: open, non-manifold, degenerate, duplicate, intersecting.");
  m.def(
      "weld_vertices",
      [](const Points& V, const Triangles& F, double tolerance) {
        Welded w = weldVertices(V, F, tolerance);
        return py::make_tuple(
            std::move(w.V), std::move(w.F),
            Eigen::VectorXi(Eigen::Map<const Eigen::VectorXi>(w.map.data(), w.map.size())));
      },
      py::arg("V"), py::arg("F"), py::arg("tolerance"),
      "Merges vertices within tolerance: (V, F, map from input to welded vertex).");
}

void bindCages(py::module_& m) {
  // TetGen itself runs in the tetdeform_mesher process (native/tools/, addon/tetdeform/mesher.py),
  // never in this one: a crash or hang inside it must not take the caller down.
  m.def(
      "voxel_cage",
      [](const Points& V, const Triangles& F, int resolution, int margin) {
        VoxelCageOptions o;
        o.resolution = resolution;
        o.margin = margin;
        return buildReleased([&] { return voxelCage(V, F, o); });
      },
      py::arg("V"), py::arg("F"), py::arg("resolution") = 16, py::arg("margin") = 1,
      "Tets of the voxels a surface touches and encloses, dilated by margin voxels.");
  m.def(
      "box_cage",
      [](const Points& V, int resolution, double padding) {
        return buildReleased([&] { return boxCage(V, resolution, padding); });
      },
      py::arg("V"), py::arg("resolution") = 4, py::arg("padding") = 0.05,
      "A tet grid over the padded bounding box of V.");
}

void bindEmbedding(py::module_& m) {
  py::class_<Embedding>(m, "Embedding",
                        "Points as barycentric combinations of the vertices of cage tets.")
      // Rebuilt from its arrays, e.g. after they were stored in a .blend file.
      .def(py::init(
               [](const IndexArray& tet, const Weights& bary, const Tets& vertices, int outside) {
                 Embedding e;
                 e.tet = toIndices(tet, "tet");
                 if (bary.rows() != vertices.rows() ||
                     bary.rows() != static_cast<Eigen::Index>(e.tet.size())) {
                   throw std::invalid_argument("embedding arrays differ in length");
                 }
                 e.bary = bary;
                 e.vertices = vertices;
                 e.outside = outside;
                 return e;
               }),
           py::arg("tet"), py::arg("bary"), py::arg("vertices"), py::arg("outside") = 0)
      .def_property_readonly(
          "tet",
          [](const Embedding& e) {
            return Eigen::VectorXi(Eigen::Map<const Eigen::VectorXi>(e.tet.data(), e.tet.size()));
          })
      .def_property_readonly(
          "bary", [](const Embedding& e) -> const Weights& { return e.bary; },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "vertices", [](const Embedding& e) -> const Tets& { return e.vertices; },
          py::return_value_policy::reference_internal)
      .def_readonly("outside", &Embedding::outside)
      .def_property_readonly("num_points", [](const Embedding& e) { return e.tet.size(); });

  m.def("embed", &embed, py::arg("cage_vertices"), py::arg("cage_tets"), py::arg("points"),
        py::call_guard<py::gil_scoped_release>(), "Locates points in the cage tets.");
  m.def(
      "apply_embedding",
      [](const Embedding& e, const Points& cageX) {
        py::gil_scoped_release release;
        return applyEmbedding(e, cageX);
      },
      py::arg("embedding"), py::arg("cage_positions"),
      "Positions of the embedded points in deformed cage positions.");
  // A writable C-contiguous float64 (#P, 3) array is filled in place (pybind11 refuses any
  // other, rather than writing into a temporary copy).
  m.def(
      "apply_embedding_into",
      [](const Embedding& e, const Points& cageX, Eigen::Ref<Points> out) {
        py::gil_scoped_release release;
        applyEmbedding(e, cageX, out);
      },
      py::arg("embedding"), py::arg("cage_positions"), py::arg("out").noconvert(),
      "The same written into out, a caller's (#P, 3) buffer.");
  m.def(
      "apply_smooth_embedding_into",
      [](const Embedding& e, const TetMesh& cage, const Eigen::VectorXd& smoothness,
         const Points& cageX, Eigen::Ref<Points> out) {
        py::gil_scoped_release release;
        applySmoothEmbedding(e, cage, smoothness, cageX, out);
      },
      py::arg("embedding"), py::arg("cage"), py::arg("smoothness"), py::arg("cage_positions"),
      py::arg("out").noconvert(),
      "The smooth (Phong) embedding's positions in deformed cage positions, written into out.");
  m.def(
      "embedded_points",
      [](const Embedding& e, const IndexArray& indices) {
        return fromMeshPoints(embeddedPoints(e, toIndices(indices, "indices")));
      },
      py::arg("embedding"), py::arg("indices"),
      "The embedded points with the given indices as (vertices (k, 4), weights (k, 4)).");
}

}  // namespace

void bindMeshing(py::module_& m) {
  bindSurfaceCheck(m);
  bindCages(m);
  bindEmbedding(m);
}

}  // namespace tetdeform::python
