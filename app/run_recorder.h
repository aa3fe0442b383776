#pragma once
/// \file run_recorder.h
/// The referee of a simulated robot's run: the simulated world's ground truth each tick (occlusion, field
/// of view, margins, contacts, the goal reached) and its figures of summary.json (TruthFigures). It
/// observes each tick first of the observers (RunOutputConfig::observe), and what it finds goes into the
/// tick's OutputTick, for the other observers, log.csv and the view. A real robot's run has none.

#include "app/output_tick.h"
#include "app/run_observer.h"
#include "app/run_summary.h"
#include "app/scenario.h"
#include "robots/dual_arm_model.h"
#include "robots/robot.h"
#include "servo/collision_constraint.h"
#include "servo/occlusion_geometry.h"
#include "servo/servo_controller.h"

#include <string>
#include <vector>

namespace clearview::app {

class RunRecorder final : public RunObserver {
 public:
  /// `world`: the robot as the simulated world has it (loadWorldModel: its camera where the world puts it).
  RunRecorder(const Scenario& scenario, const DualArmModel& world);

  /// The ground truth of one tick, from the loop's side of `row` (t, q, qd, the controller's output);
  /// fills in the truth (occluded, collision, the distances, the margin, goal_reached). The outputs'
  /// observer (RunOutputConfig::observe: on their thread, or on the loop's when the run keeps pace).
  void tick(OutputTick& row) override;
  /// The figures, complete once the outputs have stopped.
  TruthFigures figures() const;

 private:
  const Scenario& sc_;
  TruthFigures fig_;    ///< the counters; figures() adds what is computed at the end
  DualArmModel model_;  ///< the world's robot at the tick's state
  OccluderProjection truth_;
  std::vector<long*> occluded_by_;  ///< fig_'s occluded_ticks_by_object, in the scenario's order
  ArmDescription tool_arm_;         ///< its link boxes occlude too
  std::vector<long*> occluded_by_link_;
  bool all_in_view_once_ = false;  ///< the tool and the goal have both been in view (start-of-run exits end)
  std::vector<PlacedCapsule> capsules_;  ///< this tick's, reused
  std::vector<SelfPair> self_pairs_;     ///< the robot's own pairs: the collision constraint's list
  std::vector<std::vector<Eigen::Vector3d>> box_vertices_;  ///< goal, then occluders, this tick's
  std::vector<Eigen::Vector3d> box_min_, box_max_;          ///< their axis-aligned boxes
  std::vector<Eigen::Vector3d> goal_face_;                  ///< the goal's top face, this tick's
  /// A capsule and a box with the gap between their bounding boxes less the radius (m): collisionTruth()'s
  /// order of work.
  struct BoxPair {
    double gap;
    size_t capsule, box;
  };
  std::vector<BoxPair> box_pairs_;  ///< this tick's, reused
  /// What holds the tool off a surface: the tool arm's capsule nearest to a box or the table at this tick
  /// (truth), counted on the sliding ticks by (capsule, surface) into a table sized at construction.
  std::vector<std::string> held_names_;  ///< per (capsule, surface): "tool_arm.wrist-occluder"
  std::vector<long> held_ticks_;
  int nearest_pair_ = -1;                    ///< this tick's, into held_*
  double nearest_tool_distance_ = INFINITY;  ///< this tick's: that capsule's distance to the surface (m)
  int penetrations_ = 0;                     ///< this tick's
  /// The 3D truth of one tick (the boxes placed): distances into the figures, penetrations counted by
  /// pair; true if any.
  bool collisionTruth(double& min_distance);
  const SimBox& box(size_t i) const;  ///< 0 the goal, then the occluders
  void penetrated(const std::string& pair);
  /// The boxes' vertices at t and their axis-aligned bounds.
  void placeBoxes(double t);
  /// The capsules against the table and the boxes: the smallest distance (m), the tool arm's nearest.
  double surfaceTruth();
  /// The robot's own pairs (the arms', within an arm, the torso's): the run's smallest distances.
  void selfTruth();
  /// The objects against each other (a moving one through another).
  void objectTruth();
  /// Is the TCP or the goal hidden from the camera (by an object or a tool-arm link)? Counts the hiding
  /// objects and the camera's contact with a link.
  bool hiddenTruth(const Eigen::Vector3d& cam, const Eigen::Vector3d& tcp, const Eigen::Vector3d& goal_top,
                   double t);
  /// Counts the ticks the TCP or the goal's top face is out of the image.
  void viewTruth(const Eigen::Vector3d& tcp, double t);
  /// The smallest signed distance (px) of the TCP and the goal to an object's projected hull (the boxes
  /// placed).
  double occlusionMarginTruth(const Eigen::Vector3d& tcp, const Eigen::Vector3d& goal_top);
};

}  // namespace clearview::app
