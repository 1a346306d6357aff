# SPDX-License-Identifier: BSD-3-Clause
if(TARGET wbwam::urdf)
  wbwam_add_test(fk_loss_test SOURCES fk_loss_test.cpp LIBS wbwam::urdf)
endif()
