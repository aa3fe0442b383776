#pragma once
/// \file convex_hull.h
/// Convex hull of a few image points (Andrew's monotone chain, O(n log n)). Written here rather than taken
/// from OpenCV's cv::convexHull because servo/ must not depend on the vision stack and the point count is
/// tiny (a box has 8 vertices); no allocation: the caller provides the output storage.

#include <Eigen/Core>

namespace clearview {

/// Writes into `hull` the indices of the points on the convex hull, counter-clockwise in the usual
/// mathematical sense of (u, v) axes (which is clockwise on screen, v pointing down), without collinear
/// points; returns their count. `points` holds `count` points, `hull` room for `count` + 1 indices, and
/// `scratch` room for `count` indices. Fewer than 3 distinct points give a degenerate hull (1 or 2 indices).
int convexHull(const Eigen::Vector2d* points, int count, int* hull, int* scratch);

}  // namespace clearview
