// Constraints, solver options, the cancel token and solve() with the GIL released.
#include <atomic>
#include <memory>

#include <pybind11/stl.h>

#include "bindings.h"
#include "tetdeform/learning.h"
#include "tetdeform/metrics.h"
#include "tetdeform/solver.h"

namespace tetdeform::python {

namespace {

const char* linearSolverName(LinearSolver s) {
  switch (s) {
    case LinearSolver::Cholesky:
      return "cholesky";
    case LinearSolver::CG:
      return "cg";
    case LinearSolver::Auto:
      break;
  }
  return "auto";
}

LinearSolver linearSolverFromName(const std::string& name) {
  for (LinearSolver s : {LinearSolver::Auto, LinearSolver::Cholesky, LinearSolver::CG}) {
    if (name == linearSolverName(s)) return s;
  }
  throw std::invalid_argument("unknown linear solver '" + name + "' (auto, cholesky, cg)");
}

const char* modeName(SolverMode m) { return m == SolverMode::Paper ? "paper" : "newton"; }

// The objective of solve() and Session: plain or scaled deformation terms, a learning blend.
Objective deformationObjective(const TetMesh& mesh, const std::string& metric,
                               double volume_stiffness, const py::object& tet_scale,
                               const std::vector<Points>& examples,
                               const py::object& example_rest, bool include_rest) {
  const std::vector<Mat3> U = toTetMatrices(tet_scale, mesh.numTets(), "tet_scale");
  Objective objective(mesh, U.empty() ? deformationTerms(mesh) : scaledDeformationTerms(mesh, U),
                      metricFromName(metric), volume_stiffness);
  if (!examples.empty()) {
    const TetMesh source =
        example_rest.is_none() ? mesh : TetMesh(example_rest.cast<Points>(), mesh.tets());
    objective.setBlend(learningStretches(source, examples, include_rest),
                       learningStartWeights(static_cast<int>(examples.size()), include_rest));
  }
  return objective;
}

PointGroup& checkGroup(Constraints& c, int group, bool transform) {
  if (group < 0 || group >= static_cast<int>(c.groups.size()))
    throw std::invalid_argument("no constraint group " + std::to_string(group));
  if (c.groups[group].use_transform != transform)
    throw std::invalid_argument("constraint group " + std::to_string(group) + " is a " +
                                (transform ? "target" : "transform") + " group");
  return c.groups[group];
}

void bindConstraints(py::module_& m) {
  py::class_<Constraints>(m, "Constraints",
                          "Point groups that must reach their targets: anchors, handles, points.")
      .def(py::init<>())
      .def(
          "add_anchors",
          [](Constraints& c, const IndexArray& vertices, const Points& start) {
            c.addAnchors(toIndices(vertices, "anchors"), start);
          },
          py::arg("vertices"), py::arg("start"), "Vertices kept where they are in start.")
      .def(
          "add_handle",
          [](Constraints& c, const IndexArray& vertices, const Points& targets) {
            c.addHandle(toIndices(vertices, "handle"), targets);
          },
          py::arg("vertices"), py::arg("targets"), "Vertices moved to targets (#vertices, 3).")
      .def(
          "add_handle_transform",
          [](Constraints& c, const IndexArray& vertices, const Mat4& to, const Mat4& from) {
            c.addHandleTransform(toIndices(vertices, "handle"), to, from);
          },
          py::arg("vertices"), py::arg("to"), py::arg("from_") = Mat4::Identity(),
          "Vertices moved by the affine transform `to` of their rest positions.")
      .def(
          "add_points",
          [](Constraints& c, const Eigen::Ref<const Tets>& vertices,
             const Eigen::Ref<const Weights>& weights,
             const Points& targets) { c.addPoints(toMeshPoints(vertices, weights), targets); },
          py::arg("vertices"), py::arg("weights"), py::arg("targets"),
          "Points given as weighted sums of (#P, 4) vertices, moved to targets (#P, 3).")
      .def(
          "add_points_transform",
          [](Constraints& c, const Eigen::Ref<const Tets>& vertices,
             const Eigen::Ref<const Weights>& weights, const Mat4& to, const Mat4& from) {
            PointGroup group;
            group.points = toMeshPoints(vertices, weights);
            group.use_transform = true;
            group.to = to;
            group.from = from;
            c.groups.push_back(std::move(group));
          },
          py::arg("vertices"), py::arg("weights"), py::arg("to"),
          py::arg("from_") = Mat4::Identity(),
          "Weighted points moved by an affine transform of their rest positions.")
      .def(py::init<const Constraints&>(), py::arg("other"), "A copy of other.")
      .def(
          "set_transform",
          [](Constraints& c, int group, const Mat4& to) {
            checkGroup(c, group, true).to = to;
          },
          py::arg("group"), py::arg("to"), "The final transform of a transform group.")
      .def(
          "set_targets",
          [](Constraints& c, int group, const Points& targets) {
            PointGroup& g = checkGroup(c, group, false);
            if (targets.rows() != static_cast<Eigen::Index>(g.points.size()))
              throw std::invalid_argument("group " + std::to_string(group) + " has " +
                                          std::to_string(g.points.size()) + " points but " +
                                          std::to_string(targets.rows()) + " targets");
            g.targets = targets;
          },
          py::arg("group"), py::arg("targets"), "The final positions of a target group.")
      .def_property_readonly("num_points", &Constraints::numPoints)
      .def_property_readonly("num_groups", [](const Constraints& c) { return c.groups.size(); })
      .def("handle_error", &handleError, py::arg("positions"), py::arg("rest"),
           "Largest distance of a constrained point from its final target.");
}

void bindOptions(py::module_& m) {
  py::class_<SolverOptions>(m, "SolverOptions", "Settings of solve(); see solver.h.")
      .def(py::init<>())
      .def_property(
          "mode", [](const SolverOptions& o) { return modeName(o.mode); },
          [](SolverOptions& o, const std::string& name) { o.mode = solverModeFromName(name); })
      .def_property(
          "linear", [](const SolverOptions& o) { return linearSolverName(o.linear); },
          [](SolverOptions& o, const std::string& name) { o.linear = linearSolverFromName(name); })
      .def_readwrite("cg_threshold", &SolverOptions::cg_threshold)
      .def_readwrite("max_iterations", &SolverOptions::max_iterations)
      .def_readwrite("gradient_tolerance", &SolverOptions::gradient_tolerance)
      .def_readwrite("energy_tolerance", &SolverOptions::energy_tolerance)
      .def_readwrite("decrement_tolerance", &SolverOptions::decrement_tolerance)
      .def_readwrite("cg_tolerance", &SolverOptions::cg_tolerance)
      .def_readwrite("cg_max_iterations", &SolverOptions::cg_max_iterations)
      .def_readwrite("armijo", &SolverOptions::armijo)
      .def_readwrite("backtrack", &SolverOptions::backtrack)
      .def_readwrite("flip_safety", &SolverOptions::flip_safety)
      .def_readwrite("max_stalled_steps", &SolverOptions::max_stalled_steps)
      .def_readwrite("time_limit_seconds", &SolverOptions::time_limit_seconds);
}

}  // namespace

py::dict resultDict(SolveResult&& r) {
  py::dict d;
  d["positions"] = std::move(r.positions);
  d["status"] = statusName(r.status);
  d["message"] = r.message;
  d["iterations"] = r.iterations;
  d["cg_iterations"] = r.cg_iterations;
  d["reach_iterations"] = r.reach_iterations;
  d["energy"] = r.energy;
  d["handle_error"] = r.handle_error;
  d["energy_history"] = Eigen::VectorXd(
      Eigen::Map<const Eigen::VectorXd>(r.energy_history.data(), r.energy_history.size()));
  d["element_seconds"] = r.element_seconds;
  d["solve_seconds"] = r.solve_seconds;
  d["seconds"] = r.total_seconds;
  d["linear_solver"] = r.linear_solver;
  d["weights"] = std::move(r.weights);
  return d;
}

void bindSolver(py::module_& m) {
  py::class_<CancelToken>(m, "CancelToken",
                          "Set from any thread to stop a running solve at its next iteration.")
      .def(py::init<>())
      .def("cancel", [](CancelToken& t) { t.flag = true; })
      .def("reset", [](CancelToken& t) { t.flag = false; })
      .def_property_readonly("cancelled", [](const CancelToken& t) { return t.flag.load(); });

  bindConstraints(m);
  bindOptions(m);

  m.def(
      "solve",
      [](const TetMesh& mesh, const Constraints& constraints, const Points& start,
         const std::string& metric, SolverOptions options, py::object progress, CancelToken* cancel,
         double volume_stiffness, const py::object& tet_scale,
         const std::vector<Points>& examples, const py::object& example_rest, bool include_rest) {
        const Objective objective = deformationObjective(mesh, metric, volume_stiffness, tet_scale,
                                                         examples, example_rest, include_rest);
        ProgressBridge bridge(progress);
        if (!progress.is_none()) {
          options.progress = [&bridge](int it, double e) { return bridge(it, e); };
        }
        options.cancel = cancel ? &cancel->flag : nullptr;
        SolveResult result;
        {
          py::gil_scoped_release release;
          result = solve(objective, constraints, start, options);
        }
        bridge.rethrow();
        return resultDict(std::move(result));
      },
      py::arg("mesh"), py::arg("constraints"), py::arg("start"), py::arg("metric") = "lsd",
      py::arg("options") = SolverOptions(), py::arg("progress") = py::none(),
      py::arg("cancel") = nullptr, py::arg("volume_stiffness") = 0.0,
      py::arg("tet_scale") = py::none(), py::arg("examples") = std::vector<Points>(),
      py::arg("example_rest") = py::none(), py::arg("include_rest") = true,
      "Minimises the distortion energy of mesh from start subject to constraints, with the GIL "
      "released. progress(iteration, energy) may return False to stop; cancel is a "
      "CancelToken; volume_stiffness adds kappa (log det J)^2 per tet; tet_scale, a (#T, 3, 3) "
      "array of per-tet target maps U, minimises Psi(J U^-1) (Fig. 5); examples, poses (#V, 3) "
      "of a source with the mesh's tets and rest example_rest (default the mesh's own), make it "
      "deformation learning (Eq. 9), the rest pose an example too when include_rest. Returns a "
      "dict with positions, the blend weights (learning) and the solver's figures.");

  py::class_<Session>(m, "Session",
                      "A solve kept alive across target changes (live editing): see solver.h.")
      .def(py::init([](const TetMesh& mesh, const Constraints& constraints, const Points& start,
                       const std::string& metric, SolverOptions options, double volume_stiffness,
                       const py::object& tet_scale, const std::vector<Points>& examples,
                       const py::object& example_rest, bool include_rest) {
             options.progress = nullptr;  // runs are short: no callbacks, no cancel token
             options.cancel = nullptr;
             const Objective objective = deformationObjective(
                 mesh, metric, volume_stiffness, tet_scale, examples, example_rest, include_rest);
             py::gil_scoped_release release;
             return std::make_unique<Session>(objective, constraints, start, options);
           }),
           py::arg("mesh"), py::arg("constraints"), py::arg("start"), py::arg("metric") = "lsd",
           py::arg("options") = SolverOptions(), py::arg("volume_stiffness") = 0.0,
           py::arg("tet_scale") = py::none(), py::arg("examples") = std::vector<Points>(),
           py::arg("example_rest") = py::none(), py::arg("include_rest") = true,
           "Binds the problem solve() takes (same arguments); raises ValueError on bad input.")
      .def("set_constraints", &Session::setConstraints, py::arg("constraints"),
           "New targets for the same groups and points; the continuation restarts from the "
           "current positions.")
      .def(
          "run",
          [](Session& s, double seconds) {
            SolveResult r;
            {
              py::gil_scoped_release release;
              r = s.run(seconds);
            }
            return resultDict(std::move(r));
          },
          py::arg("seconds") = 0.0,
          "Iterates for about `seconds` (at least one iteration) or until done; returns the "
          "run's figures with the current flip-free positions, as solve() does.")
      .def_property_readonly(
          "positions", [](const Session& s) { return Points(s.positions()); },
          "(#V, 3) current iterate")
      .def_property_readonly("done", &Session::done,
                             "True when run() has nothing left to do at these targets.");
}

}  // namespace tetdeform::python
