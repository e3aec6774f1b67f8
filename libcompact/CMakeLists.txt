# libcompact: laboratory compaction of clump mixtures (mixture files, gradations, specimen preparation,
# the gyratory and static procedures, volumetrics). GPL-3.0-or-later: it builds its stones with libclump.
clumpkit_add_library(compact)
target_link_libraries(clumpkit_compact PUBLIC clumpkit::dem clumpkit::clump
                      PRIVATE nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
# The default shape library of a build tree (an install finds share/clumpkit/stones next to the program).
target_compile_definitions(clumpkit_compact PRIVATE CLUMPKIT_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
