# SPDX-License-Identifier: BSD-3-Clause
wbwam_add_test(test_flow_path SOURCES path_test.cpp)
wbwam_add_test(test_flow_samplers SOURCES time_sampler_test.cpp)
wbwam_add_test(test_flow_weights_schedules SOURCES weight_schedule_test.cpp)
wbwam_add_test(test_flow_solvers SOURCES solver_test.cpp)
wbwam_add_test(test_flow_integrate SOURCES integrate_test.cpp)
wbwam_add_test(test_flow_no_alloc SOURCES no_alloc_test.cpp LIBS wbwam_test_alloc_counter)

# The CLI's JSON checked against the library by a small checker that runs the built `wbwam`.
if(TARGET wbwam_cli)
  add_executable(flow_cli_check flow_cli_check.cpp)
  target_link_libraries(flow_cli_check PRIVATE wbwam::wbwam)
  wbwam_target_defaults(flow_cli_check)
  wbwam_test_optimization(flow_cli_check)
  add_test(NAME flow_cli_json COMMAND flow_cli_check $<TARGET_FILE:wbwam_cli>)
  set_tests_properties(flow_cli_json PROPERTIES LABELS unit)
endif()

# The flow_sampling example checks its own observed orders and exits non-zero when they are off.
if(TARGET flow_sampling)
  add_test(NAME flow_sampling_example COMMAND flow_sampling)
  set_tests_properties(flow_sampling_example PROPERTIES LABELS example)
endif()
