#pragma once
/// \file collision_geometry.h
/// Closest points between the convex shapes of the 3D safety constraint (docs/collision.md): segments (the
/// axes of capsules) and convex point sets (the hulls of measured objects).
///
/// Written by hand rather than taken from FCL (libfcl-dev 0.7): a tick checks up to a few hundred pairs at
/// 250 Hz on two cores, FCL wraps every shape in a heap-allocated collision object with a BVH and checks one
/// pair through a virtual dispatch; these routines allocate nothing, take the points as they are, and
/// measure 40-60 ns (segment pair) and under a microsecond (GJK on a box) here (clearview bench tick).

#include <Eigen/Core>

namespace clearview {

/// The closest points of two convex shapes: `a` on the first, `b` on the second, distance = |a - b|
/// (0 when they touch or overlap: then a = b is a point of both).
struct ClosestPoints {
  double distance = 0.0;
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
};

/// Segments [p0, p1] and [q0, q1] (either may be a point), exact.
ClosestPoints segmentSegment(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& q0,
                             const Eigen::Vector3d& q1);

/// The convex hulls of two point sets (na, nb >= 1), by GJK (Gilbert, Johnson, Keerthi 1988) with an exact
/// closest-point-of-simplex step (the best of the simplex's faces whose affine projection of the origin has
/// non-negative barycentric weights). Converges to a relative tolerance of 1e-10 of the distance; returns
/// distance 0 when the hulls overlap (then a = b lies in both, and `overlapping` is set).
ClosestPoints convexDistance(const Eigen::Vector3d* a, int na, const Eigen::Vector3d* b, int nb,
                             bool* overlapping = nullptr);

/// The point of segment [p0, p1] closest to point x, as the segment parameter in [0, 1].
double closestOnSegment(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& x);

}  // namespace clearview
