# libclump: mesh to clump geometry. GPL-3.0-or-later because it uses CGAL.
# CGAL stays in the .cpp files; public headers only use Eigen and the standard library.
file(GLOB_RECURSE CLUMPKIT_CLUMP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(clumpkit_clump ${CLUMPKIT_CLUMP_SOURCES})
add_library(clumpkit::clump ALIAS clumpkit_clump)
set_target_properties(clumpkit_clump PROPERTIES OUTPUT_NAME clumpkit_clump EXPORT_NAME clump
                                                VERSION ${PROJECT_VERSION}
                                              SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(clumpkit_clump PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                 $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                          PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clumpkit_clump PUBLIC Eigen3::Eigen
                      PRIVATE CGAL::CGAL assimp::assimp nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
clumpkit_target_defaults(clumpkit_clump)
