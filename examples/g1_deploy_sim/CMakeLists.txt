# SPDX-License-Identifier: BSD-3-Clause
# The deployment loop on a simulated G1 (MuJoCo 2.2.2), when MuJoCo, nlohmann-json and yaml-cpp (the
# trainer checkpoint's stage configuration, train/policy.hpp) are found.
find_package(CLI11 CONFIG QUIET)
find_path(WBWAM_MUJOCO_INCLUDE mujoco/mujoco.h)
find_library(WBWAM_MUJOCO_LIBRARY mujoco)
if(CLI11_FOUND AND WBWAM_MUJOCO_INCLUDE AND WBWAM_MUJOCO_LIBRARY AND TARGET wbwam::json AND TARGET wbwam::yaml)
  find_package(Threads REQUIRED)
  add_executable(g1_deploy_sim main.cpp)
  target_link_libraries(g1_deploy_sim PRIVATE wbwam::wbwam wbwam::json wbwam::yaml ${WBWAM_MUJOCO_LIBRARY} Threads::Threads CLI11::CLI11)
  target_include_directories(g1_deploy_sim SYSTEM PRIVATE ${WBWAM_MUJOCO_INCLUDE})
  wbwam_sources_use_data(main.cpp)
  wbwam_target_defaults(g1_deploy_sim)
  # its ctest (g1_deploy_sim_example) is registered in tests/deploy/CMakeLists.txt
endif()
