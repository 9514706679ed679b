# One place for compiler options; every target of the project calls unveil_set_options().
option(UNVEIL_WERROR "Treat compiler warnings as errors" OFF)
function(unveil_set_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-unused-parameter)
  if(UNVEIL_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(UNVEIL_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
                                             -fno-sanitize-recover=undefined)
    # PUBLIC: whatever links a sanitized libunveil (the installed package's consumers too) needs
    # the sanitizer runtimes linked first, or ASan aborts at start ("runtime does not come first").
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
endfunction()
