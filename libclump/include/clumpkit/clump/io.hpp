// SPDX-License-Identifier: GPL-3.0-or-later
// The clumpkit-clump template JSON and exports other DEM codes read.
#pragma once

#include "clumpkit/clump/clump.hpp"
#include "clumpkit/clump/generate.hpp"
#include "clumpkit/clump/mass_properties.hpp"
#include "clumpkit/clump/mesh.hpp"
#include "clumpkit/clump/metrics.hpp"

#include <string>
#include <vector>

namespace clumpkit::clump {

struct ClumpTemplate {
  std::string source_file, source_sha256, units;
  MassProperties mass;  ///< the mesh's exact values (per unit density)
  Spheres spheres;
  Metrics metrics;
  std::string method;
  std::string options_json = "{}";  ///< generator options as a JSON object text
  std::uint64_t seed = 0;
};

std::string sha256File(const std::string& path);

/// Writes the "clumpkit-clump" version 1 JSON (documented in docs/formats/clump-template.md) atomically.
void writeClumpJson(const ClumpTemplate& clump, const std::string& path);
ClumpTemplate readClumpJson(const std::string& path);

enum class ExportFormat { Csv, Yade, Liggghts, Pfc, Vtu };
/// Writes `base` + the format's suffix(es); returns the paths written. All writes are atomic.
std::vector<std::string> exportClump(const ClumpTemplate& clump, const Mesh& mesh, ExportFormat format,
                                     const std::string& base);

/// Writes a file atomically: the content goes to a temporary name in the same folder, then is renamed.
void writeFileAtomically(const std::string& path, const std::string& content);

/// SHA-256 of a byte string, as 64 lowercase hex digits (sha256File hashes a file's bytes the same way).
std::string sha256Hex(const std::string& data);

/// The text writeClumpJson writes (numbers with 17 significant digits; non-finite values as null).
std::string clumpJsonText(const ClumpTemplate& clump);

const char* exportFormatName(ExportFormat format);           ///< "csv", "yade", "liggghts", "pfc", "vtu"
ExportFormat exportFormatFromName(const std::string& name);  ///< throws Error for an unknown name

}  // namespace clumpkit::clump
