# SPDX-License-Identifier: BSD-3-Clause
if(TARGET wbwam::urdf)
  wbwam_sources_use_data(urdf_loader_test.cpp urdf_reject_test.cpp)
  wbwam_add_test(urdf_loader_test SOURCES urdf_loader_test.cpp LIBS wbwam::urdf)
  wbwam_add_test(urdf_reject_test SOURCES urdf_reject_test.cpp LIBS wbwam::urdf)
endif()
