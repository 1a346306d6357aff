# Warnings for everything this project compiles itself (never forced on consumers).
set(WBWAM_WARNINGS -Wall -Wextra -Wpedantic -Werror)
# Location of the shipped data (URDFs, motion clips) for tests and examples in the build tree.
set(WBWAM_DATA_DIR "${PROJECT_SOURCE_DIR}/data")
function(wbwam_target_defaults target)
  target_compile_options(${target} PRIVATE ${WBWAM_WARNINGS})
  target_compile_definitions(${target} PRIVATE WBWAM_DATA_DIR="${WBWAM_DATA_DIR}")
endfunction()
