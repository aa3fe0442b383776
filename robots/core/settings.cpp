#include "core/settings.h"

#include "core/number_parsing.h"

#include <boost/program_options.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>

namespace clearview {

namespace po = boost::program_options;

void Settings::loadFile(const std::string& file) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec))
    throw SettingsError(file + ": is a directory, not a settings file");
  std::ifstream in(file);
  if (!in) throw SettingsError(file + ": cannot open the settings file");
  files_.push_back(file);
  po::options_description none;
  po::parsed_options parsed(&none);
  try {
    parsed = po::parse_config_file(in, none, true);
  } catch (const po::error& e) {
    throw SettingsError(file + ": " + e.what());
  }
  std::map<std::string, std::string> in_this_file;
  for (const po::option& o : parsed.options) {
    std::string value = o.value.empty() ? "" : o.value.front();
    // Allow quoting a value ("x y z; x y z").
    if (value.size() >= 2 && value.front() == '"' && value.back() == '"')
      value = value.substr(1, value.size() - 2);
    if (value.find('\0') != std::string::npos || o.string_key.find('\0') != std::string::npos)
      throw SettingsError(file + ": " + shortened(o.string_key) +
                          ": the line holds a NUL byte (not a text file?)");
    // Twice in one file is a slip (an edit that left the old line behind): which one was meant is unknown.
    if (const auto [it, fresh] = in_this_file.emplace(o.string_key, value); !fresh)
      throw SettingsError(file + ": " + o.string_key + " is set twice in this file ('" +
                          shortened(it->second) + "', then '" + shortened(value) + "')");
    entries_[o.string_key] = {value, file};
  }
}

std::string shortened(const std::string& value) {
  constexpr size_t kQuoted = 80;
  if (value.size() <= kQuoted) return value;
  return value.substr(0, kQuoted) + "... (" + std::to_string(value.size()) + " characters)";
}

namespace {
/// "key=value" split and trimmed; throws for anything else.
std::pair<std::string, std::string> splitAssignment(const std::string& assignment) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw SettingsError("--set '" + assignment + "': expected key=value");
  std::string key = assignment.substr(0, eq), value = assignment.substr(eq + 1);
  auto trim = [](std::string& s) {
    s.erase(0, s.find_first_not_of(" \t"));
    s.erase(s.find_last_not_of(" \t") + 1);
  };
  trim(key);
  trim(value);
  return {key, value};
}
}  // namespace

void rejectRepeatedSets(const std::vector<std::string>& assignments) {
  std::map<std::string, std::string> seen;
  for (const std::string& a : assignments) {
    const auto [key, value] = splitAssignment(a);
    if (const auto [it, fresh] = seen.emplace(key, value); !fresh)
      throw SettingsError("--set " + key + " is given twice ('" + it->second + "', then '" + value +
                          "'): which one is meant is unknown");
  }
}

void Settings::set(const std::string& assignment) {
  const auto [key, value] = splitAssignment(assignment);
  entries_[key] = {value, "--set"};
}

void Settings::set(const std::string& key, const std::string& value, const std::string& source) {
  entries_[key] = {value, source};
}

std::vector<std::string> Settings::keys() const {
  std::vector<std::string> out;
  for (const auto& [key, e] : entries_)
    out.push_back(key);
  return out;
}

void Settings::rejectUnknown(const std::set<std::string>& known) const {
  for (const auto& [key, e] : entries_)
    if (!known.count(key))
      throw SettingsError(e.source + ": unknown key '" + shortened(key) + "' (value '" + shortened(e.value) +
                          "')");
}

const Settings::Entry& Settings::entry(const std::string& key) const {
  const auto it = entries_.find(key);
  if (it == entries_.end()) {
    std::string where;
    for (const std::string& f : files_)
      where += (where.empty() ? "" : ", ") + f;
    throw SettingsError("missing key '" + key + "'" +
                        (where.empty() ? std::string() : " (set in none of " + where + ")"));
  }
  return it->second;
}

