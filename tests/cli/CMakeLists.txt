# SPDX-License-Identifier: BSD-3-Clause
# The `wbwam` tool refuses every class of bad input of issue 17 with a one-line message and a
# non-zero exit, fast: each add_test runs the binary through expect_error.cmake (exit code, message
# regex, no "inf"/"null" printed, bounded length, 10 s timeout).
if(NOT TARGET wbwam_cli)
  return()
endif()
set(_d ${CMAKE_CURRENT_SOURCE_DIR}/data)
set(_fifo ${CMAKE_CURRENT_BINARY_DIR}/wbwam_cli_test.fifo)
# wbwam_cli_error(<name> <regex> <args with | between them> [FIFO])
function(wbwam_cli_error name regex args)
  set(extra)
  if(ARGN)
    set(extra -DFIFO=${_fifo})
  endif()
  add_test(NAME cli_${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:wbwam_cli> "-DARGS=${args}" "-DEXPECT=${regex}"
                   "-DREJECT=(: inf|: null|: nan|terminate called)" ${extra}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_error.cmake)
  set_tests_properties(cli_${name} PROPERTIES LABELS unit TIMEOUT 30)
endfunction()

# Numbers in options.
wbwam_cli_error(list_trailing_comma "--sigma: expected a number at item 3 .*got an empty item in '0.1,0.5,' \\(a trailing comma\\?\\)"
                "weight|--sigma|0.1,0.5,")
wbwam_cli_error(list_empty_item "--sigma: expected a number at item 2 .*'0.1,,0.5'" "weight|--sigma|0.1,,0.5")
set(_q "1e300")
foreach(i RANGE 1 28)
  string(APPEND _q ",0")
endforeach()
wbwam_cli_error(fk_q_out_of_range "--q item 1: expected a joint angle in \\[-4 pi, 4 pi\\] rad" "fk|--q|${_q}")
wbwam_cli_error(fk_q_trailing_comma "--q: expected a number at item 30" "fk|--q|${_q},")

if(TARGET wbwam::json)
  # Special files: a directory, a FIFO without a writer, an endless device — refused at once.
  foreach(cmd "fk-loss|--input" "inspect")
    string(REGEX REPLACE "[|-]" "_" tag "${cmd}")
    wbwam_cli_error(${tag}_directory "'${_d}': expected a regular file, got a directory" "${cmd}|${_d}")
    wbwam_cli_error(${tag}_fifo "'${_fifo}': expected a regular file, got a FIFO" "${cmd}|${_fifo}" FIFO)
    wbwam_cli_error(${tag}_dev_zero "'/dev/zero': expected a regular file, got a character device" "${cmd}|/dev/zero")
  endforeach()

  # fk-loss input JSON.
  wbwam_cli_error(fk_loss_duplicate_key "duplicate key 'sigma' in the top-level object" "fk-loss|--input|${_d}/fk_loss_duplicate_key.json")
  wbwam_cli_error(fk_loss_unknown_key "fk-loss input: unknown key 'sigmas'" "fk-loss|--input|${_d}/fk_loss_unknown_key.json")
  wbwam_cli_error(fk_loss_bool_number "\"v_hat\": expected a number, got the boolean true" "fk-loss|--input|${_d}/fk_loss_bool_number.json")
  wbwam_cli_error(fk_loss_mode_not_string "\"stats.mode\": expected a string such as \"q01/q99\", got the number 7" "fk-loss|--input|${_d}/fk_loss_mode_not_string.json")
  wbwam_cli_error(fk_loss_stats_wider "\"stats\": expected at most 29 dims .*got 30" "fk-loss|--input|${_d}/fk_loss_stats_wider.json")
  wbwam_cli_error(fk_loss_sigma_range "\"sigma\"\\[0\\]: expected a noise level in \\[0, 1\\], got 1.5" "fk-loss|--input|${_d}/fk_loss_sigma_range.json")
  wbwam_cli_error(fk_loss_negative_weight "\"timestep_weight\"\\[0\\]: expected a flow weight >= 0, got -1" "fk-loss|--input|${_d}/fk_loss_negative_weight.json")
  wbwam_cli_error(fk_loss_deep "expected JSON nested at most 64 levels deep" "fk-loss|--input|${_d}/fk_loss_deep.json")
  wbwam_cli_error(fk_loss_overflow "expected \\|q_hat\\| <= 1e5 rad" "fk-loss|--input|${_d}/fk_loss_overflow.json")

  # inspect: stats files (the checkpoint cases are in inspect_test.cpp).
  add_test(NAME cli_inspect_stats_good COMMAND wbwam_cli inspect ${_d}/stats_good.json)
  set_tests_properties(cli_inspect_stats_good PROPERTIES LABELS unit
    PASS_REGULAR_EXPRESSION "normalization stats .*valid\n  mode: q01/q99\n  layout: 'g1_wuji'\n  shape: \\[2\\] \\(per-dim\\)\n  tables: q01 q99")
  wbwam_cli_error(inspect_stats_duplicate_key "stats file: duplicate key 'mode'" "inspect|${_d}/stats_duplicate_key.json")
  wbwam_cli_error(inspect_stats_bool "'stats.q01'\\[0\\]: expected a number, got the boolean false" "inspect|${_d}/stats_bool.json")
  wbwam_cli_error(inspect_stats_deep "stats file: expected JSON nested at most 64 levels deep" "inspect|${_d}/stats_deep.json")

  # A real checkpoint through `wbwam inspect`: valid, a flipped bit, a truncated file.
  wbwam_add_test(test_cli_inspect SOURCES inspect_test.cpp LIBS wbwam::json)
  add_dependencies(test_cli_inspect wbwam_cli)
  target_compile_definitions(test_cli_inspect PRIVATE WBWAM_CLI="$<TARGET_FILE:wbwam_cli>")
  if(TARGET wbwam::yaml)
    target_compile_definitions(test_cli_inspect PRIVATE WBWAM_HAS_YAML=1)
  endif()
endif()
