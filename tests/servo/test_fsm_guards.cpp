// Every guard of the FSM (docs/fsm.md) on hand-built features and facts, without a run: the entry test of
// S_O and its cool-down after a yield, S_S -> S_A (the paper's test and the time bound), S_A -> S_C,
// S_C -> S_S (the paper's abort), S_O's exit (dwell, area, destination), its hand-over at the goal and its
// yield (issue 28).

#include "servo/fsm.h"
#include "servo_test_support.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <sstream>
#include <string>

namespace clearview {
namespace {

class FsmGuards : public ::testing::Test {
 protected:
  FsmGuards() {
    config.error_threshold = 5.0;
    config.setup_max_s = 2.0;
    config.goal_area_threshold = 14000.0;
    config.occlusion_enter_margin = 20.0;
    config.occlusion_min_dwell = 0.5;
    config.occluder_area_exit_ratio = 0.8;
    config.fov_margin = 10.0;
    config.setup_return_margin = 15.0;
    config.occlusion_yield = true;
    config.occlusion_max_s = 4.0;
    config.occlusion_progress_window = 1.5;
    context = std::make_unique<ServoContext>(model, camera, config);
    // The tool and the goal seen, each at its reference, the goal large: no state has a reason to wait.
    ServoFeatures& f = context->features;
    f.tool_projectable = f.goal_seen = true;
    f.tool.value = {100.0, 380.0};
    f.goal_centroid.value = {500.0, 120.0};
    f.goal_area.value[0] = 15000.0;
    f.tool_c = {0.0, 0.0, 0.5};
    f.goal_c = {0.1, -0.1, 0.6};
    context->tasks.tool.setReference(f.tool.value);
    context->tasks.goal.setReference(f.goal_centroid.value);
  }

  /// Facts of a tick in a state entered `in_state` s ago, nothing guarded.
  TickFacts facts(double in_state, double t = 10.0) const {
    TickFacts facts;
    facts.time_in_state = in_state;
    facts.t = t;
    return facts;
  }

