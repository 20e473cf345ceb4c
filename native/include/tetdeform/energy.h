// Per-tet distortion energies Psi(J) of the deformation gradient J, with derivatives.
//
// LSD is the least scaling distortion metric of Song & Liu, "Stretch-based Tetrahedral Mesh
// Manipulation"; IMR is Mesquite's inverse mean ratio (the paper's comparison, its ref. [17]);
// ARAP is ||J - R||_F^2 with R the polar rotation; STRETCH is the plain ||J||_F^2 / 3 (Eq. 1
// squared). The projected Hessians follow Smith, de Goes, Kim 2019, "Analytic Eigensystems for
// Isotropic Distortion Energies". Derivatives are with respect to vec(J), column-major (index 3*col
// + row).
//
// Every function takes an optional volume stiffness kappa >= 0 and then evaluates
// Psi(J) + kappa * (log det J)^2: a bulk term beyond the paper (LSD alone has a Poisson ratio of
// -1/2, README "Volume"). It is rotation invariant, 0 at det J = 1, symmetric in log scale (a
// doubling costs what a halving does) and +inf as det J -> 0, so with kappa > 0 every metric is a
// barrier metric. kappa = 0 is the plain metric, bit for bit.
#pragma once
#include <string>

#include "tetdeform/types.h"

namespace tetdeform {

enum class Metric { LSD, IMR, ARAP, STRETCH };

// "lsd", "imr", "arap", "stretch" <-> Metric. Throws std::invalid_argument on an unknown name.
Metric metricFromName(const std::string& name);
const char* metricName(Metric m);

// True for metrics that are +inf on inverted or flat tets: LSD, IMR, and any with kappa > 0.
bool hasBarrier(Metric m, double kappa = 0.0);

// det J at or below which barrier metrics are +inf (the paper's volume tolerance).
constexpr double kDetEpsilon = 1e-14;

// The volume stiffness to offer when volume matters (the Objective's default stays 0, the paper's
// metric). On the 1 x 1 x 4 bar it keeps +-37.5% elongation and squashing within about 2% of the
// rest volume and bends and twists within 0.1%, at 5 to 25 Newton iterations (README, "Volume").
constexpr double kDefaultVolumeStiffness = 10.0;

// Psi(J); +inf for barrier metrics when det J <= kDetEpsilon.
double energyValue(Metric m, const Mat3& J, double kappa = 0.0);

// Psi(J) and dPsi/dJ. Returns false (and leaves P unset) where Psi is +inf.
bool energyGradient(Metric m, const Mat3& J, double& psi, Mat3& P, double kappa = 0.0);

// Psi, dPsi/dJ and the 9x9 Hessian made positive semi-definite through the analytic eigensystem.
// Returns false where Psi is +inf.
bool energyProjected(Metric m, const Mat3& J, double& psi, Mat3& P, Mat9& H, double kappa = 0.0);

// The exact (possibly indefinite) 9x9 Hessian; used by the paper's solver mode. False where +inf.
bool energyHessian(Metric m, const Mat3& J, Mat9& H, double kappa = 0.0);

// Reference projection: the exact Hessian with negative eigenvalues clamped numerically (9x9
// eigendecomposition). Slow; the tests compare energyProjected against it.
Mat9 clampEigenvalues(const Mat9& H);

}  // namespace tetdeform
