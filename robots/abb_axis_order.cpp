#include "robots/abb_axis_order.h"

#include <stdexcept>
#include <string>

namespace clearview {

ArmVector chainToAbb(const ArmVector& chain) {
  ArmVector abb;
  for (int i = 0; i < kArmDof; ++i)
    abb[kChainToAbbAxis[i] - 1] = chain[i];
  return abb;
}

ArmVector abbToChain(const ArmVector& abb) {
  ArmVector chain;
  for (int i = 0; i < kArmDof; ++i)
    chain[i] = abb[kChainToAbbAxis[i] - 1];
  return chain;
}

int chainIndexOfAbbAxis(int axis) {
  for (int i = 0; i < kArmDof; ++i)
    if (kChainToAbbAxis[i] == axis) return i;
  throw std::out_of_range("ABB axis " + std::to_string(axis) + " does not exist (expected 1..7)");
}

}  // namespace clearview
