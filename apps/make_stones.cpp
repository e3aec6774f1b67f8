// SPDX-License-Identifier: GPL-3.0-or-later
#include "commands.hpp"

namespace clumpkit::app {

void setupMakeStones(CLI::App& sub) {
  sub.callback([] { throw InputError("not built yet"); });
}

}  // namespace clumpkit::app
