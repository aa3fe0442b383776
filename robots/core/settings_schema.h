#pragma once
/// \file settings_schema.h
/// The keys of a scenario (its own, and the controller's `controller.*` parameters), each declared once
/// with its kind, its range or choices and whether it is required. Scenario files, the controller defaults
/// and `--set` all go through it: SettingsSchema::check() refuses an unknown key, a missing required one
/// and any value of the wrong kind or out of range (naming the file, key and value) before anything is
/// read, and the typed reads take the range from the declaration, so that no range is written twice.
/// docs/scenarios.md and data/controller/default.ini are checked against it by a test.

#include "core/settings.h"

#include <cmath>
#include <map>
#include <string>
#include <vector>

namespace clearview {

enum class KeyKind { number, integer, text, choice, path, vector3, numbers, points, vector2 };

struct KeySpec {
  // Declarations read as one line each, e.g. numberKey("duration", 0.01, 3600).mandatory().
  KeySpec mandatory() const;
  KeySpec defaultsTo(std::string value) const;
  KeySpec help(std::string text) const;

  std::string key;
  KeyKind kind = KeyKind::number;
  double lo = -HUGE_VAL, hi = HUGE_VAL;  ///< number, integer: the admissible range
  std::vector<std::string> choices;      ///< choice: the admissible values
  size_t count = 0;                      ///< numbers: how many
  bool required = false;                 ///< must be set (by the scenario, the controller defaults or --set)
  std::string default_value;             ///< applyDefaults() sets it when the key is not set (empty: none)
  std::string doc;  ///< one line for help texts (the scenario keys: docs/scenarios.md instead)
};

/// A key of kind text, path, vector2, vector3 or points.
KeySpec declareKey(std::string key, KeyKind kind);
/// A number or a whole number in [lo, hi].
KeySpec numberKey(std::string key, double lo, double hi);
KeySpec integerKey(std::string key, double lo, double hi);
/// One of `choices`.
KeySpec choiceKey(std::string key, std::vector<std::string> choices);
/// `count` numbers separated by spaces.
KeySpec numbersKey(std::string key, size_t count);

/// "number in [lo, hi]", "one of a | b", ...: the kind of value a key takes, for messages and listings.
std::string describe(const KeySpec& spec);

class SettingsSchema {
 public:
  explicit SettingsSchema(std::vector<KeySpec> keys);

  const std::vector<KeySpec>& keys() const { return keys_; }
  bool declares(const std::string& key) const { return index_.count(key) != 0; }
  /// The declaration of `key`; throws std::logic_error for an undeclared one (a reader's bug).
  const KeySpec& spec(const std::string& key) const;

  /// Throws SettingsError for an unknown key, a missing required one, or a value of the wrong kind or
  /// out of its range, naming where it was set, the key and the value. A missing key's message starts with
  /// `where_missing` when given (e.g. the file that should hold it).
  void check(const Settings& settings, const std::string& where_missing = "") const;
  /// The same without the required keys (a file that holds only part of the keys, e.g. the defaults).
  void checkValues(const Settings& settings) const;
  /// Sets every key that has a default and is not set yet (their source: "default").
  void applyDefaults(Settings& settings) const;

  // Reads by the declaration (its range, choices or count); the key must be declared with that kind.
  double number(const Settings& s, const std::string& key) const;
  long integer(const Settings& s, const std::string& key) const;
  std::string choice(const Settings& s, const std::string& key) const;
  std::vector<double> numbers(const Settings& s, const std::string& key) const;

 private:
  const KeySpec& spec(const std::string& key, KeyKind kind) const;
  void checkValue(const Settings& s, const KeySpec& spec) const;

  std::vector<KeySpec> keys_;
  std::map<std::string, size_t> index_;
};

}  // namespace clearview
