// The tetdeform._native extension module. Arrays cross as numpy arrays: inputs are read in place
// when they are C-contiguous of the right dtype (float64 positions, int32 indices), results are
// moved into numpy without a copy. std::invalid_argument arrives in Python as ValueError and
// other std::exception as RuntimeError (pybind11's standard translation), message intact.
#include <string>

#include "bindings.h"

namespace tetdeform::python {

std::vector<int> toIndices(const IndexArray& a, const char* what) {
  if (a.ndim() != 1) {
    throw std::invalid_argument(std::string(what) + " must be a 1-D array of vertex indices, got " +
                                std::to_string(a.ndim()) + " dimensions");
  }
  return std::vector<int>(a.data(), a.data() + a.size());
}

std::vector<Mat3> toTetMatrices(const py::object& a, int num_tets, const char* what) {
  if (a.is_none()) return {};
  const DoubleArray m = DoubleArray::ensure(a);
  if (!m || m.ndim() != 3 || m.shape(0) != num_tets || m.shape(1) != 3 || m.shape(2) != 3) {
    throw std::invalid_argument(std::string(what) + " must be a float array of shape (" +
                                std::to_string(num_tets) + ", 3, 3)");
  }
  std::vector<Mat3> U(num_tets);
  const double* d = m.data();
  for (int t = 0; t < num_tets; ++t)
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) U[t](i, j) = d[9 * t + 3 * i + j];
  return U;
}

std::vector<MeshPoint> toMeshPoints(const Eigen::Ref<const Tets>& vertices,
                                    const Eigen::Ref<const Weights>& weights) {
  if (vertices.rows() != weights.rows()) {
    throw std::invalid_argument(
        "point vertices and weights differ in length: " + std::to_string(vertices.rows()) +
        " and " + std::to_string(weights.rows()));
  }
  std::vector<MeshPoint> points(vertices.rows());
  for (Eigen::Index p = 0; p < vertices.rows(); ++p) {
    for (int j = 0; j < 4; ++j) {
      points[p].vertex[j] = vertices(p, j);
      points[p].weight[j] = weights(p, j);
    }
  }
  return points;
}

py::tuple fromMeshPoints(const std::vector<MeshPoint>& points) {
  const Eigen::Index n = static_cast<Eigen::Index>(points.size());
  Tets vertices(n, 4);
  Weights weights(n, 4);
  for (Eigen::Index p = 0; p < n; ++p) {
    for (int j = 0; j < 4; ++j) {
      vertices(p, j) = points[p].vertex[j];
      weights(p, j) = points[p].weight[j];
    }
  }
  return py::make_tuple(std::move(vertices), std::move(weights));
}

}  // namespace tetdeform::python

PYBIND11_MODULE(_native, m) {
  m.doc() = "Native core of tetdeform: stretch-based tetrahedral mesh manipulation (Song & Liu).";
  tetdeform::python::bindMesh(m);
  tetdeform::python::bindSolver(m);
  tetdeform::python::bindMeshing(m);
  tetdeform::python::bindApplications(m);
  tetdeform::python::bindTransfer(m);
  tetdeform::python::bindMeshik(m);
}
