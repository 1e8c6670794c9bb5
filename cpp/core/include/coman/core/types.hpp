// Fixed-capacity Eigen types used across the core.  Every vector and matrix that a
// real-time call touches has a compile-time maximum size, so it lives on the stack or
// inside a workspace and never reaches the heap.
#pragma once

#include <Eigen/Core>

namespace coman {

constexpr int kMaxDof = 6;      // largest planar model (single support)
constexpr int kNumDrives = 6;   // six sagittal series-elastic drives
constexpr int kMaxBodies = kMaxDof;   // one moving body per joint (tree)
constexpr int kMaxFlex = kMaxDof + kNumDrives;  // link + motor coordinates

using Vec2 = Eigen::Vector2d;   // planar vector in the sagittal plane, (x forward, z up)

using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDof, 1>;
using MatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDof, kMaxDof>;
using Vec6 = Eigen::Matrix<double, kNumDrives, 1>;   // one entry per drive
using Mat6 = Eigen::Matrix<double, kNumDrives, kNumDrives>;
// Drive-assignment matrix S (drives x link DOF): theta ~ S q at rest (paper eq. 5 is S^T).
using MatS = Eigen::Matrix<double, kNumDrives, Eigen::Dynamic, 0, kNumDrives, kMaxDof>;
using MatSt = Eigen::Matrix<double, Eigen::Dynamic, kNumDrives, 0, kMaxDof, kNumDrives>;
using VecF = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxFlex, 1>;
using MatF = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxFlex, kMaxFlex>;

}  // namespace coman
