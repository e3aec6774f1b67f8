# clumpkit_add_library(<name>): the library clumpkit_<name> (alias clumpkit::<name>, exported as <name>)
# from every .cpp under src/, its public headers under include/ and its private ones under src/, versioned
# like the project, with the project's warnings and sanitizers. The caller links its dependencies.
function(clumpkit_add_library name)
  set(target clumpkit_${name})
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
  add_library(${target} ${sources})
  add_library(clumpkit::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES OUTPUT_NAME ${target} EXPORT_NAME ${name}
                                             VERSION ${PROJECT_VERSION}
                                             SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                       PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  clumpkit_target_defaults(${target})
endfunction()
