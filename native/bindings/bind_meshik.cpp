// MeshIK (Sumner et al. 2005), the baseline of deformation learning (Sec. 5.4).
#include <pybind11/stl.h>

#include "bindings.h"
#include "tetdeform/meshik.h"

namespace tetdeform::python {

void bindMeshik(py::module_& m) {
  m.def(
      "meshik",
      [](const TetMesh& mesh, const std::vector<Points>& examples, const std::vector<int>& fixed,
         const Points& fixed_positions, bool include_rest, bool linear, int max_iterations,
         double tolerance, const std::vector<double>& start_weights) {
        MeshIKOptions o;
        o.include_rest = include_rest;
        o.linear = linear;
        o.max_iterations = max_iterations;
        o.tolerance = tolerance;
        o.start_weights = start_weights;
        MeshIKResult r;
        {
          py::gil_scoped_release release;
          r = meshik(mesh, examples, fixed, fixed_positions, o);
        }
        py::dict d;
        d["positions"] = std::move(r.positions);
        d["weights"] = r.weights;
        d["iterations"] = r.iterations;
        d["energy"] = r.energy;
        d["energy_history"] = r.energy_history;
        d["inverted"] = r.inverted;
        d["status"] = statusName(r.status);
        d["message"] = r.message;
        d["seconds"] = r.seconds;
        d["setup_seconds"] = r.setup_seconds;
        return d;
      },
      py::arg("mesh"), py::arg("examples"), py::arg("fixed"), py::arg("fixed_positions"),
      py::arg("include_rest") = true, py::arg("linear") = false, py::arg("max_iterations") = 100,
      py::arg("tolerance") = MeshIKOptions().tolerance,
      py::arg("start_weights") = std::vector<double>(),
      "MeshIK in the examples' (#V by 3 each) feature space, fixed vertices at fixed_positions "
      "(#fixed by 3), Gauss-Newton from start_weights (empty: the default): a dict with positions, weights (the rest pose first when included), "
      "iterations, energy, inverted and the status.");
}

}  // namespace tetdeform::python
