// SPDX-License-Identifier: GPL-3.0-or-later
// clumpkit compact MIXTURE.json: from a gradation to a compacted specimen.
#include "clumpkit/compact/compaction.hpp"
#include "clumpkit/compact/mixture_config.hpp"
#include "commands.hpp"

#include <cstdio>
#include <filesystem>
#include <memory>

namespace clumpkit::app {

using namespace clumpkit::compact;  // progress lines, plots, the compaction layer

void setupCompact(CLI::App& sub) {
  struct Args {
    std::string mixture, output = "compaction";
    int threads = 1;
    std::string resume;
  };
  auto args = std::make_shared<Args>();
  sub.description(
      "Build a specimen of clumps from a gradation and a shape library, settle it in the mould, and compact "
      "it\n"
      "(Superpave gyratory or static). Writes compaction.csv, summary.json, air_void_profile.csv,\n"
      "spheres_final.csv, height.svg, air_voids.svg and VTU/PVD frames into OUTDIR.\n"
      "Exit codes: 0 done, 2 bad mixture file, 3 the simulation stopped (non-finite values, or an overlap\n"
      "beyond max_overlap_ratio), 1 any other failure.");
  sub.add_option("mixture", args->mixture, "Mixture JSON (keys: docs/formats/mixture.md)")->required();
  sub.add_option("-o,--output", args->output, "Output folder")->capture_default_str();
  sub.add_option("--threads", args->threads, "Threads for the dynamics")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  sub.add_option("--resume", args->resume,
                 "Continue a gyratory compaction from OUTDIR/checkpoint.bin of an earlier run of the same "
                 "mixture\n(the gyration counts may grow), or start any procedure from the settled specimen "
                 "OUTDIR/settled.bin");
  sub.callback([args] {
    if (!std::filesystem::exists(args->mixture)) throw InputError(args->mixture + ": no such mixture file");
    const MixtureConfig config = loadMixture(args->mixture);
    CompactionOptions options;
    options.output_dir = args->output;
    options.threads = args->threads;
    options.resume = args->resume;
    const auto rows = runCompaction(config, options);
    std::printf("compact: %zu rows; final height %.2f mm, air voids %.2f %%\n", rows.size(),
                rows.back().height_mm, 100.0 * rows.back().air_voids);
    std::printf(
        "compact: results in %s (compaction.csv, summary.json, air_void_profile.csv, spheres_final.csv, "
        "height.svg, air_voids.svg%s)\n",
        args->output.c_str(), config.vtu ? ", frames/" : "");
  });
}

}  // namespace clumpkit::app
