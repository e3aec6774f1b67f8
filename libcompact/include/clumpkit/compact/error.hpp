// SPDX-License-Identifier: GPL-3.0-or-later
// The compaction layer's errors: what a caller reports to its user, and how the command line exits on them.
#pragma once

#include <stdexcept>

namespace clumpkit::compact {

/// Bad input (a mixture file, a checkpoint, a shape library): the message names the file and the JSON path
/// or the problem. `clumpkit compact` exits with code 2.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The simulation stopped on a non-finite state or an overlap beyond the mixture's max_overlap_ratio; the
/// message gives the diagnosis. `clumpkit compact` exits with code 3.
class SimulationStopped : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace clumpkit::compact
