# Google Benchmark programs: one executable per tests/bench/bench_*.cpp (speed targets live here, not in
# timed tests). Peer comparisons (LAMMPS, LIGGGHTS, Yade) are scripts in peers/.
find_package(benchmark REQUIRED)
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(_src IN LISTS _benches)
  get_filename_component(_name ${_src} NAME_WE)
  add_executable(${_name} ${_src})
  target_include_directories(${_name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(${_name} PRIVATE clumpkit::dem clumpkit::clump benchmark::benchmark)
  # bench_clump reads the shared real stones (CLUMPKIT_SHARED_DIR is set in tests/CMakeLists.txt).
  target_compile_definitions(${_name} PRIVATE CLUMPKIT_SHARED_DIR="${CLUMPKIT_SHARED_DIR}")
  clumpkit_target_defaults(${_name})
endforeach()

# The round trip of a cache line between two CPUs, recorded beside every peer run (peers/run_peers.sh).
find_package(Threads REQUIRED)
add_executable(core_latency core_latency.cpp)
target_link_libraries(core_latency PRIVATE Threads::Threads)
clumpkit_target_defaults(core_latency)
