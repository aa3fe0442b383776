#include "tracking/scene.h"

#include "tracking/apriltag_family.h"

#include "core/observation.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <set>

namespace clearview {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

/// A value as a message quotes it: nested arrays and objects beyond kQuoteDepth as [...] and {...}, and
/// the text cut at kQuoteLength characters. json::dump() recurses once per level (a file nested 60 000
/// deep overflowed the stack) and quotes a value of any size whole.
constexpr int kQuoteDepth = 3;
constexpr size_t kQuoteLength = 80;
void quoteInto(const json& v, int depth, std::string& out) {
  if (out.size() > kQuoteLength) return;
  if (v.is_array() || v.is_object()) {
    const bool array = v.is_array();
    if (depth >= kQuoteDepth && !v.empty()) {
      out += array ? "[...]" : "{...}";
      return;
    }
    out += array ? '[' : '{';
    bool first = true;
    for (auto it = v.begin(); it != v.end() && out.size() <= kQuoteLength; ++it) {
      if (!first) out += ',';
      first = false;
      if (!array) out += json(it.key()).dump() + ':';
      quoteInto(*it, depth + 1, out);
    }
    out += array ? ']' : '}';
    return;
  }
  if (v.is_string() && v.get_ref<const std::string&>().size() > kQuoteLength)
    out += json(v.get_ref<const std::string&>().substr(0, kQuoteLength)).dump();
  else
    out += v.dump();
}
std::string quote(const json& v) {
  std::string out;
  quoteInto(v, 0, out);
  if (out.size() > kQuoteLength) out = out.substr(0, kQuoteLength) + "...";
  return out;
}

/// Error messages name the file, the key as a JSON path and the value (quote()).
[[noreturn]] void fail(const std::string& file, const std::string& key, const json* value,
                       const std::string& why) {
  std::string msg = file + ": " + key;
  if (value) msg += " = " + quote(*value);
  throw SceneError(msg + ": " + why);
}

void checkKeys(const std::string& file, const std::string& where, const json& j,
               const std::set<std::string>& allowed) {
  if (!j.is_object()) fail(file, where, &j, "expected an object {...}");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!allowed.count(it.key()))
      fail(file, where + "." + it.key(), nullptr, "unknown key (see docs/scenes.md)");
}

double number(const std::string& file, const std::string& key, const json& v) {
  if (!v.is_number()) fail(file, key, &v, "expected a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(file, key, &v, "expected a finite number");
  return d;
}

template <int N>
Eigen::Matrix<double, N, 1> vector(const std::string& file, const std::string& key, const json& v) {
  if (!v.is_array() || v.size() != N)
    fail(file, key, &v, "expected an array of " + std::to_string(N) + " numbers");
  Eigen::Matrix<double, N, 1> out;
  for (int i = 0; i < N; ++i)
    out[i] = number(file, key + "[" + std::to_string(i) + "]", v[i]);
  return out;
}

/// [tx, ty, tz, θux, θuy, θuz] (m, rad): ViSP's vpPoseVector convention.
Eigen::Isometry3d pose(const std::string& file, const std::string& key, const json& v) {
  const Eigen::Matrix<double, 6, 1> p = vector<6>(file, key, v);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = p.head<3>();
  const Eigen::Vector3d tu = p.tail<3>();
  if (tu.norm() > 1e-12) T.linear() = Eigen::AngleAxisd(tu.norm(), tu.normalized()).toRotationMatrix();
  return T;
}

Eigen::Vector3d faceCentre(const CaoModel& m, int f) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int i : m.faces[f])
    c += m.points[i];
  return c / static_cast<double>(m.faces[f].size());
}

/// The face the tag lies flat on and inside of, or -1.
int faceOfTag(const CaoModel& m, const SceneTag& tag) {
  const Eigen::Vector3d z = tag.oMt.linear().col(2);
  const auto corners = tag.corners();
  for (size_t f = 0; f < m.faces.size(); ++f) {
    const Eigen::Vector3d& n = m.normals[f];
    if (z.dot(n) < 1 - 1e-6) continue;  // the tag's z is the face's outward normal
    if (std::abs(n.dot(tag.oMt.translation() - m.points[m.faces[f][0]])) > 1e-6) continue;
    bool inside = true;
    const auto& idx = m.faces[f];
    for (size_t e = 0; e < idx.size() && inside; ++e) {
      const Eigen::Vector3d& a = m.points[idx[e]];
      const Eigen::Vector3d& b = m.points[idx[(e + 1) % idx.size()]];
      for (const Eigen::Vector3d& c : corners)
        if ((b - a).cross(c - a).dot(n) < -1e-9) inside = false;  // ccw seen from outside
    }
    if (inside) return static_cast<int>(f);
  }
  return -1;
}

