# SPDX-License-Identifier: BSD-3-Clause
# wbwam_train: the trainer as a command (CLI11, Debian's libcli11-dev).
find_package(CLI11 CONFIG QUIET)
if(CLI11_FOUND AND TARGET wbwam::yaml AND TARGET wbwam::json)
  add_executable(wbwam_train main.cpp)
  target_link_libraries(wbwam_train PRIVATE wbwam::wbwam wbwam::yaml wbwam::json CLI11::CLI11)
  if(TARGET wbwam::mpi)  # data-parallel under mpirun (docs/trainer.md)
    target_link_libraries(wbwam_train PRIVATE wbwam::mpi)
  endif()
  wbwam_target_defaults(wbwam_train)
  wbwam_sources_use_data(main.cpp)
  # Its ctests are in tests/train/CMakeLists.txt (enable_testing comes after the examples).
endif()