std::string Settings::where(const std::string& key) const {
  const Entry& e = entry(key);
  return e.source + ": " + key + " = '" + shortened(e.value) + "'";
}

void Settings::fail(const std::string& key, const std::string& why) const {
  throw SettingsError(where(key) + ": " + why);
}

std::string Settings::text(const std::string& key) const {
  return entry(key).value;
}

std::vector<double> Settings::parseNumbers(const std::string& key, const std::string& text) const {
  std::istringstream in(text);
  std::vector<double> out;
  std::string token;
  while (in >> token) {
    double v = 0;
    if (!parseFiniteNumber(token, v)) fail(key, "'" + token + "' is not a number");
    out.push_back(v);
  }
  return out;
}

double Settings::number(const std::string& key) const {
  const std::vector<double> v = parseNumbers(key, text(key));
  if (v.size() != 1) fail(key, "expected one number");
  return v[0];
}

double Settings::number(const std::string& key, double lo, double hi) const {
  const double v = number(key);
  if (v < lo || v > hi) {
    std::ostringstream range;
    range << "must lie in [" << lo << ", " << hi << "]";
    fail(key, range.str());
  }
  return v;
}

long Settings::integer(const std::string& key, long lo, long hi) const {
  const double v = number(key);
  if (v != std::floor(v)) fail(key, "expected a whole number");
  if (v < lo || v > hi) fail(key, "must lie in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return static_cast<long>(v);
}

bool Settings::boolean(const std::string& key) const {
  const std::string v = text(key);
  if (v == "true" || v == "1" || v == "yes" || v == "on") return true;
  if (v == "false" || v == "0" || v == "no" || v == "off") return false;
  fail(key, "expected true or false");
}

std::vector<double> Settings::numberList(const std::string& key) const {
  std::vector<double> v = parseNumbers(key, text(key));
  if (v.empty()) fail(key, "expected a number");
  return v;
}

std::vector<double> Settings::numbers(const std::string& key, size_t count) const {
  const std::vector<double> v = parseNumbers(key, text(key));
  if (v.size() != count)
    fail(key, "expected " + std::to_string(count) + " numbers, got " + std::to_string(v.size()));
  return v;
}

Eigen::Vector2d Settings::vector2(const std::string& key) const {
  const auto v = numbers(key, 2);
  return {v[0], v[1]};
}

Eigen::Vector3d Settings::vector3(const std::string& key) const {
  const auto v = numbers(key, 3);
  return {v[0], v[1], v[2]};
}

std::vector<Eigen::Vector3d> Settings::points(const std::string& key) const {
  std::vector<Eigen::Vector3d> out;
  std::stringstream all(text(key));
  std::string part;
  while (std::getline(all, part, ';')) {
    if (part.find_first_not_of(" \t") == std::string::npos) continue;
    const std::vector<double> v = parseNumbers(key, part);
    if (v.size() != 3) fail(key, "point '" + part + "' needs 3 numbers (x y z)");
    out.emplace_back(v[0], v[1], v[2]);
  }
  if (out.empty()) fail(key, "expected at least one point \"x y z; x y z; ...\"");
  return out;
}

std::string Settings::choice(const std::string& key, const std::vector<std::string>& choices) const {
  const std::string v = text(key);
  if (std::find(choices.begin(), choices.end(), v) != choices.end()) return v;
  std::string list;
  for (const auto& c : choices)
    list += (list.empty() ? "" : " | ") + c;
  fail(key, "expected one of " + list);
}

std::string Settings::path(const std::string& key) const {
  const Entry& e = entry(key);
  namespace fs = std::filesystem;
  const fs::path p(e.value);
  const bool from_file = e.source != "--set" && e.source != "command line" && e.source != "default";
  if (p.is_absolute() || !from_file) return p.string();
  return (fs::path(e.source).parent_path() / p).lexically_normal().string();
}

}  // namespace clearview
