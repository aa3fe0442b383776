#include "robots/robot_description.h"

#include "core/data_directory.h"
#include "core/number_parsing.h"
#include "core/settings.h"
#include "core/settings_schema.h"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace clearview {
namespace {

namespace fs = std::filesystem;

/// Collects urdfdom's console_bridge messages during one parse, so that they can go into our error message
/// instead of straight to the terminal.
class CollectingOutputHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) messages_ += (messages_.empty() ? "" : "; ") + text;
  }
  const std::string& messages() const { return messages_; }

 private:
  std::string messages_;
};

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw ModelFileError(file + ": " + what);
}

Eigen::Isometry3d toIsometry(const urdf::Pose& pose) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() << pose.position.x, pose.position.y, pose.position.z;
  T.linear() = Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  return T;
}

urdf::ModelInterfaceSharedPtr parseUrdf(const std::string& urdf_file) {
  std::ifstream in(urdf_file);
  if (!in) fail(urdf_file, "cannot open the URDF file");
  std::stringstream text;
  text << in.rdbuf();
  CollectingOutputHandler collector;
  console_bridge::useOutputHandler(&collector);
  urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(text.str());
  console_bridge::restorePreviousOutputHandler();
  if (!model)
    fail(urdf_file, "not a valid URDF: " +
                        (collector.messages().empty() ? "urdfdom rejected it" : collector.messages()));
  return model;
}

/// Joints from `from_link` (exclusive) down to `to_link`, in order from the root side.
std::vector<urdf::JointConstSharedPtr> jointsBetween(const urdf::ModelInterface& model,
                                                     const std::string& file, const std::string& key,
                                                     const std::string& from_link,
                                                     const std::string& to_link) {
  urdf::LinkConstSharedPtr link = model.getLink(to_link);
  if (!link) fail(file, key + " = '" + to_link + "': no such link in the URDF");
  std::vector<urdf::JointConstSharedPtr> joints;
  std::set<std::string> visited;  // urdfdom accepts joints that form a loop: the walk up would never end
  while (link->name != from_link) {
    if (!link->parent_joint) fail(file, key + " = '" + to_link + "' is not below link '" + from_link + "'");
    if (!visited.insert(link->name).second)
      fail(file, key + " = '" + to_link + "': the URDF's joints above it form a loop (link '" + link->name +
                     "' is its own ancestor through joint '" + link->parent_joint->name + "')");
    joints.insert(joints.begin(), link->parent_joint);
    link = model.getLink(link->parent_joint->parent_link_name);
  }
  return joints;
}

bool isActuated(const urdf::Joint& joint) {
  return joint.type == urdf::Joint::REVOLUTE || joint.type == urdf::Joint::CONTINUOUS;
}

/// Composes a chain of fixed joints below the last actuated link; anything else is an error.
Eigen::Isometry3d fixedOffset(const urdf::ModelInterface& model, const std::string& file,
                              const std::string& key, const std::string& last_link, const std::string& link) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (const auto& joint : jointsBetween(model, file, key, last_link, link)) {
    if (joint->type != urdf::Joint::FIXED)
      fail(file, key + " = '" + link + "': joint '" + joint->name +
                     "' between it and the last arm joint is not fixed");
    T = T * toIsometry(joint->parent_to_joint_origin_transform);
  }
  return T;
}

/// The keys of a robot model file (data/robots/yumi.ini documents them).
const SettingsSchema& robotFileSchema() {
  static const SettingsSchema schema = [] {
    std::vector<KeySpec> keys = {declareKey("urdf", KeyKind::path).mandatory(),
                                 declareKey("base_link", KeyKind::text).mandatory(),
                                 choiceKey("camera_arm", {"left", "right"}).mandatory(),
                                 declareKey("body_collision", KeyKind::text),
                                 integerKey("response.latency_ticks", 0, 100),
                                 numberKey("response.lag_ms", 0, 500)};
    for (const std::string side : {"left", "right"})
      for (const KeySpec& k :
           {declareKey(side + ".tool0_link", KeyKind::text).mandatory(),
            declareKey(side + ".tcp_link", KeyKind::text).mandatory(),
            declareKey(side + ".camera_link", KeyKind::text), declareKey(side + ".occluders", KeyKind::text),
            declareKey(side + ".collision", KeyKind::text),
            numbersKey(side + ".acceleration_limits", kArmDof).mandatory()})
        keys.push_back(k);
    return SettingsSchema(std::move(keys));
  }();
  return schema;
}

