#pragma once
/// \file link_occluders.h
/// The tool arm's own links as occluders: the boxes of the robot model file (`occluders`, LinkBox), their
/// corners carried by their links (Jacobians of intermediate links), projected like a measured occluder.

#include "core/camera_intrinsics.h"
#include "robots/dual_arm_model.h"
#include "servo/image_point.h"
#include "servo/occlusion_geometry.h"

#include <array>

namespace clearview {

/// The eight corners of a link box in the base frame, at the model's state.
std::array<Eigen::Vector3d, 8> linkBoxCorners(const DualArmModel& model, ArmRole role, const LinkBox& box);

/// How corner point bP (base frame) of link `link` of the tool arm moves: the rigid-body transfer of the
/// link origin's Jacobian and drift (\f$ J_p = J_o - [r]_\times J_\omega \f$,
/// \f$ a_p = a_o + \alpha \times r + \omega \times (\omega \times r) \f$, r = p - o).
CarriedPoint toolLinkPoint(const DualArmModel& model, int link, const Eigen::Vector3d& bP);

/// Projects link box `box` of the tool arm (at the model's state) into `out` (z_near: as
/// OccluderProjection's).
void updateLinkOccluder(const DualArmModel& model, const CameraIntrinsics& camera, const LinkBox& box,
                        OccluderProjection& out, double z_near = kOccluderNearPlane);

}  // namespace clearview
