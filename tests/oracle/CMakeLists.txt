# SPDX-License-Identifier: BSD-3-Clause
# The MoT forward and backward against an independent PyTorch implementation (mot_torch.py), run by
# Debian's /usr/bin/python3 with python3-torch. Weights, inputs, outputs and gradients pass through
# safetensors files.
find_program(WBWAM_TORCH_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
set(_wbwam_have_torch FALSE)
if(WBWAM_TORCH_PYTHON)
  execute_process(COMMAND ${WBWAM_TORCH_PYTHON} -c "import torch, numpy"
                  RESULT_VARIABLE _wbwam_torch_rc OUTPUT_QUIET ERROR_QUIET)
  if(_wbwam_torch_rc EQUAL 0)
    set(_wbwam_have_torch TRUE)
  endif()
endif()
if(NOT TARGET wbwam::json)
  message(STATUS "wbwam: PyTorch oracle test skipped (needs wbwam::json for safetensors)")
elseif(NOT _wbwam_have_torch)
  message(STATUS "wbwam: PyTorch oracle test skipped: '${WBWAM_TORCH_PYTHON}' cannot import torch and numpy "
                 "(install python3-torch and python3-numpy)")
else()
  message(STATUS "wbwam: PyTorch oracle test with ${WBWAM_TORCH_PYTHON}")
  wbwam_add_test(test_oracle_mot_torch SOURCES mot_torch_test.cpp LIBS wbwam::json)
  target_compile_definitions(test_oracle_mot_torch PRIVATE
    WBWAM_TORCH_PYTHON="${WBWAM_TORCH_PYTHON}"
    WBWAM_MOT_TORCH_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/mot_torch.py"
    WBWAM_ORACLE_DIR="${CMAKE_CURRENT_BINARY_DIR}")
endif()
