# SPDX-License-Identifier: BSD-3-Clause
# wbwam_stages: the main job (issue 11) — the three stages on the task suite and the evaluation.
find_package(CLI11 CONFIG QUIET)
if(CLI11_FOUND AND TARGET wbwam::yaml AND TARGET wbwam::json)
  add_executable(wbwam_stages main.cpp)
  target_link_libraries(wbwam_stages PRIVATE wbwam::wbwam wbwam::yaml wbwam::json CLI11::CLI11)
  target_compile_definitions(wbwam_stages PRIVATE WBWAM_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
  wbwam_target_defaults(wbwam_stages)
  wbwam_sources_use_data(main.cpp)
  # Its ctests are in tests/wbwam_stages/CMakeLists.txt (enable_testing comes after the examples).
endif()
