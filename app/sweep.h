#pragma once
/// \file sweep.h
/// `clearview sweep`: a randomised family of scenes around shipped scenarios, every case run with several
/// controllers, and the rates that judge them (docs/sweep.md).

#include "app/sim_runner.h"

#include <map>
#include <string>
#include <vector>

namespace clearview::app {

/// One varied key. "KEY=LO:HI" draws the value uniformly from [LO, HI]; "KEY+=LO:HI" adds such an offset to
/// the scenario's value; "KEY*=LO:HI" multiplies it by such a factor (every component of a vector key by the
/// same factor: a scale). KEY may name one component of a three-number key: occluder.position.x (.y, .z).
/// BOX.height (e.g. occluder2.height) varies a box's size.z with its bottom kept where it is (on the table).
/// extra_boxes=LO:HI adds between LO and HI (whole numbers, uniformly) static boxes to the scene, after its
/// own, each drawn anywhere on the table's working area (ExtraBoxRanges); its column is the count.
struct SweepVariation {
  enum class Op { set, add, scale };
  std::string spec;    ///< as given
  std::string key;     ///< the settings key (without the component)
  int component = -1;  ///< 0..2 for .x/.y/.z, -1 for the whole key
  Op op = Op::set;
  double lo = 0, hi = 0;

  /// The column name: the key with its component and operator, e.g. "occluder.position.x+".
  std::string label() const;
};

/// Where extra_boxes puts its boxes (m): the table's working area in front of the robot, a footprint a side,
/// a height; each box stands on the table.
struct ExtraBoxRanges {
  static constexpr double x_lo = 0.25, x_hi = 0.60, y_lo = -0.05, y_hi = 0.35;
  static constexpr double side_lo = 0.03, side_hi = 0.07, height_lo = 0.04, height_hi = 0.20;
};

/// Parses a --vary argument; throws SettingsError naming the argument and what is wrong.
SweepVariation parseVariation(const std::string& spec);

/// One scene of the family: a scenario file and the --set assignments that vary it.
struct SweepCase {
  int index = 0;
  std::string scenario_file;
  std::vector<double> drawn;             ///< per variation, the value drawn from [lo, hi]
  std::vector<std::string> overrides;    ///< "key=value", seed included
  std::vector<std::string> extra_boxes;  ///< the sections extra_boxes drew (occluder2, ...)
  std::string invalid;                   ///< why the case cannot be a fair test; empty when valid
};

/// Case `index`: scenario index mod count, its values drawn from a generator seeded by (seed, index) alone,
/// so that any case can be rebuilt without the others. `sets` ("key=value", applied to every case) come first
/// and are the base that offsets and factors apply to. Each case also gets its own `seed` (the noise). Throws
/// SettingsError when a varied key is missing from the scenario or is not numeric (naming file and key).
SweepCase makeSweepCase(int index, const std::vector<std::string>& scenarios,
                        const std::vector<SweepVariation>& variations, unsigned long seed,
                        const std::vector<std::string>& sets = {});

/// Why the scene is physically impossible (empty when it is not): the operator's path (from the TCP at q0
/// through the waypoints) comes within `clearance` of an occluder at rest (before or after its motion); an
/// occluder comes within `clearance` of the goal, or two occluders interpenetrate, at any time of the run
/// (`own_clearance` gives named occluders a larger clearance than `clearance`, for the path and the goal);
/// or the tool or the goal is hidden behind an occluder at the start, or a capsule of the robot is inside an
/// occluder at the start; or, with the collision constraint on, the hand (gripper and fingers at their start
/// orientation) cannot reach the goal, or an intermediate waypoint the operator never gives up, clear of
/// the boxes by d_s (docs/sweep.md).
/// With OperatorPath::crossing the operator path must instead come within `clearance` of an occluder (the
/// family of docs/collision.md: the robot holds the tool off it), with OperatorPath::any it may or not.
enum class OperatorPath { clear, crossing, any };
std::string physicallyImpossible(const Scenario& scenario, double clearance,
                                 OperatorPath path = OperatorPath::clear,
                                 const std::map<std::string, double>& own_clearance = {});

/// What sets a family's cases aside (the sweep file's operator-path, clearance and extra-clearance).
struct SweepValidity {
  double clearance = 0.01;        ///< m: of every occluder from the operator's path and the goal
  double extra_clearance = -1.0;  ///< m: of the boxes extra_boxes drew (below clearance: clearance)
  OperatorPath path = OperatorPath::clear;
};

/// physicallyImpossible for the case's scenario under `rules` (the boxes it drew at extra_clearance). Throws
/// what loadScenario throws (WorldError for objects through each other).
std::string caseImpossible(const SweepCase& c, const SweepValidity& rules);

/// A run the sweep counts as a success: RunSummary::success() (the goal reached, never hidden, untouched,
/// within the joint limits).
bool sweepSuccess(const RunSummary& s);

/// One case run with one controller mode.
struct SweepRun {
  int case_index = 0;
  std::string mode;
  RunSummary summary;
  bool done = false;  ///< ran to the end (not interrupted)
};

/// The command that reruns one case with one mode, for the report.
std::string reproduceCommand(const SweepCase& c, const std::string& mode);

/// Writes sweep.csv (one row per case and mode), sweep.json (per-mode rates) and success.png (success rate
/// against each varied key, gnuplot) into `dir`. Runs not done are left out of the rates. Returns the JSON
/// text of the per-mode table for printing.
std::string writeSweepReport(const std::string& dir, const std::vector<SweepCase>& cases,
                             const std::vector<SweepVariation>& variations,
                             const std::vector<std::string>& modes, const std::vector<SweepRun>& runs,
                             bool plots);

}  // namespace clearview::app
