#include "isph/kernel.h"

#include <cmath>
#include <stdexcept>

namespace isph {

CubicSplineKernel::CubicSplineKernel(int dimension, double h)
    : dimension_(dimension), h_(h), inv_h_(1.0 / h) {
  if (dimension != 2 && dimension != 3)
    throw std::invalid_argument("isph kernel: dimension must be 2 or 3");
  if (!(h > 0.0)) throw std::invalid_argument("isph kernel: smoothing length h must be > 0");
  // Normalisation of the cubic spline (Monaghan & Lattanzio 1985) so that the integral of W is 1.
  sigma_ = dimension == 3 ? 1.0 / (M_PI * h * h * h) : 10.0 / (7.0 * M_PI * h * h);
}

} // namespace isph
