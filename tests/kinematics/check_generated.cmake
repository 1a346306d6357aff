# SPDX-License-Identifier: BSD-3-Clause
# cmake -DGENERATOR= -DURDF= -DNAME= -DOUT= -DCOMMITTED= -P check_generated.cmake
# Regenerates a robot header and fails if it differs from the committed one.
get_filename_component(_dir ${OUT} DIRECTORY)
file(MAKE_DIRECTORY ${_dir})
execute_process(COMMAND ${GENERATOR} --urdf ${URDF} --name ${NAME} --out ${OUT} RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "urdf2hpp failed (${rc}) on ${URDF}: ${err}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${OUT} ${COMMITTED} RESULT_VARIABLE differ)
if(NOT differ EQUAL 0)
  message(FATAL_ERROR "${COMMITTED} drifted from ${URDF}: regenerate it with\n  urdf2hpp --urdf ${URDF} --name ${NAME} --out ${COMMITTED}\n(fresh output: ${OUT})")
endif()
message(STATUS "${COMMITTED} matches the generator output for ${URDF}")
