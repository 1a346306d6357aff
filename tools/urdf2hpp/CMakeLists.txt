# SPDX-License-Identifier: BSD-3-Clause
# urdf2hpp: writes the compile-time model header (include/wbwam/robots/*.hpp) of a URDF.
if(TARGET wbwam::urdf)
  add_executable(wbwam_urdf2hpp main.cpp)
  set_target_properties(wbwam_urdf2hpp PROPERTIES OUTPUT_NAME urdf2hpp)
  target_link_libraries(wbwam_urdf2hpp PRIVATE wbwam::urdf)
  wbwam_target_defaults(wbwam_urdf2hpp)
else()
  message(STATUS "wbwam: urdf2hpp needs wbwam::urdf (urdfdom); not built")
endif()