  DualArmModel model = DualArmModel::load(test::yumiModelFile());
  CameraIntrinsics camera = test::testCamera();
  ControllerConfig config;
  std::unique_ptr<ServoContext> context;
  SetupState setup;
  ApproachState approach;
  ConclusionState conclusion;
  OcclusionAvoidanceState occlusion;
};

TEST_F(FsmGuards, OcclusionRiskIsAHiddenPointOrAnActiveRowWithinTheEnterMargin) {
  TickFacts f = facts(1.0);
  EXPECT_FALSE(occlusionRisk(*context, f)) << "nothing guarded";
  f.occlusion_margin = -0.1;
  EXPECT_TRUE(occlusionRisk(*context, f)) << "a point hidden, no row active";
  f.occlusion_margin = 19.0;
  EXPECT_FALSE(occlusionRisk(*context, f)) << "near, but no row active";
  f.occlusion_active = true;
  EXPECT_TRUE(occlusionRisk(*context, f)) << "an active row within the enter margin";
  f.occlusion_margin = 21.0;
  EXPECT_FALSE(occlusionRisk(*context, f)) << "an active row beyond the enter margin";
}

TEST_F(FsmGuards, SetupLeavesWhenBothErrorsAreSmallOrAfterItsBoundWithBothSeen) {
  EXPECT_EQ(setup.transition(*context, facts(0.1)), FsmStateId::approach) << "both at their references";
  context->tasks.tool.setReference(context->features.tool.value + Eigen::Vector2d(4.0, 3.0));
  EXPECT_EQ(setup.transition(*context, facts(0.1)), FsmStateId::approach) << "the tool 5 px off: at e_thr";
  context->tasks.goal.setReference(context->features.goal_centroid.value + Eigen::Vector2d(6.0, 0.0));
  EXPECT_EQ(setup.transition(*context, facts(0.1)), std::nullopt) << "the goal 6 px off";
  EXPECT_EQ(setup.transition(*context, facts(1.99)), std::nullopt) << "before setup_max_s";
  EXPECT_EQ(setup.transition(*context, facts(2.0)), FsmStateId::approach) << "setup_max_s: the operator";
  context->features.goal_seen = false;
  EXPECT_EQ(setup.transition(*context, facts(10.0)), std::nullopt) << "the goal unseen: no bound helps";
}

TEST_F(FsmGuards, ApproachEntersOcclusionOnRiskAndConcludesAtTheToolsReferenceWithTheGoalLarge) {
  TickFacts risk = facts(1.0);
  risk.occlusion_active = true;
  risk.occlusion_margin = 5.0;
  EXPECT_EQ(approach.transition(*context, risk), FsmStateId::occlusion);
  EXPECT_EQ(approach.transition(*context, facts(1.0)), FsmStateId::conclusion);
  context->features.goal_area.value[0] = 13999.0;
  EXPECT_EQ(approach.transition(*context, facts(1.0)), std::nullopt) << "the goal below a_g,thr";
  context->features.goal_area.value[0] = 15000.0;
  context->tasks.tool.setReference(context->features.tool.value + Eigen::Vector2d(0.0, 6.0));
  EXPECT_EQ(approach.transition(*context, facts(1.0)), std::nullopt) << "the tool 6 px from its reference";
}

TEST_F(FsmGuards, AfterAYieldOnlyAHiddenPointReentersOcclusionUntilTheCooldownEnds) {
  context->memory.occlusion.blocked_until = 12.0;
  context->tasks.tool.setReference(context->features.tool.value + Eigen::Vector2d(0.0, 6.0));  // no S_C
  TickFacts near = facts(1.0, 11.0);
  near.occlusion_active = true;
  near.occlusion_margin = 5.0;
  EXPECT_EQ(approach.transition(*context, near), std::nullopt) << "an active row within the cool-down";
  EXPECT_EQ(conclusion.transition(*context, near), std::nullopt);
  TickFacts hidden = near;
  hidden.occlusion_margin = -1.0;
  EXPECT_EQ(approach.transition(*context, hidden), FsmStateId::occlusion) << "a hidden point always does";
  EXPECT_EQ(conclusion.transition(*context, hidden), FsmStateId::occlusion);
  near.t = 12.0;
  EXPECT_EQ(approach.transition(*context, near), FsmStateId::occlusion) << "the cool-down over";
}

TEST_F(FsmGuards, ConclusionReturnsToSetupOnlyWhenTheToolLeavesTheViewAwayFromTheGoal) {
  TickFacts f = facts(1.0);
  EXPECT_EQ(conclusion.transition(*context, f), std::nullopt);
  f.tool_fov_active = true;
  context->features.tool.value = {camera.width - 20.0, 300.0};  // 10 px inside the FoV margin's 15
  context->tasks.tracking.setReference(context->features.goal_c - context->features.tool_c);
  EXPECT_EQ(conclusion.transition(*context, f), std::nullopt) << "at the border on the way to the goal";
  context->tasks.tracking.setReference(context->features.tool_c - context->features.goal_c);
  EXPECT_EQ(conclusion.transition(*context, f), FsmStateId::setup) << "at the border, going away";
  context->features.tool.value = {camera.width - 30.0, 300.0};  // 20 px from the margin
  EXPECT_EQ(conclusion.transition(*context, f), std::nullopt) << "away, but not at the border";
  f.tool_fov_active = false;
  context->features.tool.value = {camera.width - 20.0, 300.0};
  EXPECT_EQ(conclusion.transition(*context, f), std::nullopt) << "the FoV row not active";
}

TEST_F(FsmGuards, OcclusionExitsAfterItsDwellOnceTheOccluderShrankToItsDestination) {
  ServoFeatures& f = context->features;
  context->memory.occlusion.area_at_entry = 10000.0;
  f.selected_seen = true;
  f.selected_area.value[0] = 7000.0;
  EXPECT_EQ(occlusion.transition(*context, facts(0.4)), std::nullopt) << "within the dwell";
  EXPECT_EQ(occlusion.transition(*context, facts(0.6)), FsmStateId::conclusion) << "a_g above a_g,thr";
  f.goal_area.value[0] = 13000.0;
  EXPECT_EQ(occlusion.transition(*context, facts(0.6)), FsmStateId::approach) << "a_g below a_g,thr";
  context->memory.occlusion.from_conclusion = true;
  EXPECT_EQ(occlusion.transition(*context, facts(0.6)), FsmStateId::conclusion) << "S_O interrupted S_C";
  f.selected_area.value[0] = 8500.0;
  EXPECT_EQ(occlusion.transition(*context, facts(0.6)), std::nullopt) << "the occluder above 0.8 x entry";
}

TEST_F(FsmGuards, OcclusionHandsOverToConclusionAtTheGoalAndIsReenteredThereOnlyWhenHidden) {
  ServoFeatures& f = context->features;
  context->memory.occlusion.area_at_entry = 10000.0;
  f.selected_seen = true;
  f.selected_area.value[0] = 12000.0;  // the exit's area test fails: only the arrival can leave
  f.goal_area.value[0] = 100.0;        // a_g small: the exit would lead to S_A, the arrival leads to S_C
  f.tool_c = f.goal_c + Eigen::Vector3d(0.015, 0.0, 0.0);  // within occlusion_arrival (2 cm)
  TickFacts at = facts(0.6);
  at.occlusion_active = true;
  at.occlusion_margin = 5.0;  // near the box, nothing hidden
  EXPECT_TRUE(occlusion.arrives(*context, at));
  EXPECT_EQ(occlusion.transition(*context, at), FsmStateId::conclusion);
  EXPECT_FALSE(occlusion.arrives(*context, facts(0.4))) << "within the dwell";
  TickFacts hidden = at;
  hidden.occlusion_margin = -1.0;
  EXPECT_FALSE(occlusion.arrives(*context, hidden)) << "a point hidden";
  f.tool_c = f.goal_c + Eigen::Vector3d(0.025, 0.0, 0.0);
  EXPECT_FALSE(occlusion.arrives(*context, at)) << "2.5 cm from the goal";
  f.goal_seen = false;
  f.tool_c = f.goal_c;
  EXPECT_FALSE(occlusion.arrives(*context, at)) << "the goal not seen";
  f.goal_seen = true;
  // An object partly within the near plane of the lens: its outline leaves that part out and its margin
  // proves nothing, so S_O stays (and backs the camera off).
  OccluderProjection near_lens;
  std::array<Eigen::Vector3d, 8> box;
  for (int k = 0; k < 8; ++k)
    box[k] = context->model.bMc() * Eigen::Vector3d(k & 1 ? 0.03 : 0.01, k & 2 ? 0.01 : -0.01,
                                                    k & 4 ? 0.3 : 0.5 * kOccluderNearPlane);
  near_lens.update(context->model, camera, box.data(), 8);
  ASSERT_DOUBLE_EQ(near_lens.minDepth(), kOccluderNearPlane);
  context->constraints.occluders.push_back({&near_lens, 0, kObjectOccluder});
  EXPECT_FALSE(occlusion.arrives(*context, at)) << "an object cut by the near plane";
  for (int k = 0; k < 8; ++k)
    box[k] += context->model.bMc().linear() * Eigen::Vector3d(0, 0, kOccluderNearPlane);
  near_lens.update(context->model, camera, box.data(), 8);
  EXPECT_TRUE(occlusion.arrives(*context, at)) << "the same object moved beyond the near plane";
  context->constraints.occluders.clear();
  ControllerConfig off = config;
  off.occlusion_arrival = 0.0;
  ServoContext without(model, camera, off);
  without.features = f;
  EXPECT_FALSE(occlusion.arrives(without, at)) << "occlusion_arrival 0";

  // Arrived in S_C: an active row near the box re-enters S_O only once a point is hidden, while the tool
  // stays within 1.5 times occlusion_arrival of the goal.
  context->memory.occlusion.arrived = true;
  f.tool_c = f.goal_c + Eigen::Vector3d(0.025, 0.0, 0.0);
  EXPECT_EQ(conclusion.transition(*context, at), std::nullopt) << "at the goal, nothing hidden";
  EXPECT_EQ(conclusion.transition(*context, hidden), FsmStateId::occlusion) << "at the goal, hidden";
  f.tool_c = f.goal_c + Eigen::Vector3d(0.035, 0.0, 0.0);
  EXPECT_EQ(conclusion.transition(*context, at), FsmStateId::occlusion) << "the tool left the goal";
  context->memory.occlusion.arrived = false;
  f.tool_c = f.goal_c;
  EXPECT_EQ(conclusion.transition(*context, at), FsmStateId::occlusion) << "S_C not entered by arrival";
}

TEST_F(FsmGuards, OcclusionYieldsAfterItsBoundOrWithoutProgressOnlyWhenYieldIsOn) {
  context->memory.occlusion.improved_at = 9.0;
  EXPECT_FALSE(occlusion.yields(*context, facts(0.4, 20.0))) << "within the dwell";
  EXPECT_FALSE(occlusion.yields(*context, facts(1.0, 10.4))) << "progress 1.4 s ago, 1 s in S_O";
  EXPECT_TRUE(occlusion.yields(*context, facts(1.0, 10.5))) << "no progress for the window";
  EXPECT_TRUE(occlusion.yields(*context, facts(4.0, 9.1))) << "occlusion_max_s in S_O";
  EXPECT_FALSE(occlusion.yields(*context, facts(3.9, 9.1)));
  context->memory.occlusion.from_conclusion = false;
  EXPECT_EQ(occlusion.yieldTo(*context), FsmStateId::conclusion);
  context->features.goal_area.value[0] = 100.0;
  EXPECT_EQ(occlusion.yieldTo(*context), FsmStateId::approach);
  ControllerConfig off = config;
  off.occlusion_yield = false;
  const ServoContext without(model, camera, off);
  EXPECT_FALSE(occlusion.yields(without, facts(100.0, 100.0))) << "occlusion_yield off";
}

}  // namespace
}  // namespace clearview

