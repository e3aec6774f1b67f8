# The clumpkit command line: thin subcommands that parse, call the libraries and report.
file(GLOB CLUMPKIT_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(clumpkit ${CLUMPKIT_APP_SOURCES})
target_link_libraries(clumpkit PRIVATE clumpkit::dem clumpkit::clump CLI11::CLI11 nlohmann_json::nlohmann_json
                                       OpenMP::OpenMP_CXX)
clumpkit_target_defaults(clumpkit)
