# Warnings for everything this project compiles itself (never forced on consumers).
set(WBWAM_WARNINGS -Wall -Wextra -Wpedantic -Werror ${WBWAM_ARCH_WARNINGS})  # WBWAM_ARCH_WARNINGS: CMakeLists.txt
# Location of the shipped data (URDFs, motion clips) for tests and examples in the build tree.
set(WBWAM_DATA_DIR "${PROJECT_SOURCE_DIR}/data")
# wbwam_target_defaults(target): the project's own programs (tests, examples, tools) compile with the
# warnings above and link the pre-compiled instantiations (wbwam::instances, when built), so the MoT
# and the nn modules are not instantiated again in each of them. The benchmarks, whose target flags
# may differ from the libraries' (WBWAM_NN_BENCH_ARCH), do not.
function(wbwam_target_defaults target)
  target_compile_options(${target} PRIVATE ${WBWAM_WARNINGS})
  if(TARGET wbwam::instances)
    get_target_property(_type ${target} TYPE)
    if(_type STREQUAL "EXECUTABLE")
      target_link_libraries(${target} PRIVATE wbwam::instances)
      # The trainer's instantiations for the programs that link its dependencies (called after the
      # target's own target_link_libraries).
      get_target_property(_libs ${target} LINK_LIBRARIES)
      if(TARGET wbwam::train_instances AND ("wbwam::yaml" IN_LIST _libs OR "wbwam_yaml" IN_LIST _libs))
        target_link_libraries(${target} PRIVATE wbwam::train_instances)
      endif()
    endif()
  endif()
endfunction()
# wbwam_sources_use_data(a.cpp b.cpp): these sources (in the calling directory) see WBWAM_DATA_DIR.
# Only the files that read data get the (clone-specific) absolute path, so every other translation
# unit compiles identically in any checkout and ccache can share it between clones.
function(wbwam_sources_use_data)
  set_property(SOURCE ${ARGN} APPEND PROPERTY COMPILE_DEFINITIONS "WBWAM_DATA_DIR=\"${WBWAM_DATA_DIR}\"")
endfunction()
