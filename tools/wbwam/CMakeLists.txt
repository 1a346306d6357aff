# SPDX-License-Identifier: BSD-3-Clause
# The `wbwam` command-line tool. Every *_commands.cpp here is one group of subcommands.
file(GLOB _wbwam_cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(wbwam_cli ${_wbwam_cli_sources})
set_target_properties(wbwam_cli PROPERTIES OUTPUT_NAME wbwam)
target_link_libraries(wbwam_cli PRIVATE wbwam::wbwam)
if(TARGET wbwam::json)
  target_link_libraries(wbwam_cli PRIVATE wbwam::json)
endif()
if(TARGET wbwam::urdf)
  target_link_libraries(wbwam_cli PRIVATE wbwam::urdf)
endif()
wbwam_target_defaults(wbwam_cli)
install(TARGETS wbwam_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
