// SPDX-License-Identifier: GPL-3.0-or-later
#include "clumpkit/compact/progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace clumpkit::compact {

namespace {
std::string formatDuration(double seconds) {
  char buffer[32];
  if (seconds < 0 || seconds > 1e7) return "?";
  const int s = static_cast<int>(seconds + 0.5);
  if (s >= 3600)
    std::snprintf(buffer, sizeof buffer, "%dh%02dm", s / 3600, (s / 60) % 60);
  else if (s >= 60)
    std::snprintf(buffer, sizeof buffer, "%dm%02ds", s / 60, s % 60);
  else
    std::snprintf(buffer, sizeof buffer, "%ds", s);
  return buffer;
}
}  // namespace

Progress::Progress(std::string stage, std::int64_t total, std::string unit)
    : stage_(std::move(stage)),
      unit_(std::move(unit)),
      total_(total),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_),
      is_terminal_(isatty(fileno(stderr)) != 0) {}

double Progress::elapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::update(std::int64_t done, const std::string& extra) {
  done_ = done;
  const auto now = std::chrono::steady_clock::now();
  // On a terminal the line is redrawn often; in a log file a line every few seconds is enough.
  const double min_interval = is_terminal_ ? 0.25 : 5.0;
  if (done < total_ && printed_ && std::chrono::duration<double>(now - last_print_).count() < min_interval)
    return;
  last_print_ = now;
  printed_ = true;
  const double elapsed = elapsedSeconds();
  const double rate = elapsed > 0 ? static_cast<double>(done - base_) / elapsed : 0.0;
  const double left = rate > 0 ? static_cast<double>(total_ - done) / rate : -1.0;
  // Slow stages (a gyration of a large specimen takes minutes) read better as time per unit.
  char rate_text[64];
  if (rate > 0.0 && rate < 1.0) {
    // "classes" -> "class", "stones" -> "stone".
    std::string one = unit_;
    if (one.size() > 4 && one.compare(one.size() - 4, 4, "sses") == 0)
      one.erase(one.size() - 2);
    else if (one.size() > 1 && one.back() == 's')
      one.pop_back();
    std::snprintf(rate_text, sizeof rate_text, "%s per %s", formatDuration(1.0 / rate).c_str(), one.c_str());
  } else {
    std::snprintf(rate_text, sizeof rate_text, "%.3g %s/s", rate, unit_.c_str());
  }
  std::fprintf(stderr, "%s[%s] %lld/%lld %s  %s  left %s  %s%s", is_terminal_ ? "\r\033[K" : "",
               stage_.c_str(), static_cast<long long>(done), static_cast<long long>(total_), unit_.c_str(),
               rate_text, formatDuration(left).c_str(), extra.c_str(), is_terminal_ ? "" : "\n");
  std::fflush(stderr);
}

void Progress::finish(const std::string& extra) {
  std::fprintf(stderr, "%s[%s] done: %lld %s in %s  %s\n", is_terminal_ ? "\r\033[K" : "", stage_.c_str(),
               static_cast<long long>(done_ >= 0 ? done_ : total_), unit_.c_str(),
               formatDuration(elapsedSeconds()).c_str(), extra.c_str());
  std::fflush(stderr);
}

}  // namespace clumpkit::compact
