#pragma once
/// \file settings.h
/// Layered key = value settings from INI files (Boost.Program_options syntax, [section] prefixes keys) and
/// command-line `--set key=value` overrides. Every error names the file (or "--set"), the key and the value.

#include <Eigen/Core>

#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace clearview {

/// A setting that cannot be used; what() names where it came from, the key and the value.
class SettingsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A value as messages quote it: its first 80 characters and its length when longer (a 50 MB value was
/// echoed whole).
std::string shortened(const std::string& value);

/// Throws SettingsError when two of the command line's `--set key=value` name one key (the last won
/// silently, where a file that sets a key twice is refused).
void rejectRepeatedSets(const std::vector<std::string>& assignments);

class Settings {
 public:
  /// Reads an INI file; its keys override those already present. Throws SettingsError if it cannot be read
  /// or sets a key twice.
  void loadFile(const std::string& file);
  /// Applies "key=value" (from --set); overrides everything loaded so far.
  void set(const std::string& assignment);
  /// Sets one key from `source` (e.g. "command line"), which messages name; overrides what was there.
  void set(const std::string& key, const std::string& value, const std::string& source);

  bool has(const std::string& key) const { return entries_.count(key) != 0; }
  /// Every key set, in order.
  std::vector<std::string> keys() const;
  /// Throws SettingsError for any key not in `known`, naming it and where it came from.
  void rejectUnknown(const std::set<std::string>& known) const;

  std::string text(const std::string& key) const;
  double number(const std::string& key) const;
  /// A number that must lie in [lo, hi].
  double number(const std::string& key, double lo, double hi) const;
  long integer(const std::string& key, long lo, long hi) const;
  bool boolean(const std::string& key) const;
  Eigen::Vector2d vector2(const std::string& key) const;
  Eigen::Vector3d vector3(const std::string& key) const;
  /// Numbers separated by spaces, as many as there are (at least one).
  std::vector<double> numberList(const std::string& key) const;
  /// A fixed number of numbers separated by spaces.
  std::vector<double> numbers(const std::string& key, size_t count) const;
  /// "x y z; x y z; ..." (at least one point).
  std::vector<Eigen::Vector3d> points(const std::string& key) const;
  /// One of `choices`.
  std::string choice(const std::string& key, const std::vector<std::string>& choices) const;
  /// A path, resolved relative to the folder of the file that set it (as given when set by --set, the
  /// command line or a default).
  std::string path(const std::string& key) const;

  /// "file: key = 'value'" for messages.
  std::string where(const std::string& key) const;

 private:
  struct Entry {
    std::string value;
    std::string source;  ///< file path, or "--set"
  };
  const Entry& entry(const std::string& key) const;
  [[noreturn]] void fail(const std::string& key, const std::string& why) const;
  std::vector<double> parseNumbers(const std::string& key, const std::string& text) const;

  std::map<std::string, Entry> entries_;
  std::vector<std::string> files_;  ///< loaded, in order (a missing key's message names them)
};

}  // namespace clearview
