#pragma once
/// \file abb_axis_order.h
/// The one permutation between kinematic chain order and ABB axis numbering for a 7-axis ABB arm (YuMi).
///
/// Along each YuMi arm the joints are ABB axes 1, 2, 7, 3, 4, 5, 6: the arm-angle axis 7 is physically the
/// 3rd joint. RAPID jointtargets and EGM carry axes 1..6 as robot joints and axis 7 as the first external
/// axis. Everything inside clearview is in chain order; conversion happens only at the vendor interface,
/// through here.

#include "robots/joint_layout.h"

#include <array>

namespace clearview {

/// ABB axis number (1-based) of each chain joint (0-based index).
inline constexpr std::array<int, kArmDof> kChainToAbbAxis = {1, 2, 7, 3, 4, 5, 6};

/// Reorders a chain-order vector into ABB axis order: result[k] is ABB axis k+1.
ArmVector chainToAbb(const ArmVector& chain);
/// Reorders an ABB-axis-order vector (entry k = axis k+1) into chain order.
ArmVector abbToChain(const ArmVector& abb);
/// Chain index (0-based) of ABB axis `axis` (1-based); throws std::out_of_range for an axis outside 1..7.
int chainIndexOfAbbAxis(int axis);

}  // namespace clearview