namespace clearview {
namespace {

/// Two contexts fed alike; the first also runs a trial of S_A (as Controller's S_O exit probe does) and
/// puts back its ServoTickState. The next tick's S_O QP must come out of both bit for bit.
TEST(ProbeTrial, ARefusedTrialLeavesNothingBehind) {
  const DualArmModel model = DualArmModel::load(test::yumiModelFile());
  const CameraIntrinsics camera = test::testCamera();
  ControllerConfig config;
  config.collision_config.enabled = true;
  ServoContext tried(model, camera, config), untried(model, camera, config);
  Observation obs;
  obs.goal_count = 4;
  for (int i = 0; i < 4; ++i)
    obs.goal[i] = test::observePoint(
        camera, {0.05 + (i == 1 || i == 2 ? 0.02 : -0.02), -0.02 + (i >= 2 ? 0.02 : -0.02), 0.45});
  obs.occluder_count = 1;
  obs.occluders[0].count = 8;
  for (int i = 0; i < 8; ++i)
    obs.occluders[0].vertices[i] = test::observePoint(
        camera, {0.01 + (i & 1 ? 0.02 : -0.02), 0.0 + (i & 2 ? 0.03 : -0.03), 0.35 + (i & 4 ? 0.03 : 0)});
  JointVector q = test::scenarioJoints(), qd = JointVector::Constant(0.3);
  const OcclusionAvoidanceState occlusion;
  const ApproachState approach;
  auto observe = [&](ServoContext& c) {
    c.model.update(q, qd);
    c.updateFeatures(obs);
  };
  auto solveOcclusion = [&](ServoContext& c) -> const QpProblem& {
    c.assembly.begin();
    occlusion.assemble(c);
    return c.assembly.finish();
  };
  for (ServoContext* c : {&tried, &untried}) {
    observe(*c);
    c->selectOccluder(0);
    occlusion.start(*c);
    solveOcclusion(*c);
  }
  // The next tick, the arms moved on (the camera arm's wrist towards the tool arm: pairs carry their
  // distances from tick to tick).
  q += 0.02 * qd;
  observe(tried);
  observe(untried);
  ServoTickState before(tried);
  before.saveFrom(tried);
  approach.start(tried);  // the trial: S_A's references and QP (its constraints applied)
  tried.assembly.begin();
  approach.assemble(tried);
  tried.assembly.finish();
  ASSERT_NE(tried.tasks.roll.reference()[0], before.tasks.roll.reference()[0])
      << "the trial changed nothing the test could see";
  before.restoreInto(tried);
  // What the constraints carry to the next apply (each pair's last distance: an arm pair closing fast
  // widens its reach) is the untried context's.
  const auto& pairs = tried.constraints.collision.pairs();
  ASSERT_EQ(pairs.size(), untried.constraints.collision.pairs().size());
  for (size_t k = 0; k < pairs.size(); ++k)
    ASSERT_EQ(pairs[k].distance, untried.constraints.collision.pairs()[k].distance)
        << tried.constraints.collision.describe(pairs[k]);
  const QpProblem& a = solveOcclusion(tried);
  const QpProblem& b = solveOcclusion(untried);
  ASSERT_EQ(a.rows(), b.rows());
  EXPECT_TRUE(a.H == b.H && a.c == b.c && a.lower == b.lower && a.upper == b.upper);
  for (int i = 0; i < a.rows(); ++i)
    EXPECT_TRUE(a.E.row(i) == b.E.row(i) && a.g[i] == b.g[i]) << "row " << i;
  EXPECT_EQ(tried.tasks.tool.reference(), untried.tasks.tool.reference());
  EXPECT_EQ(tried.tasks.goal.reference(), untried.tasks.goal.reference());
}

}  // namespace
}  // namespace clearview

