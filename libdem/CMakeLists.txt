# libdem: rigid-clump dynamics. BSD-3-Clause; depends on Eigen (public), nlohmann_json and OpenMP (private).
# It must never include or link the computational-geometry stack that libclump uses (tests/no_cgal checks).
clumpkit_add_library(dem)
target_link_libraries(clumpkit_dem PUBLIC Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
# GCC compiles a shared library's functions as replaceable at load time (ELF interposition), so a call
# from one to another in the same file goes through the PLT and is never inlined: perf showed the
# per-clump helpers of the step (the drift, the placement of member spheres) called that way. No one
# interposes libdem's internals.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(clumpkit_dem PRIVATE -fno-semantic-interposition)
endif()
# Written at generate time so tests can check what libdem links against.
file(GENERATE OUTPUT ${CMAKE_BINARY_DIR}/libdem_link_libraries.txt
     CONTENT "$<TARGET_PROPERTY:clumpkit_dem,LINK_LIBRARIES>\n$<TARGET_PROPERTY:clumpkit_dem,INTERFACE_LINK_LIBRARIES>\n")
