# SPDX-License-Identifier: BSD-3-Clause
wbwam_sources_use_data(motion_stats_test.cpp)
wbwam_add_test(test_normalize SOURCES normalizer_test.cpp stats_test.cpp motion_stats_test.cpp)
if(TARGET wbwam::json)
  wbwam_add_test(test_stats_json SOURCES stats_json_test.cpp LIBS wbwam::json)
endif()
# `wbwam stats`: the CLI's step-wise quantiles against numpy-computed values, and its refusals.
if(TARGET wbwam_cli AND TARGET wbwam::json)
  wbwam_add_test(test_stats_cli SOURCES stats_cli_test.cpp LIBS wbwam::json)
  target_compile_definitions(test_stats_cli PRIVATE
    WBWAM_CLI="$<TARGET_FILE:wbwam_cli>"
    STATS_WINDOWS_JSON="${CMAKE_CURRENT_SOURCE_DIR}/data/stats_windows.json")
  add_dependencies(test_stats_cli wbwam_cli)
endif()
# The same against numpy on random windows (offline), when a python3 with numpy is available.
if(TARGET wbwam_cli AND TARGET wbwam::json)
  find_program(WBWAM_NUMPY_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(NOT WBWAM_NUMPY_PYTHON)
    find_program(WBWAM_NUMPY_PYTHON NAMES python3)
  endif()
  if(WBWAM_NUMPY_PYTHON)
    execute_process(COMMAND ${WBWAM_NUMPY_PYTHON} -c "import numpy" RESULT_VARIABLE _wbwam_no_numpy
                    OUTPUT_QUIET ERROR_QUIET)
    if(_wbwam_no_numpy EQUAL 0)
      add_test(NAME stats_cli_numpy_oracle
               COMMAND ${WBWAM_NUMPY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/stats_cli_oracle.py
                       $<TARGET_FILE:wbwam_cli> ${CMAKE_CURRENT_BINARY_DIR})
      set_tests_properties(stats_cli_numpy_oracle PROPERTIES LABELS unit)
    endif()
  endif()
endif()
