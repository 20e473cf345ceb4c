#include "tetdeform/learning.h"

#include <stdexcept>
#include <string>

#include "matrix3.h"
#include "tetdeform/transfer.h"

namespace tetdeform {

std::vector<Mat3> learningStretches(const TetMesh& source, const std::vector<Points>& examples,
                                    bool include_rest) {
  if (examples.empty()) throw std::invalid_argument("learning: no examples");
  const int n = static_cast<int>(examples.size()) + (include_rest ? 1 : 0);
  const int nt = source.numTets();
  std::vector<Mat3> S(static_cast<size_t>(nt) * n, Mat3::Identity());
  for (size_t i = 0; i < examples.size(); ++i) {
    std::vector<Mat3> G;
    try {
      G = deformationGradients(source, examples[i]);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("learning: example " + std::to_string(i) + ": " + e.what());
    }
    const int slot = static_cast<int>(i) + (include_rest ? 1 : 0);
    // G = R U (right polar) gives G^-1 = U^-1 R^T: the stretch of Eq. 8 is U^-1.
    for (int t = 0; t < nt; ++t) {
      Mat3 R, U;
      polar(G[t], R, U);
      const Mat3 Si = U.inverse();
      S[static_cast<size_t>(t) * n + slot] = 0.5 * (Si + Si.transpose());
    }
  }
  return S;
}

Eigen::VectorXd learningStartWeights(int num_examples, bool include_rest) {
  if (include_rest) {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(num_examples + 1);
    w(0) = 1.0;
    return w;
  }
  return Eigen::VectorXd::Constant(num_examples, 1.0 / num_examples);
}

Objective learningObjective(const TetMesh& target, const TetMesh& source,
                            const std::vector<Points>& examples, bool include_rest, Metric m,
                            double volume_stiffness) {
  if (source.numTets() != target.numTets())
    throw std::invalid_argument("learning: the source has " + std::to_string(source.numTets()) +
                                " tets, the target " + std::to_string(target.numTets()) +
                                ": they must be compatible (the same tets)");
  if (source.tets() != target.tets())
    throw std::invalid_argument("learning: the source and the target have different tets");
  Objective objective(target, deformationTerms(target), m, volume_stiffness);
  objective.setBlend(learningStretches(source, examples, include_rest),
                     learningStartWeights(static_cast<int>(examples.size()), include_rest));
  return objective;
}

}  // namespace tetdeform
