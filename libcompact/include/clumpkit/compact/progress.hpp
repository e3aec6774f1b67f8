// SPDX-License-Identifier: GPL-3.0-or-later
// A one-line progress report for long runs: stage, done/total, rate and time left.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace clumpkit::compact {

class Progress {
 public:
  /// `unit` names what is counted ("stones", "steps", "gyrations").
  Progress(std::string stage, std::int64_t total, std::string unit);
  /// Prints at most a few times a second (and always when done == total); `extra` is appended.
  void update(std::int64_t done, const std::string& extra = "");
  /// A resumed stage: `done` units were counted before this run, so the rate and time left count only
  /// the units after them.
  void resumeFrom(std::int64_t done) { base_ = done; }
  /// Ends the line with the count last passed to update (the total if none: a stage may end early, as
  /// the settling does once the specimen is at rest) and the elapsed time.
  void finish(const std::string& extra = "");
  double elapsedSeconds() const;

 private:
  std::string stage_, unit_;
  std::int64_t total_;
  std::int64_t done_ = -1;  ///< last update; -1 before the first
  std::int64_t base_ = 0;   ///< units done before this run (resumeFrom)
  std::chrono::steady_clock::time_point start_, last_print_;
  bool printed_ = false;
  bool is_terminal_ = false;
};

}  // namespace clumpkit::compact
