# SPDX-License-Identifier: BSD-3-Clause
# Head camera and rasteriser (docs/render.md). Set WBWAM_RENDER_PNG_DIR to also write a few frames.
wbwam_add_test(test_render SOURCES camera_test.cpp rasterizer_test.cpp window_test.cpp)
wbwam_add_test(test_render_no_malloc SOURCES no_malloc_test.cpp LIBS wbwam_test_alloc_counter)
if(TARGET wbwam::urdf)
  wbwam_sources_use_data(runtime_model_test.cpp)
  wbwam_add_test(test_render_urdf SOURCES runtime_model_test.cpp LIBS wbwam::urdf)
endif()
