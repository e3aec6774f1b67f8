# Project-wide warning and sanitizer flags, applied per target with clumpkit_target_defaults().
function(clumpkit_target_defaults target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  if(CLUMPKIT_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(CLUMPKIT_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
                                             -fno-sanitize-recover=undefined)
    # GCC 12 reports -Wmaybe-uninitialized false positives inside libstdc++ (std::regex, std::function)
    # once the sanitizers instrument the code; the warning stays on and an error in the normal builds.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      target_compile_options(${target} PRIVATE -Wno-error=maybe-uninitialized)
    endif()
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()
