# Test suites mirror the library layout: clump/, dem/, compact/, apps/, plus scenarios/ with analytic answers,
# install/ (a find_package consumer against a temporary prefix) and bench/ (Google Benchmark, peers).
find_package(GTest REQUIRED)
include(GoogleTest)

set(CLUMPKIT_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH
    "The shared folder with real stone meshes; tests that need it skip when it is absent")

function(clumpkit_add_suite name dir)
  file(GLOB _sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  if(NOT _sources)
    return()
  endif()
  add_executable(${name} ${_sources})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/apps)
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
  target_compile_definitions(${name} PRIVATE
    CLUMPKIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CLUMPKIT_SHARED_DIR="${CLUMPKIT_SHARED_DIR}"
    CLUMPKIT_BINARY_DIR="${PROJECT_BINARY_DIR}"
    CLUMPKIT_EXE="$<TARGET_FILE:clumpkit>")
  clumpkit_target_defaults(${name})
  # Tests named Slow* (known-answer runs of whole specimens) take minutes under a sanitizer: they carry
  # the label "slow" so that such a run can leave them out (ctest -LE slow); on a loaded machine their ~30 s
  # of processor time took 10-15 min of wall time, hence the longer timeout.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-*.Slow*" PROPERTIES TIMEOUT 900)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "*.Slow*" PROPERTIES TIMEOUT 2400 LABELS slow)
endfunction()

clumpkit_add_suite(test_clump clump clumpkit::clump)
clumpkit_add_suite(test_dem dem clumpkit::dem)
# test_scenarios calls libdem from inside an OpenMP region (a team smaller than the world asks for).
clumpkit_add_suite(test_scenarios scenarios clumpkit::dem clumpkit::clump OpenMP::OpenMP_CXX)
clumpkit_add_suite(test_compact compact clumpkit::compact)
clumpkit_add_suite(test_apps apps clumpkit_app)
if(TARGET test_apps)
  add_dependencies(test_apps clumpkit)
endif()

# libdem must stay free of CGAL: no mention in its sources or headers, no CGAL target in its link
# interface and no CGAL runtime libraries (GMP, MPFR) in what it links.
add_test(NAME libdem_has_no_cgal
         COMMAND ${CMAKE_COMMAND} -DLIBDEM_DIR=${PROJECT_SOURCE_DIR}/libdem
                 -DLINK_FILE=${PROJECT_BINARY_DIR}/libdem_link_libraries.txt
                 -DLIBDEM_FILE=$<TARGET_FILE:clumpkit_dem>
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/no_cgal_in_libdem.cmake)

# Installs into a temporary prefix and builds a separate project against it with find_package(clumpkit).
add_test(NAME install_find_package_consumer
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install/consumer
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_test
                 -DGENERATOR=${CMAKE_GENERATOR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_consumer_test.cmake)
set_tests_properties(install_find_package_consumer PROPERTIES TIMEOUT 600)

if(CLUMPKIT_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
