// The simulated hand-eye procedure (issue 33): over 12 random mount errors of up to 10 mm and 3 degrees and
// table offsets of up to 5 mm, with noisy rendered images, the calibration gives the simulated camera's
// mount within 1 mm and 0.1 degrees and the table's height within 1 mm.
#include "app/hand_eye_procedure.h"
#include "app/scenario.h"

#include <gtest/gtest.h>

#include <random>

namespace clearview::app {
namespace {

TEST(HandEyeSim, RecoversRandomMountErrors) {
  const Scenario sc =
      loadScenario(std::string(CLEARVIEW_TEST_DATA_DIR) + "/scenarios/reach-behind-low-box.ini", {});
  std::mt19937 rng(2026);
  std::uniform_real_distribution<double> u(-1, 1);
  double worst_mm = 0, worst_deg = 0, worst_table_mm = 0;
  size_t fewest = 1000, most = 0;
  for (int trial = 0; trial < 12; ++trial) {
    HandEyeSimOptions opt;
    opt.progress = false;
    opt.image_noise = 2.0;
    opt.table_offset = 0.005 * u(rng);
    Eigen::Vector3d t(u(rng), u(rng), u(rng)), axis(u(rng), u(rng), u(rng));
    t *= 0.010 / std::max(1.0, t.norm() / 1.0) / std::sqrt(3.0);  // within 10 mm
    opt.mount_error.translation() = t;
    opt.mount_error.linear() =
        Eigen::AngleAxisd(3.0 * M_PI / 180 * std::abs(u(rng)), axis.normalized()).toRotationMatrix();
    const HandEyeSimRun run = runHandEyeSim(sc, opt);
    ASSERT_GE(run.pairs.size(), 6u) << "trial " << trial;
    fewest = std::min(fewest, run.pairs.size());
    most = std::max(most, run.pairs.size());
    const HandEyeResult r = solveHandEye(run.pairs);
    const Eigen::Isometry3d d = run.true_eMc.inverse() * r.eMc;
    EXPECT_LT(1000 * d.translation().norm(), 1.0) << "trial " << trial;
    EXPECT_LT(Eigen::AngleAxisd(d.linear()).angle() * 180 / M_PI, 0.1) << "trial " << trial;
    const double table = r.bMo.translation().z() - run.board_thickness / 2;
    EXPECT_LT(1000 * std::abs(table - run.true_table_height), 1.0) << "trial " << trial;
    worst_mm = std::max(worst_mm, 1000 * d.translation().norm());
    worst_deg = std::max(worst_deg, Eigen::AngleAxisd(d.linear()).angle() * 180 / M_PI);
    worst_table_mm = std::max(worst_table_mm, 1000 * std::abs(table - run.true_table_height));
  }
  std::printf("worst of 12: mount %.3f mm, %.4f deg; table %.3f mm; poses %zu..%zu\n", worst_mm, worst_deg,
              worst_table_mm, fewest, most);
}

}  // namespace
}  // namespace clearview::app