/// One item of a shape list ("NAME LINK n1 n2 ...; ..."): its name, chain link and numbers.
struct ShapeItem {
  std::string name;
  int link = 0;
  std::vector<double> numbers;
  std::string where;  ///< file, key and the item's text, for messages
};

/// Splits a shape-list key into its items, each checked to be NAME LINK and `count` finite numbers (`format`
/// names them for the message), with LINK a chain joint 1..7 and no name twice.
std::vector<ShapeItem> parseShapeItems(const Settings& s, const std::string& key, int count,
                                       const std::string& format, bool with_link = true) {
  std::vector<ShapeItem> items;
  if (!s.has(key)) return items;
  std::stringstream all(s.text(key));
  for (std::string text; std::getline(all, text, ';');) {
    std::stringstream in(text);
    std::vector<std::string> tokens;
    for (std::string t; in >> t;)
      tokens.push_back(t);
    if (tokens.empty()) continue;
    ShapeItem item;
    item.where = s.where(key) + ": '" + text + "'";
    const size_t first = with_link ? 2 : 1;  // of the numbers
    if (tokens.size() != static_cast<size_t>(count) + first)
      throw ModelFileError(item.where + ": expected " + format);
    item.name = tokens[0];
    item.link = kBodyLink;
    if (with_link) {
      long link = 0;
      if (!parseCount(tokens[1], link) || link < 1 || link > kArmDof)
        throw ModelFileError(item.where + ": LINK '" + tokens[1] + "' must be a chain joint 1.." +
                             std::to_string(kArmDof));
      item.link = static_cast<int>(link) - 1;
    }
    for (int i = 0; i < count; ++i) {
      double v = 0;
      if (!parseFiniteNumber(tokens[first + i], v))
        throw ModelFileError(item.where + ": '" + tokens[first + i] + "' is no number");
      item.numbers.push_back(v);
    }
    for (const ShapeItem& other : items)
      if (other.name == item.name)
        throw ModelFileError(item.where + ": two shapes are named '" + item.name + "'");
    items.push_back(std::move(item));
  }
  return items;
}

/// A link's shapes lie within this distance of its frame (m): no link of an arm the size of a person's is
/// longer (a 10 m box was taken).
constexpr double kMaxShapeSize = 1.0;  // (the messages say "1 m")
/// Joint acceleration limits above this (rad/s^2) are no arm's (1e308 was taken): ABB's fastest axes reach
/// a few hundred.
constexpr double kMaxAcceleration = 1000.0;

/// The `occluders` key: "NAME LINK cx cy cz hx hy hz; ..." with LINK the chain joint 1..7 whose link
/// carries the box, centre and half sizes in that link's frame (m).
std::vector<LinkBox> parseLinkBoxes(const Settings& s, const std::string& key) {
  std::vector<LinkBox> boxes;
  for (const ShapeItem& item : parseShapeItems(s, key, 6, "NAME LINK cx cy cz hx hy hz")) {
    LinkBox b;
    b.name = item.name;
    b.link = item.link;
    b.centre = Eigen::Vector3d(item.numbers[0], item.numbers[1], item.numbers[2]);
    b.half = Eigen::Vector3d(item.numbers[3], item.numbers[4], item.numbers[5]);
    if ((b.half.array() <= 0).any() || (b.half.array() > kMaxShapeSize).any() ||
        (b.centre.array().abs() > kMaxShapeSize).any())
      throw ModelFileError(
          item.where +
          ": every half size must be in (0, 1] m, and the centre within 1 m of the link's frame");
    boxes.push_back(b);
  }
  if (boxes.size() > static_cast<size_t>(kMaxLinkBoxes))
    throw ModelFileError(s.where(key) + ": at most " + std::to_string(kMaxLinkBoxes) + " boxes");
  return boxes;
}

