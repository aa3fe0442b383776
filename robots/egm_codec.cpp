#include "robots/egm_codec.h"

#include "robots/abb_axis_order.h"
#include "robots/egm.pb.h"

#include <cmath>

namespace clearview {
namespace {

constexpr double kDeg = M_PI / 180.0;

/// Chain-order radians -> wire: ABB axes 1..6 into `joints`, axis 7 into `external[0]`, degrees.
void toWire(const ArmVector& chain, abb::egm::EgmJoints* joints, abb::egm::EgmJoints* external) {
  const ArmVector abb = chainToAbb(chain);
  joints->clear_joints();
  external->clear_joints();
  for (int k = 0; k < 6; ++k)
    joints->add_joints(abb[k] / kDeg);
  external->add_joints(abb[6] / kDeg);
}

bool fromWire(const abb::egm::EgmJoints& joints, const abb::egm::EgmJoints& external, ArmVector& chain,
              std::string* why, const char* what) {
  if (joints.joints_size() != 6 || external.joints_size() < 1) {
    if (why)
      *why = std::string(what) + ": expected 6 joints and at least 1 external joint (YuMi axis 7), got " +
             std::to_string(joints.joints_size()) + " and " + std::to_string(external.joints_size());
    return false;
  }
  ArmVector abb;
  for (int k = 0; k < 6; ++k)
    abb[k] = joints.joints(k) * kDeg;
  abb[6] = external.joints(0) * kDeg;
  if (!abb.allFinite()) {
    if (why) *why = std::string(what) + ": non-finite joint value";
    return false;
  }
  chain = abbToChain(abb);
  return true;
}

bool fail(std::string* why, const std::string& text) {
  if (why) *why = text;
  return false;
}

}  // namespace

bool decodeEgmRobot(const void* data, size_t size, EgmRobotMessage& out, std::string* why) {
  abb::egm::EgmRobot m;
  if (!m.ParseFromArray(data, static_cast<int>(size))) return fail(why, "not an EgmRobot message");
  if (!m.has_header() || !m.header().has_seqno()) return fail(why, "no header sequence number");
  if (!m.has_feedback() || !m.feedback().has_joints() || !m.feedback().has_externaljoints())
    return fail(why, "no joint feedback");
  EgmRobotMessage r;
  r.seqno = m.header().seqno();
  r.time_ms = m.header().tm();
  if (!fromWire(m.feedback().joints(), m.feedback().externaljoints(), r.q, why, "feedback")) return false;
  if (m.has_planned() && m.planned().has_joints() && m.planned().has_externaljoints()) {
    if (!fromWire(m.planned().joints(), m.planned().externaljoints(), r.q_planned, why, "planned"))
      return false;
    r.has_planned = true;
  }
  if (m.has_motorstate())
    r.motors = m.motorstate().state() == abb::egm::EgmMotorState::MOTORS_ON ? EgmRobotMessage::Motors::on
               : m.motorstate().state() == abb::egm::EgmMotorState::MOTORS_OFF
                   ? EgmRobotMessage::Motors::off
                   : EgmRobotMessage::Motors::undefined;
  if (m.has_mcistate()) {
    switch (m.mcistate().state()) {
      case abb::egm::EgmMCIState::MCI_ERROR:
        r.egm = EgmRobotMessage::Egm::error;
        break;
      case abb::egm::EgmMCIState::MCI_STOPPED:
        r.egm = EgmRobotMessage::Egm::stopped;
        break;
      case abb::egm::EgmMCIState::MCI_RUNNING:
        r.egm = EgmRobotMessage::Egm::running;
        break;
      default:
        r.egm = EgmRobotMessage::Egm::undefined;
    }
  }
  if (m.has_rapidexecstate())
    r.rapid = m.rapidexecstate().state() == abb::egm::EgmRapidCtrlExecState::RAPID_RUNNING
                  ? EgmRobotMessage::Rapid::running
              : m.rapidexecstate().state() == abb::egm::EgmRapidCtrlExecState::RAPID_STOPPED
                  ? EgmRobotMessage::Rapid::stopped
                  : EgmRobotMessage::Rapid::undefined;
  if (m.has_utilizationrate()) r.utilization = m.utilizationrate();
  out = r;
  return true;
}

std::string encodeEgmSensor(const EgmSensorMessage& s) {
  abb::egm::EgmSensor m;
  m.mutable_header()->set_seqno(s.seqno);
  m.mutable_header()->set_tm(s.time_ms);
  m.mutable_header()->set_mtype(abb::egm::EgmHeader::MSGTYPE_CORRECTION);
  toWire(s.q_ref, m.mutable_planned()->mutable_joints(), m.mutable_planned()->mutable_externaljoints());
  toWire(s.qd_ref, m.mutable_speedref()->mutable_joints(), m.mutable_speedref()->mutable_externaljoints());
  return m.SerializeAsString();
}

std::string encodeEgmRobot(const EgmRobotMessage& r) {
  abb::egm::EgmRobot m;
  m.mutable_header()->set_seqno(r.seqno);
  m.mutable_header()->set_tm(r.time_ms);
  m.mutable_header()->set_mtype(abb::egm::EgmHeader::MSGTYPE_DATA);
  toWire(r.q, m.mutable_feedback()->mutable_joints(), m.mutable_feedback()->mutable_externaljoints());
  auto* clock = m.mutable_feedback()->mutable_time();
  clock->set_sec(r.time_ms / 1000);
  clock->set_usec(1000 * (r.time_ms % 1000));
  if (r.has_planned)
    toWire(r.q_planned, m.mutable_planned()->mutable_joints(), m.mutable_planned()->mutable_externaljoints());
  m.mutable_motorstate()->set_state(
      r.motors == EgmRobotMessage::Motors::on    ? abb::egm::EgmMotorState::MOTORS_ON
      : r.motors == EgmRobotMessage::Motors::off ? abb::egm::EgmMotorState::MOTORS_OFF
                                                 : abb::egm::EgmMotorState::MOTORS_UNDEFINED);
  m.mutable_mcistate()->set_state(
      r.egm == EgmRobotMessage::Egm::running   ? abb::egm::EgmMCIState::MCI_RUNNING
      : r.egm == EgmRobotMessage::Egm::stopped ? abb::egm::EgmMCIState::MCI_STOPPED
      : r.egm == EgmRobotMessage::Egm::error   ? abb::egm::EgmMCIState::MCI_ERROR
                                               : abb::egm::EgmMCIState::MCI_UNDEFINED);
  m.mutable_rapidexecstate()->set_state(r.rapid == EgmRobotMessage::Rapid::running
                                            ? abb::egm::EgmRapidCtrlExecState::RAPID_RUNNING
                                            : abb::egm::EgmRapidCtrlExecState::RAPID_STOPPED);
  if (r.utilization >= 0) m.set_utilizationrate(r.utilization);
  return m.SerializeAsString();
}

bool decodeEgmSensor(const void* data, size_t size, EgmSensorMessage& out, std::string* why) {
  abb::egm::EgmSensor m;
  if (!m.ParseFromArray(data, static_cast<int>(size))) return fail(why, "not an EgmSensor message");
  if (!m.has_header() || !m.header().has_seqno()) return fail(why, "no header sequence number");
  if (!m.has_planned() || !m.planned().has_joints() || !m.planned().has_externaljoints())
    return fail(why, "no joint reference");
  EgmSensorMessage s;
  s.seqno = m.header().seqno();
  s.time_ms = m.header().tm();
  if (!fromWire(m.planned().joints(), m.planned().externaljoints(), s.q_ref, why, "planned")) return false;
  if (m.has_speedref() && m.speedref().has_joints() && m.speedref().has_externaljoints() &&
      !fromWire(m.speedref().joints(), m.speedref().externaljoints(), s.qd_ref, why, "speedRef"))
    return false;
  out = s;
  return true;
}

}  // namespace clearview
