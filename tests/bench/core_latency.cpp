// SPDX-License-Identifier: GPL-3.0-or-later
// Round trip of a cache line between two CPUs (two threads hand a counter back and forth), in ns. On a VM
// the host moves the vCPUs between dies: 90-170 ns on one die, 280-440 ns across (CI machine, 2026-12-24),
// and a 2-thread step that shares boundary data between its threads pays for it. tests/bench/peers records it
// beside every run. Usage: core_latency [CPU_A CPU_B] [ROUND_TRIPS]; default the first two allowed CPUs.
#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

namespace {

bool pin(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
}

alignas(64) std::atomic<long> ball{0};

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> cpus;
  cpu_set_t allowed;
  if (sched_getaffinity(0, sizeof allowed, &allowed) == 0)
    for (int c = 0; c < CPU_SETSIZE && cpus.size() < 2; ++c)
      if (CPU_ISSET(c, &allowed)) cpus.push_back(c);
  if (argc >= 3) cpus = {std::atoi(argv[1]), std::atoi(argv[2])};
  const long trips = argc >= 4 ? std::atol(argv[3]) : argc == 2 ? std::atol(argv[1]) : 100000;
  if (cpus.size() < 2 || trips <= 0) {
    std::fprintf(stderr, "core_latency: needs two CPUs and a positive count of round trips\n");
    return 2;
  }
  std::thread partner([&] {
    pin(cpus[1]);
    for (long i = 0; i < trips; ++i) {
      while (ball.load(std::memory_order_acquire) != 2 * i + 1) {
      }
      ball.store(2 * i + 2, std::memory_order_release);
    }
  });
  if (!pin(cpus[0])) std::fprintf(stderr, "core_latency: cannot pin to CPU %d\n", cpus[0]);
  const auto t0 = std::chrono::steady_clock::now();
  for (long i = 0; i < trips; ++i) {
    ball.store(2 * i + 1, std::memory_order_release);
    while (ball.load(std::memory_order_acquire) != 2 * i + 2) {
    }
  }
  const auto t1 = std::chrono::steady_clock::now();
  partner.join();
  std::printf("%.0f\n",
              std::chrono::duration<double, std::nano>(t1 - t0).count() / static_cast<double>(trips));
  return 0;
}
