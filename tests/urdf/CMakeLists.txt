# SPDX-License-Identifier: BSD-3-Clause
if(TARGET wbwam::urdf)
  wbwam_add_test(urdf_loader_test SOURCES urdf_loader_test.cpp LIBS wbwam::urdf)
  wbwam_add_test(urdf_reject_test SOURCES urdf_reject_test.cpp LIBS wbwam::urdf)
endif()
