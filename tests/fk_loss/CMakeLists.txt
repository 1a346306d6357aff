# SPDX-License-Identifier: BSD-3-Clause
if(WBWAM_KINEMATICS_TESTS_O0)
  add_compile_options(-O0)  # see the option in the top-level CMakeLists.txt
endif()
if(TARGET wbwam::urdf)
  wbwam_sources_use_data(fk_loss_test.cpp fk_loss_no_alloc_test.cpp fk_loss_cli_test.cpp fk_loss_links_test.cpp)
  wbwam_add_test(fk_loss_test SOURCES fk_loss_test.cpp LIBS wbwam::urdf)
  # Non-default link sets (Wuji fingertips, a G1 subset) against an independent loss evaluation.
  wbwam_add_test(fk_loss_links_test SOURCES fk_loss_links_test.cpp LIBS wbwam::urdf)
  wbwam_add_test(fk_loss_no_alloc_test SOURCES fk_loss_no_alloc_test.cpp LIBS wbwam::urdf wbwam_test_alloc_counter)
  # `wbwam fk-loss`: the CLI's output (compile-time G1) against the library on the runtime model
  # built from the URDF, on a batch with masked, clipped and padded entries.
  if(TARGET wbwam_cli AND TARGET wbwam::json)
    wbwam_add_test(fk_loss_cli_test SOURCES fk_loss_cli_test.cpp LIBS wbwam::urdf wbwam::json)
    target_compile_definitions(fk_loss_cli_test PRIVATE
      WBWAM_CLI="$<TARGET_FILE:wbwam_cli>"
      FK_LOSS_BATCH_JSON="${CMAKE_CURRENT_SOURCE_DIR}/data/fk_loss_batch.json")
    add_dependencies(fk_loss_cli_test wbwam_cli)
    add_test(NAME fk_loss_cli_missing_input
             COMMAND wbwam_cli fk-loss --input ${CMAKE_CURRENT_SOURCE_DIR}/data/does_not_exist.json)
    set_tests_properties(fk_loss_cli_missing_input PROPERTIES
      PASS_REGULAR_EXPRESSION "cannot open .*does_not_exist.json.*expected a readable regular file" LABELS unit)
  endif()
endif()
