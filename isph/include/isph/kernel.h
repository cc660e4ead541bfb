// Cubic-spline smoothing kernel W(r, h) with support r_e = 2h (paper: h = 1.2 r0, r_e = 2h).
//
// Convention used throughout isph: r_ij = x_j - x_i, and grad W(r_ij, h) is the gradient with
// respect to x_i, which points from i towards j: grad W = -W'(r) r_ij / r.
#pragma once

#include "isph/vec3.h"

namespace isph {

class CubicSplineKernel {
public:
  // dimension is 2 or 3; h the smoothing length.
  CubicSplineKernel(int dimension, double h);

  int dimension() const { return dimension_; }
  double h() const { return h_; }
  double support() const { return 2.0 * h_; } // r_e

  // W(r, h)
  double value(double r) const {
    const double q = r * inv_h_;
    if (q < 1.0) return sigma_ * (1.0 - 1.5 * q * q + 0.75 * q * q * q);
    if (q < 2.0) {
      const double t = 2.0 - q;
      return sigma_ * 0.25 * t * t * t;
    }
    return 0.0;
  }

  // -W'(r)/r, so that grad W(r_ij) = gradient_factor(r) * r_ij. Finite at r = 0.
  double gradient_factor(double r) const {
    const double q = r * inv_h_;
    if (q < 1.0) return sigma_ * inv_h_ * inv_h_ * (3.0 - 2.25 * q);
    if (q < 2.0) {
      const double t = 2.0 - q;
      return sigma_ * inv_h_ * 0.75 * t * t / r;
    }
    return 0.0;
  }

  Vec3 gradient(const Vec3 &r_ij, double r) const { return r_ij * gradient_factor(r); }

  // gradient_factor(r) with both pieces evaluated and one selected, no branch: the same value,
  // for loops over many pairs that the compiler vectorises (at r = 0 the unused outer piece is
  // inf and discarded).
  double gradient_factor_selected(double r) const {
    const double q = r * inv_h_, t = 2.0 - q;
    const double inner = sigma_ * inv_h_ * inv_h_ * (3.0 - 2.25 * q);
    const double outer = sigma_ * inv_h_ * 0.75 * t * t / r;
    return q < 1.0 ? inner : q < 2.0 ? outer : 0.0;
  }

  // The same kernel with another smoothing length h (a pair's h_ij, see Neighbourhood).
  double value(double r, double h) const {
    const double scale = h_ / h, q = r / h;
    const double sigma = sigma_ * (dimension_ == 3 ? scale * scale * scale : scale * scale);
    if (q < 1.0) return sigma * (1.0 - 1.5 * q * q + 0.75 * q * q * q);
    if (q < 2.0) {
      const double t = 2.0 - q;
      return sigma * 0.25 * t * t * t;
    }
    return 0.0;
  }
  double gradient_factor(double r, double h) const {
    const double scale = h_ / h, q = r / h, inv_h = 1.0 / h;
    const double sigma = sigma_ * (dimension_ == 3 ? scale * scale * scale : scale * scale);
    if (q < 1.0) return sigma * inv_h * inv_h * (3.0 - 2.25 * q);
    if (q < 2.0) {
      const double t = 2.0 - q;
      return sigma * inv_h * 0.75 * t * t / r;
    }
    return 0.0;
  }

private:
  int dimension_;
  double h_, inv_h_, sigma_;
};

} // namespace isph
