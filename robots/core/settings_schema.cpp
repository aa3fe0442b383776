#include "core/settings_schema.h"

#include <set>
#include <sstream>
#include <stdexcept>

namespace clearview {

KeySpec KeySpec::mandatory() const {
  KeySpec k = *this;
  k.required = true;
  return k;
}

KeySpec KeySpec::defaultsTo(std::string value) const {
  KeySpec k = *this;
  k.default_value = std::move(value);
  return k;
}

KeySpec KeySpec::help(std::string text) const {
  KeySpec k = *this;
  k.doc = std::move(text);
  return k;
}

KeySpec declareKey(std::string key, KeyKind kind) {
  KeySpec k;
  k.key = std::move(key);
  k.kind = kind;
  return k;
}

KeySpec numberKey(std::string key, double lo, double hi) {
  KeySpec k = declareKey(std::move(key), KeyKind::number);
  k.lo = lo;
  k.hi = hi;
  return k;
}

KeySpec integerKey(std::string key, double lo, double hi) {
  KeySpec k = numberKey(std::move(key), lo, hi);
  k.kind = KeyKind::integer;
  return k;
}

KeySpec choiceKey(std::string key, std::vector<std::string> choices) {
  KeySpec k = declareKey(std::move(key), KeyKind::choice);
  k.choices = std::move(choices);
  return k;
}

KeySpec numbersKey(std::string key, size_t count) {
  KeySpec k = declareKey(std::move(key), KeyKind::numbers);
  k.count = count;
  return k;
}

std::string describe(const KeySpec& spec) {
  std::ostringstream o;
  switch (spec.kind) {
    case KeyKind::number:
    case KeyKind::integer:
      o << (spec.kind == KeyKind::number ? "number" : "whole number");
      if (std::isfinite(spec.lo) || std::isfinite(spec.hi)) o << " in [" << spec.lo << ", " << spec.hi << "]";
      break;
    case KeyKind::text:
      o << "text";
      break;
    case KeyKind::choice:
      o << "one of ";
      for (size_t i = 0; i < spec.choices.size(); ++i)
        o << (i ? " | " : "") << spec.choices[i];
      break;
    case KeyKind::path:
      o << "path (relative to the file that sets it)";
      break;
    case KeyKind::vector2:
      o << "2 numbers";
      break;
    case KeyKind::vector3:
      o << "3 numbers";
      break;
    case KeyKind::numbers:
      o << spec.count << " numbers";
      break;
    case KeyKind::points:
      o << "points \"x y z; x y z; ...\"";
      break;
  }
  return o.str();
}

SettingsSchema::SettingsSchema(std::vector<KeySpec> keys) : keys_(std::move(keys)) {
  for (size_t i = 0; i < keys_.size(); ++i) {
    const KeySpec& k = keys_[i];
    if (!index_.emplace(k.key, i).second)
      throw std::logic_error("settings schema: key '" + k.key + "' declared twice");
    if (k.kind == KeyKind::integer && !(std::isfinite(k.lo) && std::isfinite(k.hi)))
      throw std::logic_error("settings schema: whole-number key '" + k.key + "' needs a finite range");
  }
}

const KeySpec& SettingsSchema::spec(const std::string& key) const {
  const auto it = index_.find(key);
  if (it == index_.end()) throw std::logic_error("settings schema: key '" + key + "' is not declared");
  return keys_[it->second];
}

const KeySpec& SettingsSchema::spec(const std::string& key, KeyKind kind) const {
  const KeySpec& s = spec(key);
  if (s.kind != kind) throw std::logic_error("settings schema: key '" + key + "' read as another kind");
  return s;
}

void SettingsSchema::checkValue(const Settings& s, const KeySpec& spec) const {
  const std::string& k = spec.key;
  switch (spec.kind) {
    case KeyKind::number:
      s.number(k, spec.lo, spec.hi);
      break;
    case KeyKind::integer:
      s.integer(k, static_cast<long>(spec.lo), static_cast<long>(spec.hi));
      break;
    case KeyKind::text:
    case KeyKind::path:
      s.text(k);
      break;
    case KeyKind::choice:
      s.choice(k, spec.choices);
      break;
    case KeyKind::vector2:
      s.vector2(k);
      break;
    case KeyKind::vector3:
      s.vector3(k);
      break;
    case KeyKind::numbers:
      s.numbers(k, spec.count);
      break;
    case KeyKind::points:
      s.points(k);
      break;
  }
}

void SettingsSchema::checkValues(const Settings& s) const {
  std::set<std::string> known;
  for (const KeySpec& spec : keys_)
    known.insert(spec.key);
  s.rejectUnknown(known);
  for (const KeySpec& spec : keys_)
    if (s.has(spec.key)) checkValue(s, spec);
}

void SettingsSchema::applyDefaults(Settings& s) const {
  for (const KeySpec& spec : keys_)
    if (!spec.default_value.empty() && !s.has(spec.key)) s.set(spec.key, spec.default_value, "default");
}

void SettingsSchema::check(const Settings& s, const std::string& where_missing) const {
  checkValues(s);
  for (const KeySpec& spec : keys_)
    if (spec.required && !s.has(spec.key))
      throw SettingsError((where_missing.empty() ? "" : where_missing + ": ") + "missing key '" + spec.key +
                          "' (" + describe(spec) + ")");
}

double SettingsSchema::number(const Settings& s, const std::string& key) const {
  const KeySpec& k = spec(key, KeyKind::number);
  return s.number(key, k.lo, k.hi);
}

long SettingsSchema::integer(const Settings& s, const std::string& key) const {
  const KeySpec& k = spec(key, KeyKind::integer);
  return s.integer(key, static_cast<long>(k.lo), static_cast<long>(k.hi));
}

std::string SettingsSchema::choice(const Settings& s, const std::string& key) const {
  return s.choice(key, spec(key, KeyKind::choice).choices);
}

std::vector<double> SettingsSchema::numbers(const Settings& s, const std::string& key) const {
  return s.numbers(key, spec(key, KeyKind::numbers).count);
}

}  // namespace clearview