namespace clearview {
namespace {

/// The transitions are data: docs/fsm.md's table names every edge of fsmTransitions(), from the state it
/// leaves, and no other.
TEST(FsmTable, TheDocumentedEdgesAreTheCodesEdges) {
  std::ifstream in(std::string(CLEARVIEW_TEST_DATA_DIR) + "/../docs/fsm.md");
  ASSERT_TRUE(in) << "docs/fsm.md";
  std::map<std::string, std::string> documented;  // edge -> its row's transition column
  std::string line;
  bool table = false;
  while (std::getline(in, line)) {
    if (line.rfind("| edge | transition |", 0) == 0) {
      table = true;
      continue;
    }
    if (!table) continue;
    if (line.empty() || line[0] != '|') break;
    std::istringstream row(line.substr(1));
    std::string edges, transition;
    std::getline(row, edges, '|');
    std::getline(row, transition, '|');
    const std::regex name("`([a-z_]+)`");
    for (auto m = std::sregex_iterator(edges.begin(), edges.end(), name); m != std::sregex_iterator(); ++m)
      documented[(*m)[1]] = transition;
  }
  const char* symbol[] = {"S_S", "S_A", "S_C", "S_O"};
  static_assert(static_cast<int>(FsmStateId::setup) == 0 && static_cast<int>(FsmStateId::approach) == 1 &&
                static_cast<int>(FsmStateId::conclusion) == 2 &&
                static_cast<int>(FsmStateId::occlusion) == 3);
  size_t found = 0;
  for (const FsmTransition& e : fsmTransitions()) {
    const auto it = documented.find(e.name);
    ASSERT_NE(it, documented.end()) << e.name << " is not in docs/fsm.md's table";
    EXPECT_NE(it->second.find(std::string(symbol[static_cast<int>(e.from)]) + " "), std::string::npos)
        << e.name << " leaves " << symbol[static_cast<int>(e.from)] << ", its row says " << it->second;
    ++found;
  }
  EXPECT_EQ(found, documented.size()) << "docs/fsm.md names an edge the code does not have";
  EXPECT_EQ(found, 8u);
}

}  // namespace
}  // namespace clearview
