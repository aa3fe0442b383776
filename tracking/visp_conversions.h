#pragma once
/// \file visp_conversions.h
/// Poses between ViSP (vpHomogeneousMatrix, at the vision library boundary) and Eigen (everywhere else).
/// Header-only; include it only where ViSP's headers are already needed.

#include <visp3/core/vpHomogeneousMatrix.h>

#include <Eigen/Geometry>

namespace clearview {

inline Eigen::Isometry3d toEigen(const vpHomogeneousMatrix& M) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      T.linear()(i, j) = M[i][j];
    T.translation()[i] = M[i][3];
  }
  return T;
}

inline vpHomogeneousMatrix toVisp(const Eigen::Isometry3d& T) {
  vpHomogeneousMatrix M;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      M[i][j] = T.linear()(i, j);
    M[i][3] = T.translation()[i];
  }
  return M;
}

}  // namespace clearview
