# SPDX-License-Identifier: BSD-3-Clause
# io/file.hpp and io/json.hpp: every loader refuses a directory, a FIFO and a device fast and names the
# path; strict JSON (duplicate keys, depth, bounded messages) through the loaders.
if(TARGET wbwam::json)
  set(_libs wbwam::json)
  if(TARGET wbwam::urdf)
    list(APPEND _libs wbwam::urdf)
  endif()
  wbwam_add_test(test_io_file SOURCES file_test.cpp json_strict_test.cpp LIBS ${_libs})
endif()
