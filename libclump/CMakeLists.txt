# libclump: mesh to clump geometry. GPL-3.0-or-later because it uses CGAL.
# CGAL stays in the .cpp files; public headers only use Eigen and the standard library.
clumpkit_add_library(clump)
target_link_libraries(clumpkit_clump PUBLIC Eigen3::Eigen
                      PRIVATE CGAL::CGAL assimp::assimp nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
