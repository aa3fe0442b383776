#pragma once
/// \file pose_refinement.h
/// Pose from 2D-3D point correspondences, refined from an initial guess by ViSP's virtual visual servoing
/// (vpPose::VIRTUAL_VS), with the RMS reprojection error in pixels.

#include "core/camera_intrinsics.h"

#include <Eigen/Geometry>

#include <vector>

namespace clearview {

/// `object`: points in the object frame (m); `pixels`: their image positions (px, ViSP's convention: the
/// centre of pixel (u, v) is at integer u, v). Needs at least 4 points. Returns cMo; `rms_px` receives the
/// RMS reprojection error.
Eigen::Isometry3d refinePose(const std::vector<Eigen::Vector3d>& object,
                             const std::vector<Eigen::Vector2d>& pixels, const CameraIntrinsics& camera,
                             const Eigen::Isometry3d& initial, double* rms_px);

/// RMS reprojection error (px) of `object` under cMo against `pixels`; points behind the camera count as
/// 1e6 px.
double reprojectionError(const std::vector<Eigen::Vector3d>& object,
                         const std::vector<Eigen::Vector2d>& pixels, const CameraIntrinsics& camera,
                         const Eigen::Isometry3d& cMo);

}  // namespace clearview
