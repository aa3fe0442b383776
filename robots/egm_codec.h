#pragma once
/// \file egm_codec.h
/// ABB EGM datagrams (robots/egm.proto) to and from clearview's units and joint order: chain order, rad,
/// rad/s. On the wire a YuMi arm is ABB axes 1-6 in `joints` and axis 7 in `externalJoints[0]`, degrees.
/// The protobuf types stay inside egm_codec.cpp.

#include "robots/joint_layout.h"

#include <cstdint>
#include <string>

namespace clearview {

/// What one EgmRobot datagram (robot -> PC) says about one arm.
struct EgmRobotMessage {
  uint32_t seqno = 0;
  uint32_t time_ms = 0;                     ///< header.tm
  ArmVector q = ArmVector::Zero();          ///< feedBack: measured joints, chain order, rad
  ArmVector q_planned = ArmVector::Zero();  ///< planned joints (what the robot is heading for)
  bool has_planned = false;
  enum class Motors { undefined, on, off } motors = Motors::undefined;
  enum class Egm { undefined, error, stopped, running } egm = Egm::undefined;  ///< MCI state
  enum class Rapid { undefined, stopped, running } rapid = Rapid::undefined;
  double utilization = -1;  ///< %, -1 when not sent
};

/// What one EgmSensor datagram (PC -> robot) asks of one arm.
struct EgmSensorMessage {
  uint32_t seqno = 0;
  uint32_t time_ms = 0;
  ArmVector q_ref = ArmVector::Zero();   ///< position reference, chain order, rad
  ArmVector qd_ref = ArmVector::Zero();  ///< velocity reference, rad/s
};

/// Decodes an EgmRobot datagram. False, with the reason in `why`, for anything unusable: not a protobuf
/// EgmRobot, no header sequence number, feedback without 6 joints and 1 external joint, non-finite values.
bool decodeEgmRobot(const void* data, size_t size, EgmRobotMessage& out, std::string* why = nullptr);
/// Encodes an EgmSensor datagram (header mtype CORRECTION, planned joints and speed reference).
std::string encodeEgmSensor(const EgmSensorMessage& message);

/// The other direction, for a robot controller (the fake one of the tests, a loopback peer).
std::string encodeEgmRobot(const EgmRobotMessage& message);
bool decodeEgmSensor(const void* data, size_t size, EgmSensorMessage& out, std::string* why = nullptr);

}  // namespace clearview
