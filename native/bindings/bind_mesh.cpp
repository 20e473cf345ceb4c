// TetMesh, the procedural bar, metrics and the per-tet energies.
#include "bindings.h"
#include "tetdeform/bar.h"
#include "tetdeform/energy.h"
#include "tetdeform/metrics.h"
#include "tetdeform/tet_mesh.h"

namespace tetdeform::python {

namespace {

py::dict metricsDict(const ResultMetrics& r) {
  py::dict d;
  d["volume_ratio"] = r.volume_ratio;
  d["stretch"] = r.stretch;
  d["min_det"] = r.min_det;
  d["max_det"] = r.max_det;
  d["inverted"] = r.inverted;
  d["energy"] = r.energy;
  d["max_energy"] = r.max_energy;
  d["tet_energy"] =
      Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(r.tet_energy.data(), r.tet_energy.size()));
  return d;
}

Eigen::VectorXd restVolumes(const TetMesh& mesh) {
  Eigen::VectorXd v(mesh.numTets());
  for (int t = 0; t < mesh.numTets(); ++t) v[t] = mesh.restVolume(t);
  return v;
}

}  // namespace

void bindMesh(py::module_& m) {
  py::class_<TetMesh>(m, "TetMesh",
                      "A validated tet mesh: rest positions (#V, 3) float64, tets (#T, 4) int32.")
      // The mesh keeps its own arrays, so the one conversion from numpy is moved in. Checking
      // and orienting the tets takes a while for a large mesh (0.25 s at 440k tets): other
      // threads, Blender's UI among them when Bind builds on a worker, go on meanwhile.
      .def(py::init(
               [](Points rest, Tets tets) { return TetMesh(std::move(rest), std::move(tets)); }),
           py::arg("rest"), py::arg("tets"), py::call_guard<py::gil_scoped_release>())
      // Read-only views into the mesh, kept alive by it.
      .def_property_readonly("rest", &TetMesh::rest, py::return_value_policy::reference_internal)
      .def_property_readonly("tets", &TetMesh::tets, py::return_value_policy::reference_internal)
      .def_property_readonly("num_vertices", &TetMesh::numVertices)
      .def_property_readonly("num_tets", &TetMesh::numTets)
      .def_property_readonly("flipped_count", &TetMesh::flippedCount)
      .def_property_readonly("total_rest_volume", &TetMesh::totalRestVolume)
      .def_property_readonly("rest_volumes", &restVolumes)
      .def("__repr__", [](const TetMesh& mesh) {
        return "<tetdeform._native.TetMesh " + std::to_string(mesh.numVertices()) + " vertices, " +
               std::to_string(mesh.numTets()) + " tets>";
      });

  m.def("make_bar", &makeBar, py::arg("nx"), py::arg("ny"), py::arg("nz"), py::arg("sx"),
        py::arg("sy"), py::arg("sz"), py::arg("tets_per_cell") = 6,
        "Box [0,sx]x[0,sy]x[0,sz] of nx*ny*nz cells split into 5 or 6 tets each.");
  m.def(
      "vertices_where",
      [](const TetMesh& mesh, int axis, double value, double tol) {
        const std::vector<int> v = verticesWhere(mesh, axis, value, tol);
        return Eigen::VectorXi(Eigen::Map<const Eigen::VectorXi>(v.data(), v.size()));
      },
      py::arg("mesh"), py::arg("axis"), py::arg("value"), py::arg("tol") = 1e-9,
      "Vertices whose coordinate `axis` is within tol of value.");

  m.def("metric_names", [] {
    py::list names;
    for (Metric metric : {Metric::LSD, Metric::IMR, Metric::ARAP, Metric::STRETCH}) {
      names.append(metricName(metric));
    }
    return names;
  });
  m.attr("DEFAULT_VOLUME_STIFFNESS") = kDefaultVolumeStiffness;
  m.def(
      "has_barrier", [](const std::string& metric) { return hasBarrier(metricFromName(metric)); },
      py::arg("metric"), "True for metrics that are infinite on inverted tets.");
  m.def(
      "energy_value",
      [](const std::string& metric, const Mat3& J, double volume_stiffness) {
        return energyValue(metricFromName(metric), J, volume_stiffness);
      },
      py::arg("metric"), py::arg("J"), py::arg("volume_stiffness") = 0.0,
      "Psi(J) + volume_stiffness * (log det J)^2 of one deformation gradient.");

  m.def(
      "compute_metrics",
      [](const TetMesh& mesh, const Points& X, const std::string& metric, double volume_stiffness,
         const py::object& tet_scale) {
        if (X.rows() != mesh.numVertices()) {
          throw std::invalid_argument("positions have " + std::to_string(X.rows()) +
                                      " rows, the mesh has " + std::to_string(mesh.numVertices()) +
                                      " vertices");
        }
        const Metric which = metricFromName(metric);
        const std::vector<Mat3> U = toTetMatrices(tet_scale, mesh.numTets(), "tet_scale");
        ResultMetrics r;
        {
          py::gil_scoped_release release;
          r = computeMetrics(mesh, X, which, volume_stiffness, U);
        }
        return metricsDict(r);
      },
      py::arg("mesh"), py::arg("positions"), py::arg("metric") = "lsd",
      py::arg("volume_stiffness") = 0.0, py::arg("tet_scale") = py::none(),
      "Volume ratio, stretch, min/max det J, inverted tets, energies of positions (those the "
      "solver minimises with volume_stiffness and the (#T, 3, 3) tet_scale targets).");
}

}  // namespace tetdeform::python
