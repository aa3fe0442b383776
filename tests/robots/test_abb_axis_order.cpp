#include "robots/abb_axis_order.h"

#include <gtest/gtest.h>

namespace clearview {
namespace {

TEST(AbbAxisOrder, ChainJointsAreAbbAxes1_2_7_3_4_5_6) {
  ArmVector chain;
  chain << 1, 2, 3, 4, 5, 6, 7;  // chain index + 1
  const ArmVector abb = chainToAbb(chain);
  // ABB axis 7 (entry 6) is the third chain joint; axes 3..6 are chain joints 4..7.
  ArmVector expected;
  expected << 1, 2, 4, 5, 6, 7, 3;
  EXPECT_EQ(abb, expected);
}

TEST(AbbAxisOrder, RoundTripIsIdentity) {
  const ArmVector chain = ArmVector::Random();
  EXPECT_EQ(abbToChain(chainToAbb(chain)), chain);
  EXPECT_EQ(chainToAbb(abbToChain(chain)), chain);
}

TEST(AbbAxisOrder, ChainIndexOfEveryAxis) {
  for (int axis = 1; axis <= 7; ++axis)
    EXPECT_EQ(kChainToAbbAxis[chainIndexOfAbbAxis(axis)], axis);
  EXPECT_EQ(chainIndexOfAbbAxis(7), 2);
  EXPECT_THROW(chainIndexOfAbbAxis(0), std::out_of_range);
  EXPECT_THROW(chainIndexOfAbbAxis(8), std::out_of_range);
}

}  // namespace
}  // namespace clearview
