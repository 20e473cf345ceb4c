// The applications built on the objective: interpolation (Eq. 6) and the chain morph, and the
// compatible target states (mesh bind, cage fit). The GIL is released while they run.
#include <pybind11/stl.h>

#include "bindings.h"
#include "tetdeform/compatible.h"
#include "tetdeform/interpolation.h"

namespace tetdeform::python {

namespace {

InterpolationOptions interpolationOptions(const std::string& metric, double volume_stiffness,
                                          const SolverOptions& solver, bool predictor,
                                          CancelToken* cancel) {
  InterpolationOptions o;
  o.metric = metricFromName(metric);
  o.volume_stiffness = volume_stiffness;
  o.solver = solver;
  o.solver.cancel = cancel ? &cancel->flag : nullptr;
  o.predictor = predictor;
  return o;
}

CompatibleOptions compatibleOptions(const std::string& metric, const SolverOptions& solver,
                                    int max_outer, int max_inner, double data_weight) {
  CompatibleOptions o;
  o.metric = metricFromName(metric);
  o.solver = solver;
  o.untangle.max_outer = max_outer;
  o.untangle.max_inner = max_inner;
  o.data_weight = data_weight;
  return o;
}

py::dict compatibleDict(CompatibleResult&& r) {
  py::dict d;
  d["positions"] = std::move(r.positions);
  d["ok"] = r.ok;
  d["message"] = r.message;
  d["status"] = statusName(r.status);
  d["iterations"] = r.iterations;
  d["seconds"] = r.seconds;
  d["min_det"] = r.min_det;
  d["inverted"] = r.inverted;
  d["residual"] = std::move(r.residual);
  d["max_residual"] = r.max_residual;
  return d;
}

}  // namespace

void bindApplications(py::module_& m) {
  m.def(
      "interpolate",
      [](const TetMesh& mesh, const std::vector<Points>& states,
         const std::vector<double>& weights, const Points& start, const std::vector<int>& anchors,
         const std::string& metric, double volume_stiffness, SolverOptions options,
         CancelToken* cancel) {
        const InterpolationOptions o =
            interpolationOptions(metric, volume_stiffness, options, true, cancel);
        SolveResult r;
        {
          py::gil_scoped_release release;
          r = interpolate(mesh, states, weights, start, anchors, o);
        }
        return resultDict(std::move(r));
      },
      py::arg("mesh"), py::arg("states"), py::arg("weights"), py::arg("start"),
      py::arg("anchors"), py::arg("metric") = "lsd", py::arg("volume_stiffness") = 0.0,
      py::arg("options") = SolverOptions(), py::arg("cancel") = nullptr,
      "One K-way blend of the states (each #V by 3) with weights, from start; anchors held at "
      "the blend of their positions (none: rigid motion aligned to the blend).");

  m.def(
      "morph_sequence",
      [](const TetMesh& mesh, const std::vector<Points>& states,
         const std::vector<double>& samples, const std::vector<int>& anchors,
         const std::string& metric, double volume_stiffness, SolverOptions options,
         bool predictor, double crossfade_tolerance, int max_samples, py::object progress,
         CancelToken* cancel) {
        InterpolationOptions o =
            interpolationOptions(metric, volume_stiffness, options, predictor, cancel);
        o.crossfade_tolerance = crossfade_tolerance;
        o.max_samples = max_samples;
        ProgressBridge bridge(progress);
        std::function<bool(int, int)> report;
        if (!progress.is_none()) report = [&bridge](int i, int n) { return bridge(i, n); };
        MorphResult r;
        {
          py::gil_scoped_release release;
          r = morphSequence(mesh, states, samples, anchors, o, report);
        }
        bridge.rethrow();
        py::list per_sample;
        for (size_t i = 0; i < r.samples.size(); ++i) {
          py::dict sample = resultDict(std::move(r.samples[i]));
          sample["positions"] = std::move(r.positions[i]);
          per_sample.append(sample);
        }
        py::dict crossfade;
        crossfade["tet"] = r.crossfade.tet;
        crossfade["volume"] = r.crossfade.volume;
        crossfade["inverted"] = r.crossfade.inverted;
        crossfade["checks"] = r.checks;
        crossfade["met"] = r.crossfade_met;
        py::dict d;
        d["samples"] = per_sample;
        d["values"] = r.values;
        d["crossfade"] = crossfade;
        d["status"] = statusName(r.status);
        d["message"] = r.message;
        d["total_seconds"] = r.total_seconds;
        return d;
      },
      py::arg("mesh"), py::arg("states"), py::arg("samples"), py::arg("anchors"),
      py::arg("metric") = "lsd", py::arg("volume_stiffness") = 0.0,
      py::arg("options") = SolverOptions(), py::arg("predictor") = true,
      py::arg("crossfade_tolerance") = 0.0, py::arg("max_samples") = 1025,
      py::arg("progress") = py::none(), py::arg("cancel") = nullptr,
      "The chain morph through the states at sorted samples in [0, K-1], gaps refined to the "
      "crossfade tolerance (0: none); progress(i, n) after each solve may return False to stop. "
      "Returns per-sample result dicts, the sample values and the crossfade figures.");

  m.def(
      "compatible_state",
      [](const TetMesh& mesh, const std::vector<int>& vertices, const Points& targets,
         const std::string& metric, SolverOptions options, int max_outer, int max_inner) {
        const CompatibleOptions o = compatibleOptions(metric, options, max_outer, max_inner, 0.0);
        CompatibleResult r;
        {
          py::gil_scoped_release release;
          r = compatibleState(mesh, vertices, targets, o);
        }
        const std::string stop = untangleStopName(r.untangle_stop);
        const std::string target = targetProblemName(r.target_problem);
        std::vector<int> held = std::move(r.held_inverted);
        py::dict d = compatibleDict(std::move(r));
        d["untangle_stop"] = stop;
        d["held_inverted"] = std::move(held);
        d["target_problem"] = target;
        return d;
      },
      py::arg("mesh"), py::arg("vertices"), py::arg("targets"), py::arg("metric") = "lsd",
      py::arg("options") = SolverOptions(), py::arg("max_outer") = UntangleOptions().max_outer,
      py::arg("max_inner") = UntangleOptions().max_inner,
      "Mesh positions with vertices at targets (#n, 3) and the rest untangled, then minimised; "
      "held_inverted: tets with all four vertices given and inverted at the targets; "
      "target_problem: what the target surface shows when none is found.");

  m.def(
      "fit_cage",
      [](const TetMesh& cage, const Eigen::Ref<const Tets>& vertices,
         const Eigen::Ref<const Weights>& weights, const Points& targets,
         const std::string& metric, double data_weight, int max_outer, int max_inner) {
        const std::vector<MeshPoint> points = toMeshPoints(vertices, weights);
        const CompatibleOptions o =
            compatibleOptions(metric, SolverOptions(), max_outer, max_inner, data_weight);
        CompatibleResult r;
        {
          py::gil_scoped_release release;
          r = fitCage(cage, points, targets, o);
        }
        return compatibleDict(std::move(r));
      },
      py::arg("cage"), py::arg("vertices"), py::arg("weights"), py::arg("targets"),
      py::arg("metric") = "lsd", py::arg("data_weight") = 1e4, py::arg("max_outer") = 60,
      py::arg("max_inner") = 400,
      "Cage positions fitted flip-free so the points (#P, 4 vertices and weights) approach "
      "targets (#P, 3); returns the residual.");
}

}  // namespace tetdeform::python
