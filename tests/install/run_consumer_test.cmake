# Installs the build tree into a fresh prefix, then configures, builds and runs a separate consumer project
# that finds clumpkit with find_package and links clumpkit::dem, clumpkit::clump and clumpkit::compact.
file(REMOVE_RECURSE ${WORK_DIR})
set(_prefix ${WORK_DIR}/prefix)
function(run)
  execute_process(COMMAND ${ARGV} RESULT_VARIABLE _rc OUTPUT_VARIABLE _out ERROR_VARIABLE _err)
  if(NOT _rc EQUAL 0)
    message(FATAL_ERROR "command failed (${_rc}): ${ARGV}\n${_out}\n${_err}")
  endif()
endfunction()
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${_prefix})
foreach(_f include/clumpkit/dem/world.hpp include/clumpkit/clump/mesh.hpp include/clumpkit/compact/compaction.hpp
           bin/clumpkit)
  if(NOT EXISTS ${_prefix}/${_f})
    message(FATAL_ERROR "install is missing ${_f}")
  endif()
endforeach()
run(${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${WORK_DIR}/build -G ${GENERATOR}
    -DCMAKE_PREFIX_PATH=${_prefix} -DCMAKE_BUILD_TYPE=Release)
run(${CMAKE_COMMAND} --build ${WORK_DIR}/build)
run(${WORK_DIR}/build/consumer ${_prefix}/share/clumpkit/mixtures/tfhrc-control-100mm.json)
run(${_prefix}/bin/clumpkit --help)
message(STATUS "consumer built and ran against ${_prefix}")
