// SPDX-License-Identifier: GPL-3.0-or-later
// clumpkit run SCENE.json [-o OUTDIR] [--threads N] [--resume CHECKPOINT]
#include "clumpkit/compact/progress.hpp"
#include "commands.hpp"

#include "clumpkit/dem/run.hpp"
#include "clumpkit/dem/scene_json.hpp"

#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>

namespace clumpkit::app {

using namespace clumpkit::compact;  // progress lines, plots, the compaction layer

namespace {

struct RunArgs {
  std::string scene;
  std::string output_dir = "out";
  int threads = 0;
  std::string resume;
};

void runCommand(const RunArgs& args) {
  const dem::Scene scene = dem::loadScene(args.scene);  // dem::Error: exit 2
  dem::bindThreads(args.threads > 0 ? args.threads : scene.world.threads);
  dem::RunOptions options;
  options.output_dir = args.output_dir;
  options.threads = args.threads;
  options.resume_checkpoint = args.resume;
  options.log = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
  std::unique_ptr<Progress> progress;
  std::int64_t first = 0;
  options.progress = [&](std::int64_t step, std::int64_t total) {
    if (!progress) {
      first = step;  // the first call reports the starting step
      progress = std::make_unique<Progress>("run", total - first, "steps");
    }
    progress->update(step - first, "step " + std::to_string(step) + "/" + std::to_string(total));
  };
  const dem::RunResult result = dem::runScene(scene, options);
  if (progress && !result.failed) progress->finish();
  if (progress && result.failed && isatty(fileno(stderr))) std::fputc('\n', stderr);  // end the progress line
  if (result.failed)
    throw ExitCode{3, "run stopped: " + result.failure + " (outputs so far kept in " + args.output_dir + ")"};
  std::fprintf(stderr, "wrote %s (%lld steps, t = %.6g s)\n", args.output_dir.c_str(),
               static_cast<long long>(result.steps_done),
               static_cast<double>(result.steps_done) * result.time_step);
}

}  // namespace

void setupRun(CLI::App& sub) {
  auto args = std::make_shared<RunArgs>();
  sub.add_option("scene", args->scene, "Scene file (JSON; keys in docs/formats/scene.md)")
      ->required()
      ->check(CLI::ExistingFile);
  sub.add_option("-o,--output", args->output_dir, "Output folder (energy.csv, trajectory.csv, *.pvd, vtu/)")
      ->capture_default_str();
  sub.add_option("--threads", args->threads, "Threads (default: the scene's \"threads\", else 1)")
      ->check(CLI::PositiveNumber);
  sub.add_option(
         "--resume", args->resume,
         "Continue from a checkpoint written by an earlier run of the same scene (OUTDIR/checkpoint.bin)")
      ->check(CLI::ExistingFile);
  sub.callback([args] { runCommand(*args); });
}

}  // namespace clumpkit::app
