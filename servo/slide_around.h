#pragma once
/// \file slide_around.h
/// Shared autonomy at a surface (docs/collision.md): the operator's push into an object the tool arm
/// touches is turned around the object. A policy that shapes the operator's command (the controller adds
/// it to the master tracking's reference), apart from the collision constraint whose contacts it reads.

#include "servo/collision_constraint.h"

#include <Eigen/Core>

namespace clearview {

/// The way round the last slideAround() took (see there): the object it went around (-1: none) and the
/// direction, in the base frame.
struct SlideMemory {
  int object = -1;
  Eigen::Vector3d way = Eigen::Vector3d::Zero();
};

/// The velocity (base frame, m/s) to add to the operator's TCP velocity `v` so that the part of it that
/// pushes into an object the tool arm touches (a row of `collision` at its last apply()) takes the tool
/// around the object instead, towards the nearest edge of the outline (seen along `v`) of the object that
/// blocks `v` most (the speed into it, blended as below: the one the tool is held at, not one farther off
/// that `v` heads for more squarely). When that way leads into another object (a gap narrower than the
/// tool plus 2 d_s), the objects are one obstacle: towards the nearest point across `v` where every tool
/// capsule with a row clears every object it has a row against by its radius plus d_s. Zero when nothing
/// blocks `v`; blended in from nothing at d_i to the whole blocked speed at d_s. The table has no way around:
/// it adds no way of its own, but no way leads into it (the tool arm's capsules from the forearm on, moved
/// along the way, keep d_s from it). The camera arm is no obstacle of the way: it moves and gives way by
/// itself (the arms' dampers, the image release). With no such way: zero, and `no_way` set (the rows then
/// stop the tool at d_s).
///
/// With `memory` (kept by the caller from tick to tick), the way taken stays taken while it still leads
/// clear within CollisionConfig::slide_keep times the shortest way's length (both marched out along the
/// way): two ways about as long were chosen afresh each tick, now one, now the other (the blocking
/// capsule changing between the gripper and the fingers), and the tool stood still, held off the box for
/// the whole run.
Eigen::Vector3d slideAround(const CollisionConstraint& collision, const Eigen::Vector3d& v,
                            bool* no_way = nullptr, SlideMemory* memory = nullptr);

}  // namespace clearview
