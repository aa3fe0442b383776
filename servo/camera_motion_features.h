#pragma once
/// \file camera_motion_features.h
/// Features of the camera's own motion: its roll angle about the optical axis and its velocity along it.

#include "robots/dual_arm_model.h"
#include "servo/feature_motion.h"

namespace clearview {

/// The camera roll \f$ \phi \f$: the angle of the robot base's up axis \f$ z_b \f$ seen in the image plane,
/// \f$ \phi = \mathrm{atan2}(g_x, -g_y) \f$ with \f$ g = {}^cR_b z_b \f$ (0 when "up" points to the top of
/// the image). For a horizontal optical axis \f$ \dot\phi = -\omega_z \f$; it is undefined when the camera
/// looks straight up or down (then g_x = g_y = 0 and the returned J is zero). Rows in the camera arm only.
ScalarMotion cameraRoll(const DualArmModel& model);

/// The angle (rad, 0 to pi/2) between the optical axis and the vertical, up or down: where cameraRoll is
/// undefined (0) and how far from it.
double opticalAxisFromVertical(const DualArmModel& model);

/// The camera's linear velocity along its optical axis \f$ v^c_{c,z} \f$, as the rate of a ScalarMotion (its
/// value, the position along the axis, is not used): for damping tasks \f$ \dot v_z = -k v_z \f$.
ScalarMotion cameraAxialMotion(const DualArmModel& model);

}  // namespace clearview
