# Project-wide warning and sanitizer flags, applied per target with clumpkit_target_defaults().
function(clumpkit_target_defaults target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  if(CLUMPKIT_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(CLUMPKIT_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
                                             -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()
