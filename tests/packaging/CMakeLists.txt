# SPDX-License-Identifier: BSD-3-Clause
# Two tiny consumer projects prove the package works as users consume it:
#  - find_package: wbwam is installed into a temporary prefix, then found with find_package(wbwam CONFIG).
#  - add_subdirectory: the source tree is added as a subproject (its tests and examples must stay off).
set(_common -DWBWAM_SOURCE=${PROJECT_SOURCE_DIR} -DCXX=${CMAKE_CXX_COMPILER}
            -DGENERATOR=${CMAKE_GENERATOR} -DCONSUMERS=${CMAKE_CURRENT_SOURCE_DIR})
add_test(NAME packaging_find_package
         COMMAND ${CMAKE_COMMAND} ${_common} -DMODE=find_package -DWORK=${CMAKE_CURRENT_BINARY_DIR}/find_package
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
add_test(NAME packaging_add_subdirectory
         COMMAND ${CMAKE_COMMAND} ${_common} -DMODE=add_subdirectory -DWORK=${CMAKE_CURRENT_BINARY_DIR}/add_subdirectory
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(packaging_find_package packaging_add_subdirectory PROPERTIES LABELS packaging TIMEOUT 900)