ObjectRole parseRole(const std::string& file, const std::string& key, const json& v) {
  if (v == "goal") return ObjectRole::goal;
  if (v == "occluder") return ObjectRole::occluder;
  if (v == "tool") return ObjectRole::tool;
  if (v == "other") return ObjectRole::other;
  fail(file, key, &v, "expected goal, occluder, tool or other");
}

}  // namespace

const char* toString(ObjectRole role) {
  switch (role) {
    case ObjectRole::goal:
      return "goal";
    case ObjectRole::occluder:
      return "occluder";
    case ObjectRole::tool:
      return "tool";
    case ObjectRole::other:
      return "other";
  }
  return "?";
}

std::array<Eigen::Vector3d, 4> SceneTag::corners() const {
  // vpDetectorAprilTag::getTagsPoints3D's order: (-s/2, -s/2), (s/2, -s/2), (s/2, s/2), (-s/2, s/2).
  const double h = size / 2;
  return {oMt * Eigen::Vector3d(-h, -h, 0), oMt * Eigen::Vector3d(h, -h, 0), oMt * Eigen::Vector3d(h, h, 0),
          oMt * Eigen::Vector3d(-h, h, 0)};
}

const SceneObject* Scene::find(ObjectRole role) const {
  for (const SceneObject& o : objects)
    if (o.role == role) return &o;
  return nullptr;
}

std::vector<const SceneObject*> Scene::occluders() const {
  std::vector<const SceneObject*> out;
  for (const SceneObject& o : objects)
    if (o.role == ObjectRole::occluder) out.push_back(&o);
  return out;
}

