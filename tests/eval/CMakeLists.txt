# SPDX-License-Identifier: BSD-3-Clause
# The evaluation (include/wbwam/eval/, docs/eval.md). eval_test is the only translation unit that
# includes the G1 forward kinematics; the baselines, metrics and JSON compile without it.
if(TARGET wbwam::json)
  wbwam_add_test(eval_baselines_test SOURCES eval_baselines_test.cpp LIBS wbwam::json)
  # The vision reach metrics and evaluation.json's optional "reach" section (docs/vision.md).
  wbwam_add_test(eval_reach_test SOURCES eval_reach_test.cpp LIBS wbwam::json)
endif()
if(WBWAM_KINEMATICS_TESTS_O0)
  set_source_files_properties(eval_test.cpp PROPERTIES COMPILE_OPTIONS -O0)
endif()
wbwam_add_test(eval_test SOURCES eval_test.cpp)
wbwam_add_test(eval_episode_windows_test SOURCES episode_windows_test.cpp)
if(WBWAM_KINEMATICS_TESTS_O0)
  set_source_files_properties(benchmark_test.cpp PROPERTIES COMPILE_OPTIONS -O0)
endif()
wbwam_add_test(eval_benchmark_test SOURCES benchmark_test.cpp)
