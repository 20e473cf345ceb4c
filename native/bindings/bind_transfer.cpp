// Deformation transfer (Eq. 7) and the rigid-motion helpers it shares with interpolation.
#include <pybind11/stl.h>

#include <stdexcept>

#include "bindings.h"
#include "tetdeform/interpolation.h"
#include "tetdeform/transfer.h"

namespace tetdeform::python {

namespace {

// (#T, 3, 3) C-contiguous doubles, row-major matrices.
using Matrices = py::array_t<double, py::array::c_style | py::array::forcecast>;

py::array_t<double> toArray(const std::vector<Mat3>& G) {
  py::array_t<double> a({static_cast<py::ssize_t>(G.size()), py::ssize_t(3), py::ssize_t(3)});
  auto m = a.mutable_unchecked<3>();
  for (size_t t = 0; t < G.size(); ++t)
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) m(t, i, j) = G[t](i, j);
  return a;
}

std::vector<Mat3> fromArray(const Matrices& a) {
  if (a.ndim() != 3 || a.shape(1) != 3 || a.shape(2) != 3)
    throw std::invalid_argument("gradients must have shape (#T, 3, 3)");
  auto m = a.unchecked<3>();
  std::vector<Mat3> G(a.shape(0));
  for (size_t t = 0; t < G.size(); ++t)
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) G[t](i, j) = m(t, i, j);
  return G;
}

}  // namespace

void bindTransfer(py::module_& m) {
  m.def(
      "deformation_gradients",
      [](const TetMesh& mesh, const Points& deformed) {
        return toArray(deformationGradients(mesh, deformed));
      },
      py::arg("mesh"), py::arg("deformed"),
      "(#T, 3, 3) per-tet A(deformed) A(rest)^-1; ValueError on an inverted tet.");
  m.def("rigid_fit", &rigidFit, py::arg("X"), py::arg("reference"), py::arg("weights"),
        "The 4x4 rigid motion that best fits X (#V, 3) onto reference, weighted.");
  m.def(
      "transfer",
      [](const TetMesh& target, const Matrices& gradients, const std::vector<int>& anchors,
         const Points& reference, const std::string& metric, double max_step_degrees,
         SolverOptions options, CancelToken* cancel) {
        TransferOptions o;
        o.metric = metricFromName(metric);
        o.solver = options;
        o.solver.cancel = cancel ? &cancel->flag : nullptr;
        o.max_step_degrees = max_step_degrees;
        const std::vector<Mat3> G = fromArray(gradients);
        SolveResult r;
        {
          py::gil_scoped_release release;
          r = transfer(target, G, anchors, reference, o);
        }
        return resultDict(std::move(r));
      },
      py::arg("target"), py::arg("gradients"), py::arg("anchors"), py::arg("reference"),
      py::arg("metric") = "lsd", py::arg("max_step_degrees") = 90.0,
      py::arg("options") = SolverOptions(), py::arg("cancel") = nullptr,
      "The deformed target whose tets take the gradients (#T, 3, 3) (Eq. 7); anchors stay, "
      "without them the result is moved rigidly onto reference (#V, 3): where the source's "
      "deformation carries the target's rest, each misfit relative to how far it is carried.");
}

}  // namespace tetdeform::python
