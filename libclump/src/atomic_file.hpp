// SPDX-License-Identifier: GPL-3.0-or-later
// Private: atomic file writes for libclump's writers (mesh files now; io.cpp may take this over).
#pragma once

#include "clumpkit/clump/mesh.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

namespace clumpkit::clump::detail {

/// Writes `content` to `path + ".tmp-XXXXXX"` in the same folder, flushes it to disk and renames it over
/// `path`, so readers see either the old file or the whole new one, never half a file. On failure the
/// temporary file is removed and Error names `path` and the reason.
inline void writeFileAtomically(const std::string& path, const std::string& content) {
  std::vector<char> temp_name(path.begin(), path.end());
  const std::string suffix = ".tmp-XXXXXX";
  temp_name.insert(temp_name.end(), suffix.begin(), suffix.end());
  temp_name.push_back('\0');
  const int fd = ::mkstemp(temp_name.data());
  if (fd < 0) throw Error(path + ": cannot create a temporary file next to it: " + std::strerror(errno));
  const std::string temp(temp_name.data());
  auto fail = [&](const std::string& what) {
    const std::string reason = std::strerror(errno);
    ::close(fd);
    std::error_code ignored;
    std::filesystem::remove(temp, ignored);
    throw Error(path + ": " + what + ": " + reason);
  };
  size_t written = 0;
  while (written < content.size()) {
    const ssize_t n = ::write(fd, content.data() + written, content.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("cannot write");
    }
    written += static_cast<size_t>(n);
  }
  // mkstemp creates 0600; results are ordinary files (umask is process-wide state, so it is not consulted).
  if (::fchmod(fd, 0644) != 0) fail("cannot set permissions");
  if (::fsync(fd) != 0) fail("cannot flush to disk");
  if (::close(fd) != 0) {
    const std::string reason = std::strerror(errno);
    std::error_code ignored;
    std::filesystem::remove(temp, ignored);
    throw Error(path + ": cannot close: " + reason);
  }
  std::error_code ec;
  std::filesystem::rename(temp, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(temp, ignored);
    throw Error(path + ": cannot rename the temporary file into place: " + ec.message());
  }
}

}  // namespace clumpkit::clump::detail