Scene loadScene(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw SceneError(file + ": cannot open the scene file");
  json root;
  try {
    root = json::parse(in, nullptr, true, /*ignore_comments=*/true);
  } catch (const json::exception& e) {  // parse errors, and numbers out of range (1e999)
    throw SceneError(file + ": not valid JSON: " + e.what());
  }
  Scene scene;
  scene.file = file;
  checkKeys(file, "(top level)", root, {"family", "objects"});
  if (root.contains("family")) {
    const json& f = root["family"];
    if (f != "36h11" && f != "25h9" && f != "16h5" && f != "circle21h7")
      fail(file, "family", &f, "expected 36h11, 25h9, 16h5 or circle21h7 (ViSP 3.5's families)");
    scene.family = f.get<std::string>();
  }
  const int codes = TagFamily(scene.family).codes();
  if (!root.contains("objects") || !root["objects"].is_array() || root["objects"].empty())
    fail(file, "objects", root.contains("objects") ? &root["objects"] : nullptr,
         "expected a non-empty array of objects");
  std::set<int> ids;
  std::set<std::string> names;
  const fs::path dir = fs::path(file).parent_path();
  for (size_t i = 0; i < root["objects"].size(); ++i) {
    const json& jo = root["objects"][i];
    const std::string key = "objects[" + std::to_string(i) + "]";
    checkKeys(file, key, jo, {"name", "role", "model", "scale", "goal_face", "mount", "tags"});
    SceneObject o;
    if (!jo.contains("name") || !jo["name"].is_string() || jo["name"].get<std::string>().empty())
      fail(file, key + ".name", jo.contains("name") ? &jo["name"] : nullptr, "expected a non-empty name");
    o.name = jo["name"];
    if (!names.insert(o.name).second) fail(file, key + ".name", &jo["name"], "two objects have this name");
    if (!jo.contains("role")) fail(file, key + ".role", nullptr, "missing (goal, occluder, tool or other)");
    o.role = parseRole(file, key + ".role", jo["role"]);
    if (o.role == ObjectRole::occluder) {
      if (scene.occluders().size() == static_cast<size_t>(kMaxOccluders))
        fail(file, key + ".role", &jo["role"], "more than " + std::to_string(kMaxOccluders) + " occluders");
    } else if (o.role != ObjectRole::other) {
      for (const SceneObject& other : scene.objects)
        if (other.role == o.role) fail(file, key + ".role", &jo["role"], "a second object with this role");
    }
    if (!jo.contains("model") || !jo["model"].is_string())
      fail(file, key + ".model", jo.contains("model") ? &jo["model"] : nullptr, "expected a .cao file path");
    const fs::path model = fs::path(jo["model"].get<std::string>());
    o.model_file = (model.is_absolute() ? model : dir / model).lexically_normal().string();
    try {
      o.model = loadCaoModel(o.model_file);
    } catch (const CaoModelError& e) {
      fail(file, key + ".model", &jo["model"], e.what());
    }
    if (jo.contains("scale")) {
      o.scale = vector<3>(file, key + ".scale", jo["scale"]);
      if ((o.scale.array() <= 0).any())
        fail(file, key + ".scale", &jo["scale"], "every scale must be positive");
    }
    for (Eigen::Vector3d& p : o.model.points)
      p = o.scale.cwiseProduct(p);
    for (Eigen::Vector3d& n : o.model.normals)  // normals transform with the inverse scale
      n = n.cwiseQuotient(o.scale).normalized();

    if (jo.contains("goal_face")) {
      const json& g = jo["goal_face"];
      if (!g.is_number_unsigned() || g.get<std::uint64_t>() >= o.model.faces.size())
        fail(file, key + ".goal_face", &g,
             "expected a face index of the model, 0.." + std::to_string(o.model.faces.size() - 1));
      o.goal_face = g;
    } else {
      double best = -2;
      for (size_t f = 0; f < o.model.faces.size(); ++f)
        if (o.model.normals[f].z() > best) {
          best = o.model.normals[f].z();
          o.goal_face = static_cast<int>(f);
        }
    }
    if (o.role == ObjectRole::tool) {
      if (!jo.contains("mount"))
        fail(file, key + ".mount", nullptr,
             "a tool marker needs its pose in the tool arm's TCP frame [tx, ty, tz, θux, θuy, θuz]");
      o.tcpMo = pose(file, key + ".mount", jo["mount"]);
    } else if (jo.contains("mount")) {
      fail(file, key + ".mount", &jo["mount"], "only a tool marker (role tool) is mounted on the TCP");
    }

    if (!jo.contains("tags") || !jo["tags"].is_array() || jo["tags"].empty())
      fail(file, key + ".tags", jo.contains("tags") ? &jo["tags"] : nullptr,
           "expected a non-empty array of tags");
    for (size_t t = 0; t < jo["tags"].size(); ++t) {
      const json& jt = jo["tags"][t];
      const std::string tkey = key + ".tags[" + std::to_string(t) + "]";
      checkKeys(file, tkey, jt, {"id", "size", "face", "offset", "pose"});
      SceneTag tag;
      if (!jt.contains("id") || !jt["id"].is_number_unsigned() ||
          jt["id"].get<std::uint64_t>() >= static_cast<std::uint64_t>(codes))
        fail(file, tkey + ".id", jt.contains("id") ? &jt["id"] : nullptr,
             "expected a tag id of family " + scene.family + ", 0.." + std::to_string(codes - 1));
      tag.id = jt["id"].get<int>();
      if (!ids.insert(tag.id).second) fail(file, tkey + ".id", &jt["id"], "this tag id is used twice");
      if (!jt.contains("size")) fail(file, tkey + ".size", nullptr, "missing (m)");
      tag.size = number(file, tkey + ".size", jt["size"]);
      if (!(tag.size > 0)) fail(file, tkey + ".size", &jt["size"], "must be positive (m)");
      if (jt.contains("face") == jt.contains("pose"))
        fail(file, tkey, nullptr, "give either face (centred on that face) or pose, not both");
      if (jt.contains("face")) {
        const json& f = jt["face"];
        if (!f.is_number_unsigned() || f.get<std::uint64_t>() >= o.model.faces.size())
          fail(file, tkey + ".face", &f,
               "expected a face index of the model, 0.." + std::to_string(o.model.faces.size() - 1));
        const int fi = f;
        // Centred on the face, z out of it, x along the face's first edge.
        const Eigen::Vector3d z = o.model.normals[fi];
        const auto& idx = o.model.faces[fi];
        Eigen::Vector3d x = o.model.points[idx[1]] - o.model.points[idx[0]];
        x = (x - x.dot(z) * z).normalized();
        tag.oMt.linear().col(0) = x;
        tag.oMt.linear().col(1) = z.cross(x);
        tag.oMt.linear().col(2) = z;
        tag.oMt.translation() = faceCentre(o.model, fi);
        if (jt.contains("offset")) {  // from the face's centre along the tag's x and y
          const Eigen::Vector2d d = vector<2>(file, tkey + ".offset", jt["offset"]);
          tag.oMt.translation() += d.x() * tag.oMt.linear().col(0) + d.y() * tag.oMt.linear().col(1);
        }
      } else {
        if (jt.contains("offset"))
          fail(file, tkey + ".offset", &jt["offset"], "only with face, not with pose");
        tag.oMt = pose(file, tkey + ".pose", jt["pose"]);
      }
      tag.face = faceOfTag(o.model, tag);
      if (tag.face < 0)
        fail(file, tkey, nullptr,
             "the tag does not lie flat inside a face of " + o.model_file +
                 " (scaled): its z axis must be the face's outward normal and its corners lie within it");
      o.tags.push_back(tag);
    }
    scene.objects.push_back(std::move(o));
  }
  return scene;
}

}  // namespace clearview
