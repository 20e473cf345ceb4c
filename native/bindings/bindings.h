// Shared pieces of the Python bindings: one bind function per topic, and the array conversions
// that more than one topic needs.
#pragma once
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <atomic>
#include <memory>
#include <vector>

#include "tetdeform/constraints.h"
#include "tetdeform/solver.h"
#include "tetdeform/types.h"

namespace tetdeform::python {

namespace py = pybind11;

// #P by 4 barycentric weights, the layout of MeshPoint::weight and Embedding::bary.
using Weights = Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>;
// Any 1-D integer array; converted (with a copy) only when it is not already C-contiguous int32.
using IndexArray = py::array_t<int, py::array::c_style | py::array::forcecast>;
// Any float array, as C-contiguous float64 (per-tet 3x3 matrices: shape (#T, 3, 3)).
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

void bindMesh(py::module_& m);
void bindSolver(py::module_& m);
void bindMeshing(py::module_& m);
void bindApplications(py::module_& m);
void bindTransfer(py::module_& m);
void bindMeshik(py::module_& m);

// A flag another Python thread sets to stop a running solve (the solver polls it each iteration).
struct CancelToken {
  std::atomic<bool> flag{false};
};

// Runs the Python progress callback from the solving thread. A Python exception in the callback
// stops the solve and is raised again once the solver has returned.
class ProgressBridge {
 public:
  explicit ProgressBridge(py::object callback) : callback_(std::move(callback)) {}

  template <class... Args>
  bool operator()(Args... args) {
    py::gil_scoped_acquire gil;
    try {
      py::object keep_going = callback_(args...);
      return keep_going.is_none() || keep_going.cast<bool>();
    } catch (py::error_already_set& e) {
      error_ = std::make_unique<py::error_already_set>(std::move(e));
      return false;
    }
  }

  void rethrow() {
    if (error_) throw std::move(*error_);
  }

 private:
  py::object callback_;
  std::unique_ptr<py::error_already_set> error_;
};

// The solver's figures of a result as a dict, positions moved in.
py::dict resultDict(SolveResult&& r);

// The entries of a 1-D index array. Throws std::invalid_argument on another shape.
std::vector<int> toIndices(const IndexArray& a, const char* what);

// Mesh points from #P by 4 vertex indices (-1 for unused slots) and #P by 4 weights.
std::vector<MeshPoint> toMeshPoints(const Eigen::Ref<const Tets>& vertices,
                                    const Eigen::Ref<const Weights>& weights);

// Per-tet matrices U_t[i][j] = a[t, i, j] from a (#T, 3, 3) array; empty for None. Throws
// std::invalid_argument on another shape.
std::vector<Mat3> toTetMatrices(const py::object& a, int num_tets, const char* what);

// The same points back as the two #P by 4 arrays.
py::tuple fromMeshPoints(const std::vector<MeshPoint>& points);

}  // namespace tetdeform::python
