# Installs headers, libraries and a CMake package so that another project can do
#   find_package(clumpkit REQUIRED)  and link clumpkit::dem, clumpkit::clump and clumpkit::compact.
include(CMakePackageConfigHelpers)

install(TARGETS clumpkit_dem clumpkit_clump clumpkit_compact
        EXPORT clumpkitTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY libdem/include/ libclump/include/ libcompact/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS clumpkit RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The sample stones are `clumpkit compact`'s default shape library (found next to the program as
# ../share/clumpkit/stones); the scenes and mixtures are examples.
install(DIRECTORY data/stones data/scenes data/mixtures DESTINATION ${CMAKE_INSTALL_DATADIR}/clumpkit)

set(_cfgdir ${CMAKE_INSTALL_LIBDIR}/cmake/clumpkit)
install(EXPORT clumpkitTargets NAMESPACE clumpkit:: DESTINATION ${_cfgdir})
configure_package_config_file(${CMAKE_CURRENT_SOURCE_DIR}/cmake/clumpkitConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/clumpkitConfig.cmake
                              INSTALL_DESTINATION ${_cfgdir})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/clumpkitConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/clumpkitConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/clumpkitConfigVersion.cmake
        DESTINATION ${_cfgdir})
