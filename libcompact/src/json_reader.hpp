// SPDX-License-Identifier: GPL-3.0-or-later
// Reading app-level JSON input (mixtures) with messages that name the file and the JSON pointer of the bad
// field, and that reject unknown keys (a typo in a key is a bug in the input, not a default).
#pragma once

#include "clumpkit/compact/error.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <set>
#include <string>
#include <vector>

namespace clumpkit::compact {

class JsonReader {
 public:
  JsonReader(const nlohmann::json& value, std::string file, std::string pointer = "")
      : value_(value), file_(std::move(file)), pointer_(std::move(pointer)) {}

  const nlohmann::json& value() const { return value_; }
  const std::string& pointer() const { return pointer_; }
  bool has(const std::string& key) const {
    used_.insert(key);
    return value_.is_object() && value_.contains(key);
  }
  JsonReader child(const std::string& key) const {
    used_.insert(key);
    if (!value_.is_object() || !value_.contains(key)) fail(key, "is required");
    return JsonReader(value_.at(key), file_, pointer_ + "/" + key);
  }
  JsonReader object(const std::string& key) const {
    JsonReader c = child(key);
    if (!c.value_.is_object()) c.fail("", "must be an object");
    return c;
  }
  double number(const std::string& key) const {
    JsonReader c = child(key);
    if (!c.value_.is_number()) c.fail("", "must be a number");
    return c.value_.get<double>();
  }
  double number(const std::string& key, double fallback) const { return has(key) ? number(key) : fallback; }
  double positive(const std::string& key, double fallback) const {
    const double v = number(key, fallback);
    if (!(v > 0.0)) fail(key, "must be a positive number");
    return v;
  }
  /// A whole number >= `least`: counts (gyrations, load steps, spheres) that a fraction would truncate.
  int wholeNumber(const std::string& key, int fallback, int least = 1) const {
    const double v = number(key, fallback);
    if (!(v >= least && v <= 1e9 && v == std::floor(v)))
      fail(key, "must be a whole number >= " + std::to_string(least));
    return static_cast<int>(v);
  }
  std::string string(const std::string& key) const {
    JsonReader c = child(key);
    if (!c.value_.is_string()) c.fail("", "must be a string");
    return c.value_.get<std::string>();
  }
  std::string string(const std::string& key, const std::string& fallback) const {
    return has(key) ? string(key) : fallback;
  }
  bool boolean(const std::string& key, bool fallback) const {
    if (!has(key)) return fallback;
    JsonReader c = child(key);
    if (!c.value_.is_boolean()) c.fail("", "must be true or false");
    return c.value_.get<bool>();
  }
  std::vector<double> numbers(const std::string& key) const {
    JsonReader c = child(key);
    if (!c.value_.is_array()) c.fail("", "must be an array of numbers");
    std::vector<double> out;
    for (size_t i = 0; i < c.value_.size(); ++i) {
      if (!c.value_[i].is_number()) c.fail(std::to_string(i), "must be a number");
      out.push_back(c.value_[i].get<double>());
    }
    return out;
  }
  /// Throws for any key of this object that was never asked for.
  void rejectUnknownKeys() const {
    if (!value_.is_object()) return;
    for (auto it = value_.begin(); it != value_.end(); ++it)
      if (!used_.count(it.key())) fail(it.key(), "unknown key");
  }
  [[noreturn]] void fail(const std::string& key, const std::string& problem) const {
    throw InputError(file_ + ": " + pointer_ + (key.empty() ? "" : "/" + key) + ": " + problem);
  }

 private:
  const nlohmann::json& value_;
  std::string file_, pointer_;
  mutable std::set<std::string> used_;
};

}  // namespace clumpkit::compact
