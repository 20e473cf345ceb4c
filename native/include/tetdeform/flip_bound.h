// The largest step that keeps every tet positively oriented.
#pragma once
#include "tetdeform/types.h"

namespace tetdeform {

// Smallest a in (0, limit] with det(D + a E) = 0, or limit if det stays positive on [0, limit].
// D must have det D > 0. Handles the degenerate quadratic and linear cases (e.g. a tet with three
// fixed vertices has rank-1 E and a linear determinant).
double flipBound(const Mat3& D, const Mat3& E, double limit = 1.0);

// Min of flipBound over all tets for positions X and direction d (both #V by 3).
double flipBound(const Points& X, const Points& d, const Tets& tets, double limit = 1.0);

}  // namespace tetdeform
