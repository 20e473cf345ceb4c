// MeshIK on tetrahedral meshes (Sumner, Zwicker, Gotsman, Popovic 2005, "Mesh-Based Inverse
// Kinematics"): the baseline the paper's deformation learning (Sec. 5.4, Figs. 8-10, Table 2)
// is compared against.
//
// The example poses give per tet e and example i the deformation gradient
// G_ie = A(x_ie) A(x_e)^-1 and its polar factors G = R S. The feature space is nonlinear,
// T_e(w) = exp(sum_i w_i log R_ie) * sum_i w_i S_ie (Sumner et al., Sec. 4.2), or linear,
// T_e(w) = sum_i w_i G_ie. An edit minimises
//   E(y, w) = sum_e |e| * || A(y_e) A(x_e)^-1 - T_e(w) ||_F^2 / sum_e |e|
// jointly over the free vertex positions y and the weights w, the fixed vertices held at their
// targets, by Gauss-Newton (Sec. 4.3). Nothing keeps tets from inverting: the result's inverted
// tets are counted, not prevented.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "tetdeform/solver.h"
#include "tetdeform/tet_mesh.h"

namespace tetdeform {

class Factorization;

struct MeshIKOptions {
  // The rest pose is an example too (G = I), the first weight.
  bool include_rest = true;
  // The linear feature space: one least-squares solve instead of Gauss-Newton.
  bool linear = false;
  int max_iterations = 100;
  // Stop when an iteration lowers the energy by less than tolerance * E.
  double tolerance = 1e-12;
  // Where Gauss-Newton starts (numWeights() values), e.g. the previous edit's weights; empty:
  // the rest pose's weight 1 (T = I) when it is included, else 1 / n each. E is not convex in
  // w: from T = I a part turned by more than 180 degrees is reached the short way round, and a
  // 220 degree twist example then ends at a local minimum (weight -0.64) instead of 1.
  std::vector<double> start_weights;
};

struct MeshIKResult {
  Points positions;             // #V by 3
  std::vector<double> weights;  // one per example, the rest pose first when included
  int iterations = 0;
  double energy = 0.0;
  std::vector<double> energy_history;  // energy after each iteration
  int inverted = 0;                    // tets of the result with det <= 0
  Status status = Status::InvalidInput;
  std::string message;
  double seconds = 0.0;  // solve only (the examples and the factorization are set up before)
  double setup_seconds = 0.0;
};

// The rotation exp([v]_x): by |v| radians about v / |v| (Rodrigues).
Mat3 expRotation(const Vec3& v);

// The derivative of expRotation at v in direction dv: [J(v) dv]_x exp([v]_x), with J the left
// Jacobian of SO(3), I + (1 - cos t)/t^2 [v]_x + (t - sin t)/t^3 [v]_x^2 (t = |v|).
Mat3 expRotationDerivative(const Vec3& v, const Vec3& dv);

// Per tet the log of rotation R[e] (#T of them) as axis times angle. Each tet takes the branch
// r + 2 pi k r/|r| (r the principal log, angle in [0, pi], k in -1..1) closest to the face
// neighbour it is reached from in a breadth-first walk that starts, per connected piece, at its
// least turned tet; so the tets of a part turned through pi keep one sign of the axis.
std::vector<Vec3> rotationLogs(const TetMesh& mesh, const std::vector<Mat3>& R);

// The examples and the fixed vertices of one MeshIK problem, with the factored position block.
class MeshIK {
 public:
  // examples: #V by 3 flip-free states of mesh (a vector of them; may be empty with the rest
  // included); fixed: distinct vertex indices (at least one, so the positions are determined).
  // Throws std::invalid_argument naming the first problem.
  MeshIK(const TetMesh& mesh, const std::vector<Points>& examples, const std::vector<int>& fixed,
         const MeshIKOptions& options = {});
  ~MeshIK();

  // Number of weights: the examples, plus one for the rest pose when it is included.
  int numWeights() const { return num_weights_; }
  // T_e(w) of tet e (w has numWeights() entries); fills dT[i] = dT_e / dw_i for the
  // numWeights() matrices at dT when it is given.
  Mat3 feature(int e, const Eigen::VectorXd& w, Mat3* dT = nullptr) const;
  // E(Y, w) with Y #V by 3 (the fixed rows as they are); the gradients over all vertices and
  // the weights when asked.
  double energy(const Points& Y, const Eigen::VectorXd& w, Points* grad_y = nullptr,
                Eigen::VectorXd* grad_w = nullptr) const;
  // Minimises E with the fixed vertices at fixed_positions (#fixed by 3).
  MeshIKResult solve(const Points& fixed_positions) const;

 private:
  // Per tet r_e = Y_e W_e - T_e(w), its features' derivatives when Q is given (numWeights() per
  // tet); returns E.
  double residuals(const Points& Y, const Eigen::VectorXd& w, std::vector<Mat3>& r,
                   std::vector<Mat3>* Q) const;
  // Rows `vertices` (#vertices by 3) of B(M) = sum_e |e| M_e W_e^T / sum |e| scattered to the
  // vertices: the position gradient of sum_e |e| <M_e, J_e(y)> / sum |e| (tet e's M_e at
  // M[stride * e + offset]).
  Eigen::MatrixXd scatter(const std::vector<Mat3>& M, int stride, int offset,
                          const std::vector<int>& vertices) const;

  Points rest_;
  Tets tets_;
  MeshIKOptions options_;
  int num_weights_ = 0;
  std::vector<int> fixed_;
  std::vector<int> free_index_;  // per vertex its row among the free ones, -1 when fixed
  std::vector<int> free_vertices_;
  std::vector<Eigen::Matrix<double, 4, 3>> W_;  // per tet, J = Y_e W_e
  std::vector<double> a_;                       // per tet |e| / sum |e|
  // Per tet and weight: log R and S (nonlinear) or G (linear), at [numWeights() * e + i].
  std::vector<Vec3> log_r_;
  std::vector<Mat3> stretch_;
  // Vertex-to-tet incidence: (tet, corner) pairs of vertex v at [start[v], start[v + 1]).
  std::vector<int> incidence_start_, incidence_tet_, incidence_corner_;
  std::unique_ptr<Factorization> factor_;
  double setup_seconds_ = 0.0;
};

// One MeshIK edit: the examples' feature space, fixed vertices at fixed_positions (#fixed by 3).
MeshIKResult meshik(const TetMesh& mesh, const std::vector<Points>& examples,
                    const std::vector<int>& fixed, const Points& fixed_positions,
                    const MeshIKOptions& options = {});

}  // namespace tetdeform
