#pragma once
// Basic numeric types shared by the whole simulator. SI units throughout.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace knitcal {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
template <int N> using Vec = Eigen::Matrix<double, N, 1>;
template <int N> using Mat = Eigen::Matrix<double, N, N>;

// What an energy evaluation must produce. Terms compute only what is asked.
enum class Need { Value = 0, Gradient = 1, Hessian = 2 };

// Value, gradient and Hessian of one energy term over its stencil of N local
// DoFs. Gradient and Hessian are meaningful only up to the requested Need.
template <int N>
struct LocalEnergy {
  double value = 0.0;
  Vec<N> gradient = Vec<N>::Zero();
  Mat<N> hessian = Mat<N>::Zero();
};

}  // namespace knitcal
