# The clumpkit command line: thin subcommands that parse, call the libraries and report.
# Everything but main.cpp goes into a static library so the app-level logic can be unit tested.
file(GLOB CLUMPKIT_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM CLUMPKIT_APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(clumpkit_app STATIC ${CLUMPKIT_APP_SOURCES})
target_include_directories(clumpkit_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clumpkit_app PUBLIC clumpkit::compact clumpkit::dem clumpkit::clump CLI11::CLI11
                                          nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
set_target_properties(clumpkit_app PROPERTIES POSITION_INDEPENDENT_CODE ON)
clumpkit_target_defaults(clumpkit_app)

add_executable(clumpkit main.cpp)
target_link_libraries(clumpkit PRIVATE clumpkit_app)
clumpkit_target_defaults(clumpkit)
target_compile_definitions(clumpkit PRIVATE CLUMPKIT_VERSION="${PROJECT_VERSION}")
