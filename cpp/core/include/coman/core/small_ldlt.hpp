// Square-root-free Cholesky factorisation M = L D L^T of a small symmetric positive-definite
// matrix (n <= 6: the planar models' inertia matrices), in plain loops over fixed-capacity
// storage.
//
// Eigen's LLT on a dynamic-size matrix (even with a fixed maximum) runs its blocked,
// size-generic kernels, which at n = 3..6 dominated a forward-dynamics call; and the
// square roots of an LL^T sit on the factorisation's critical path, one per column, each
// followed by a division (docs/performance.md).  L D L^T keeps one division per column.
// No allocation; the only data-dependent branch is the positive-definiteness flag.
#pragma once

#include <array>
#include <cmath>

#include "coman/core/types.hpp"

namespace coman {

class SmallLdlt {
 public:
  // Factorises A (only the lower triangle is read).  ok() is false when a pivot is not
  // positive and finite (A not numerically positive definite).
  SmallLdlt& compute(const MatN& A) {
    n_ = static_cast<int>(A.rows());
    // The planar models have 3 (DS) or 6 (SS) joints: fixed trip counts let the compiler
    // unroll the loops; any other size takes the same code with a run-time count.
    if (n_ == 6) factor<6>(A);
    else if (n_ == 3) factor<3>(A);
    else factor<0>(A);
    return *this;
  }

  // x = A^{-1} b: L y = b, then L^T x = D^{-1} y.
  VecN solve(const VecN& b) const {
    VecN x(n_);
    if (n_ == 6) substitute<6>(b, x);
    else if (n_ == 3) substitute<3>(b, x);
    else substitute<0>(b, x);
    return x;
  }

  bool ok() const { return ok_; }
  int size() const { return n_; }

 private:
  template <int kN>   // kN = 0: run-time size n_
  void factor(const MatN& A) {
    const int n = kN > 0 ? kN : n_;
    ok_ = true;
    for (int j = 0; j < n; ++j) {
      std::array<double, kMaxDof> w{};   // w_k = L_jk d_k, k < j (row j of L D)
      double dj = A(j, j);
      for (int k = 0; k < j; ++k) {
        w[k] = L_[j][k] * d_[k];
        dj -= w[k] * L_[j][k];
      }
      if (!(dj > 0.0) || !std::isfinite(dj)) ok_ = false;
      d_[j] = dj;
      inv_d_[j] = 1.0 / dj;
      for (int i = j + 1; i < n; ++i) {
        double s = A(i, j);
        for (int k = 0; k < j; ++k) s -= L_[i][k] * w[k];
        L_[i][j] = s * inv_d_[j];
      }
    }
  }

  template <int kN>
  void substitute(const VecN& b, VecN& x) const {
    const int n = kN > 0 ? kN : n_;
    for (int i = 0; i < n; ++i) {
      double s = b[i];
      for (int k = 0; k < i; ++k) s -= L_[i][k] * x[k];
      x[i] = s;
    }
    for (int i = n - 1; i >= 0; --i) {
      double s = x[i] * inv_d_[i];
      for (int k = i + 1; k < n; ++k) s -= L_[k][i] * x[k];
      x[i] = s;
    }
  }

  std::array<std::array<double, kMaxDof>, kMaxDof> L_{};   // unit lower triangle, row-major
  std::array<double, kMaxDof> d_{}, inv_d_{};
  int n_ = 0;
  bool ok_ = true;
};

}  // namespace coman
