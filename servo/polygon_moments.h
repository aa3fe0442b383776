#pragma once
/// \file polygon_moments.h
/// Area and centre of mass of an image polygon (the projected goal or occluder), in closed form from its
/// vertices, with their second-order kinematics. The same as ViSP's vpMomentObject moments m00 and
/// (m10/m00, m01/m00) for a polygon given as a dense list of vertices (checked in the tests).

#include "servo/feature_motion.h"

#include <vector>

namespace clearview {

/// Area a (px^2, positive for either orientation) of the polygon with the given vertices, in order:
/// \f$ a = \tfrac12 |\sum_i u_i v_{i+1} - u_{i+1} v_i| \f$.
ScalarMotion polygonArea(const PointMotion* vertices, int count);

/// Centre of mass \f$ \tfrac{1}{6A}\sum_i (p_i + p_{i+1})(u_i v_{i+1} - u_{i+1} v_i) \f$ (A the signed area).
/// A polygon of (numerically) zero area has no centre of mass: its vertex mean is returned, with the mean's
/// kinematics.
PointMotion polygonCentroid(const PointMotion* vertices, int count);

}  // namespace clearview
