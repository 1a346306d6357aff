# SPDX-License-Identifier: BSD-3-Clause
# cmake -DMODE=find_package|add_subdirectory -DWBWAM_SOURCE=... -DWORK=... -DCONSUMERS=... -DCXX=... -P run_consumer.cmake
file(REMOVE_RECURSE ${WORK})
function(run)
  execute_process(COMMAND ${ARGV} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "command failed (${rc}): ${ARGV}\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()
set(launcher)
find_program(CCACHE ccache)
if(CCACHE)
  set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${CCACHE})
endif()
if(MODE STREQUAL "find_package")
  run(${CMAKE_COMMAND} -S ${WBWAM_SOURCE} -B ${WORK}/wbwam-build -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX}
      -DWBWAM_BUILD_TESTS=OFF -DWBWAM_BUILD_EXAMPLES=OFF -DCMAKE_INSTALL_PREFIX=${WORK}/prefix)
  run(${CMAKE_COMMAND} --install ${WORK}/wbwam-build)
  run(${CMAKE_COMMAND} -S ${CONSUMERS}/consumer_find -B ${WORK}/consumer-build -G ${GENERATOR}
      -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_PREFIX_PATH=${WORK}/prefix ${launcher})
else()
  run(${CMAKE_COMMAND} -S ${CONSUMERS}/consumer_subdir -B ${WORK}/consumer-build -G ${GENERATOR}
      -DCMAKE_CXX_COMPILER=${CXX} -DWBWAM_SOURCE=${WBWAM_SOURCE} ${launcher})
endif()
run(${CMAKE_COMMAND} --build ${WORK}/consumer-build -j2)
run(${WORK}/consumer-build/consumer)