/// The `collision` key: "NAME LINK ax ay az bx by bz r; ..." (capsules: segment a-b in the link's frame, m,
/// and radius, m).
std::vector<CollisionCapsule> parseCapsules(const Settings& s, const std::string& key, bool body = false) {
  std::vector<CollisionCapsule> capsules;
  for (const ShapeItem& item : parseShapeItems(
           s, key, 7, body ? "NAME ax ay az bx by bz r" : "NAME LINK ax ay az bx by bz r", !body)) {
    CollisionCapsule c;
    c.name = item.name;
    c.link = item.link;
    c.a = Eigen::Vector3d(item.numbers[0], item.numbers[1], item.numbers[2]);
    c.b = Eigen::Vector3d(item.numbers[3], item.numbers[4], item.numbers[5]);
    c.radius = item.numbers[6];
    if (!(c.radius > 0) || c.radius > 0.5)
      throw ModelFileError(item.where + ": the radius must be in (0, 0.5] m");
    if ((c.a - c.b).norm() > kMaxShapeSize)
      throw ModelFileError(item.where + ": the segment is longer than 1 m");
    if (c.a.norm() > 2 * kMaxShapeSize || c.b.norm() > 2 * kMaxShapeSize)
      throw ModelFileError(item.where + ": the segment's ends must lie within 2 m of the frame");
    capsules.push_back(c);
  }
  const int most = body ? kMaxBodyCapsules : kMaxArmCapsules;
  if (capsules.size() > static_cast<size_t>(most))
    throw ModelFileError(s.where(key) + ": at most " + std::to_string(most) + " capsules");
  return capsules;
}

ArmDescription loadArm(const urdf::ModelInterface& model, const std::string& file, const Settings& s,
                       const std::string& base_link, ArmSide side) {
  const std::string section = toString(side);
  ArmDescription arm;
  arm.side = side;
  arm.tool0_link = s.text(section + ".tool0_link");
  arm.tcp_link = s.text(section + ".tcp_link");
  arm.camera_link = s.has(section + ".camera_link") ? s.text(section + ".camera_link") : "";
  arm.link_boxes = parseLinkBoxes(s, section + ".occluders");
  arm.capsules = parseCapsules(s, section + ".collision");

  const std::string tool0_key = section + ".tool0_link";
  const auto joints = jointsBetween(model, file, tool0_key, base_link, arm.tool0_link);
  int n = 0;
  Eigen::Isometry3d pending = Eigen::Isometry3d::Identity();
  std::string last_link;
  for (const auto& joint : joints) {
    if (joint->type == urdf::Joint::FIXED) {
      pending = pending * toIsometry(joint->parent_to_joint_origin_transform);
      continue;
    }
    if (!isActuated(*joint))
      fail(file, tool0_key + " = '" + arm.tool0_link + "': joint '" + joint->name +
                     "' is neither revolute, continuous nor fixed");
    if (n == kArmDof)
      fail(file, tool0_key + " = '" + arm.tool0_link + "': the chain from '" + base_link +
                     "' has more than " + std::to_string(kArmDof) + " actuated joints");
    arm.joint_names[n] = joint->name;
    arm.joint_origins[n] = pending * toIsometry(joint->parent_to_joint_origin_transform);
    const Eigen::Vector3d axis(joint->axis.x, joint->axis.y, joint->axis.z);
    if (axis.norm() < 1e-9) fail(file, "joint '" + joint->name + "' has a zero axis");
    arm.joint_axes[n] = axis.normalized();
    if (joint->type == urdf::Joint::CONTINUOUS) {
      arm.lower[n] = -INFINITY;
      arm.upper[n] = INFINITY;
    } else {
      if (!joint->limits) fail(file, "joint '" + joint->name + "' has no <limit>");
      arm.lower[n] = joint->limits->lower;
      arm.upper[n] = joint->limits->upper;
      if (!(arm.lower[n] < arm.upper[n]))
        fail(file, "joint '" + joint->name + "': lower limit " + std::to_string(arm.lower[n]) +
                       " is not below upper limit " + std::to_string(arm.upper[n]));
    }
    if (!joint->limits || !(joint->limits->velocity > 0))
      fail(file, "joint '" + joint->name + "' needs a positive velocity limit in its <limit>");
    arm.velocity[n] = joint->limits->velocity;
    pending = Eigen::Isometry3d::Identity();
    last_link = joint->child_link_name;
    ++n;
  }
  if (n != kArmDof)
    fail(file, tool0_key + " = '" + arm.tool0_link + "': the chain from '" + base_link + "' has " +
                   std::to_string(n) + " actuated joints, expected " + std::to_string(kArmDof));
  arm.lMtool0 = pending;
  arm.lMtcp = fixedOffset(model, file, section + ".tcp_link", last_link, arm.tcp_link);
  if (!arm.camera_link.empty())
    arm.lMc = fixedOffset(model, file, section + ".camera_link", last_link, arm.camera_link);

  const std::string acc_key = section + ".acceleration_limits";
  const std::vector<double> acceleration = robotFileSchema().numbers(s, acc_key);
  for (int i = 0; i < kArmDof; ++i) {
    arm.acceleration[i] = acceleration[i];
    if (!(arm.acceleration[i] > 0 && arm.acceleration[i] <= kMaxAcceleration))
      throw ModelFileError(s.where(acc_key) + ": every limit must be in (0, " +
                           std::to_string(static_cast<int>(kMaxAcceleration)) + "] rad/s^2");
  }
  return arm;
}

}  // namespace

