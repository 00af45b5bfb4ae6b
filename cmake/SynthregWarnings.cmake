# Strict warnings for our own targets only (never for third-party headers, which are SYSTEM).
function(synthreg_warnings target)
  target_compile_options(${target} PRIVATE
    $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Wnon-virtual-dtor>)
endfunction()
