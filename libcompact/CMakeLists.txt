# libcompact: laboratory compaction of clump mixtures (mixture files, gradations, specimen preparation,
# the gyratory and static procedures, volumetrics). GPL-3.0-or-later: it builds its stones with libclump.
file(GLOB_RECURSE CLUMPKIT_COMPACT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(clumpkit_compact ${CLUMPKIT_COMPACT_SOURCES})
add_library(clumpkit::compact ALIAS clumpkit_compact)
set_target_properties(clumpkit_compact PROPERTIES OUTPUT_NAME clumpkit_compact EXPORT_NAME compact
                                                  VERSION ${PROJECT_VERSION}
                                              SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(clumpkit_compact PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                   $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                            PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clumpkit_compact PUBLIC clumpkit::dem clumpkit::clump
                      PRIVATE nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
# The default shape library of a build tree (an install finds share/clumpkit/stones next to the program).
target_compile_definitions(clumpkit_compact PRIVATE CLUMPKIT_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
clumpkit_target_defaults(clumpkit_compact)