RobotDescription loadRobotDescription(const std::string& model_file) {
  std::ifstream in(model_file);
  if (!in) fail(model_file, "cannot open the robot model file");

  Settings s;
  try {
    s.loadFile(model_file);
    robotFileSchema().check(s, model_file);
  } catch (const SettingsError& e) {
    throw ModelFileError(e.what());
  }

  RobotDescription d;
  d.model_file = model_file;
  d.urdf_file = s.path("urdf");
  d.base_link = s.text("base_link");
  d.camera_side = parseArmSide(s.text("camera_arm"));  // one of left, right: checked

  if (!std::filesystem::is_regular_file(d.urdf_file))
    fail(model_file, "urdf = '" + shortened(s.text("urdf")) + "': " + d.urdf_file + ": no such URDF file");
  const urdf::ModelInterfaceSharedPtr model = parseUrdf(d.urdf_file);
  // urdfdom links hold their children by shared_ptr: joints that form a loop (refused below) leave a
  // cycle that would never be freed (LeakSanitizer). The model is read here only, so the links let go of
  // their children when it is done with, whichever way this function ends.
  struct ReleaseChildren {
    urdf::ModelInterface& model;
    ~ReleaseChildren() {
      for (auto& [name, link] : model.links_)
        if (link) link->child_links.clear();
    }
  } release_children{*model};
  d.name = model->getName();
  if (!model->getLink(d.base_link))
    fail(model_file, "base_link = '" + d.base_link + "': no such link in " + d.urdf_file);
  for (ArmSide side : {ArmSide::left, ArmSide::right})
    d.arms[static_cast<int>(side)] = loadArm(*model, model_file, s, d.base_link, side);
  d.body_capsules = parseCapsules(s, "body_collision", /*body=*/true);
  const SettingsSchema& schema = robotFileSchema();
  if (s.has("response.latency_ticks"))
    d.response.latency_ticks = static_cast<int>(schema.integer(s, "response.latency_ticks"));
  if (s.has("response.lag_ms")) d.response.lag_s = schema.number(s, "response.lag_ms") * 1e-3;
  if (!d.arm(d.camera_side).lMc)
    fail(model_file, std::string("camera_arm = ") + toString(d.camera_side) + " but [" +
                         toString(d.camera_side) + "] camera_link is empty");
  return d;
}

std::string defaultRobotModelFile() {
  return (fs::path(dataDirectory()) / "robots" / "yumi.ini").string();
}

}  // namespace clearview
