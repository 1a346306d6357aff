# SPDX-License-Identifier: BSD-3-Clause
# Interoperation with the official WB-WAM code (wbwam/interop/official.hpp).
if(NOT TARGET wbwam::json)
  message(STATUS "wbwam: interop tests skipped (need wbwam::json)")
  return()
endif()
wbwam_add_test(test_interop_official SOURCES official_test.cpp LIBS wbwam::json)

# Against a PyTorch miniature of the official module tree, run by Debian's /usr/bin/python3 with
# python3-torch (the tests/oracle detection).
find_program(WBWAM_INTEROP_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
set(_wbwam_interop_torch FALSE)
if(WBWAM_INTEROP_PYTHON)
  execute_process(COMMAND ${WBWAM_INTEROP_PYTHON} -c "import torch, numpy"
                  RESULT_VARIABLE _wbwam_interop_rc OUTPUT_QUIET ERROR_QUIET)
  if(_wbwam_interop_rc EQUAL 0)
    set(_wbwam_interop_torch TRUE)
  endif()
endif()
if(NOT _wbwam_interop_torch)
  message(STATUS "wbwam: interop PyTorch test skipped: '${WBWAM_INTEROP_PYTHON}' cannot import torch and numpy")
else()
  wbwam_add_test(test_interop_official_torch SOURCES official_torch_test.cpp LIBS wbwam::json)
  target_compile_definitions(test_interop_official_torch PRIVATE
    WBWAM_TORCH_PYTHON="${WBWAM_INTEROP_PYTHON}"
    WBWAM_MINIATURE_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/official_miniature.py"
    WBWAM_CONVERT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/pt_to_safetensors.py"
    WBWAM_INTEROP_DIR="${CMAKE_CURRENT_BINARY_DIR}")
endif()
