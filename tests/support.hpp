// Helpers shared by the test suites: paths to sample data and the shared folder, running the CLI.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

namespace clumpkit::test {

inline std::filesystem::path sourceDir() { return CLUMPKIT_SOURCE_DIR; }
inline std::filesystem::path sharedMeshes() {
  return std::filesystem::path(CLUMPKIT_SHARED_DIR) / "data/meshes";
}

/// A fresh, empty scratch folder under the build tree for one test.
inline std::filesystem::path scratchDir(const std::string& name) {
  auto dir = std::filesystem::path(CLUMPKIT_BINARY_DIR) / "test_scratch" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

/// The whole file as bytes (empty when it cannot be read).
inline std::string readFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

inline void writeFile(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

struct CommandResult {
  int exit_code = -1;
  std::string output;  ///< stdout and stderr together
};

/// Runs `clumpkit ARGS` through the shell and captures its output and exit code.
inline CommandResult runClumpkit(const std::string& args) {
  const std::string command = std::string("\"") + CLUMPKIT_EXE + "\" " + args + " 2>&1";
  CommandResult result;
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) return result;
  std::array<char, 4096> buffer{};
  size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe.get())) > 0) result.output.append(buffer.data(), n);
  const int status = pclose(pipe.release());
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

}  // namespace clumpkit::test

/// Skips the current test with a clear message when ../shared (the real stone scans) is absent.
#define CLUMPKIT_REQUIRE_SHARED_MESH(file)                                                            \
  do {                                                                                                \
    if (!std::filesystem::exists(clumpkit::test::sharedMeshes() / (file)))                            \
      GTEST_SKIP() << "../shared/data/meshes/" << (file) << " is absent; this test needs the shared " \
                   << "real stone scans next to the clone";                                           \
  } while (0)
