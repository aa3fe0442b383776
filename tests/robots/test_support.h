#pragma once
// Shared helpers for the robots tests.

#include "robots/dual_arm_model.h"

#include "../common/test_data.h"

#include <random>
#include <string>

namespace clearview::test {

/// A uniformly random joint vector strictly inside the limits of an arm (margin 5 % of the range).
inline ArmVector randomArmConfiguration(const ArmDescription& arm, std::mt19937& rng) {
  ArmVector q;
  for (int i = 0; i < kArmDof; ++i) {
    const double margin = 0.05 * (arm.upper[i] - arm.lower[i]);
    q[i] = std::uniform_real_distribution<double>(arm.lower[i] + margin, arm.upper[i] - margin)(rng);
  }
  return q;
}

inline ArmVector randomArmVelocity(const ArmDescription& arm, std::mt19937& rng) {
  ArmVector v;
  for (int i = 0; i < kArmDof; ++i)
    v[i] = std::uniform_real_distribution<double>(-1, 1)(rng) * arm.velocity[i];
  return v;
}

}  // namespace clearview::test
