# SPDX-License-Identifier: BSD-3-Clause
if(TARGET wbwam::urdf)
  wbwam_add_fuzzer(urdf_fuzzer SOURCES urdf_fuzzer.cpp LIBS wbwam::urdf CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
endif()
