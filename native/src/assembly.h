// Internal: parallel assembly of an Objective's energy, gradient and Hessian into a sparse
// pattern built once per problem.
#pragma once
#include <Eigen/SparseCore>
#include <vector>

#include "tetdeform/objective.h"

namespace tetdeform {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

enum class HessianKind { None, Projected, Exact };

// Derivatives of an Objective with a blend (Objective::setBlend) in its n weights w. With the
// projected Hessian the coupling is dJ/dx^T H dJ/dw, so the whole (x, w) Hessian is PSD; the
// exact one adds P : d2J/dx dw, the only second derivative J has (it is bilinear in x and w).
struct BlendDerivatives {
  Eigen::VectorXd gradient;  // dE/dw (n)
  Eigen::MatrixXd ww;        // d2E/dw2 (n by n)
  Eigen::MatrixXd xw;        // d2E/dx dw (3 #V by n), constrained vertices' rows included
};

class Assembler {
 public:
  // Pattern over all 3 #V unknowns; `full` stores both triangles (for CG), else the lower one
  // (what CHOLMOD reads). Rows and columns of vertices with constrained[v] are identity.
  Assembler(const Objective& objective, std::vector<char> constrained, bool full);

  // Energy at X (#V by 3); fills the gradient (3 #V, zero on constrained vertices) and the
  // Hessian values when asked. If dx is given, also hdx = H dx (all rows, constrained included,
  // from the unmasked element Hessians). With blend, also the weight derivatives (ww and xw
  // with a Hessian kind only). term_weights (#terms, any sign) replace the terms' weights: the
  // derivatives are linear in them, so rates of the weights give rates of the gradient (the
  // solver's tangent). Returns +inf (and fills nothing reliable) when a barrier term is
  // infinite.
  double evaluate(const Points& X, Eigen::VectorXd* gradient, HessianKind kind,
                  const Eigen::VectorXd* dx = nullptr, Eigen::VectorXd* hdx = nullptr,
                  BlendDerivatives* blend = nullptr,
                  const std::vector<double>* term_weights = nullptr);

  const SparseMatrix& hessian() const { return H_; }
  bool full() const { return full_; }
  int numColors() const { return static_cast<int>(color_start_.size()) - 1; }

 private:
  const Objective& objective_;
  std::vector<char> constrained_;
  bool full_;
  SparseMatrix H_;
  std::vector<int>
      block_;  // per tet, 16 offsets of 3x3 blocks (a, b) in H_ values, -1 if not stored
  std::vector<int> column_nnz_;  // per vertex, nonzeros in each of its three columns
  std::vector<int> term_order_;  // terms in space-filling-curve order, cut into chunks
  std::vector<int>
      chunk_start_;  // terms of chunk k: term_order_[chunk_start_[k] .. chunk_start_[k+1])
  std::vector<int> chunk_order_;  // chunks sorted by colour
  std::vector<int>
      color_start_;  // chunks of colour c: chunk_order_[color_start_[c] .. color_start_[c+1])
  std::vector<int> identity_;  // per constrained vertex, offset of its diagonal block
};

// W = G^T B (4x3), the map with J = X_e W for X_e = [x0 x1 x2 x3]: row 0 is minus the column
// sums of B, rows 1..3 are B.
Eigen::Matrix<double, 4, 3> vertexMap(const Mat3& B);

// Element gradient (3x4, a column per vertex) and Hessian (12x12) of w * Psi(X_e B) from
// dPsi/dJ and d2Psi/dJ2: dvec(J)/dx = W^T (x) I3 with W = G^T B.
void elementDerivatives(const Mat3& B, double w, const Mat3& P, const Mat9* HJ,
                        Eigen::Matrix<double, 3, 4>& g, Mat12* He);

}  // namespace tetdeform
