# SPDX-License-Identifier: BSD-3-Clause
if(WBWAM_KINEMATICS_TESTS_O0)
  add_compile_options(-O0)  # see the option in the top-level CMakeLists.txt
endif()
# Kinematics tests. The Eigen-only tests always build; the KDL oracle, the generated-header drift
# check, the variant models and the CLI test need urdfdom (wbwam::urdf) and KDL.

wbwam_add_test(test_kinematics_core SOURCES reference_values_test.cpp scalar_types_test.cpp bad_input_test.cpp wrist_mount_test.cpp)
wbwam_add_test(test_kinematics_jacobian SOURCES jacobian_test.cpp)
wbwam_add_test(test_kinematics_no_malloc SOURCES no_malloc_test.cpp LIBS wbwam_test_alloc_counter)
wbwam_add_test(test_kinematics_batch SOURCES batch_test.cpp)

if(TARGET wbwam::urdf AND TARGET wbwam_urdf2hpp)
  # Variants are one generator run away: generate them at build time and test them.
  set(_gen ${CMAKE_CURRENT_BINARY_DIR}/generated/wbwam/robots)
  set(_variants g1_29dof_mode_15 g1_29dof_lock_waist_rev_1_0 g1_29dof)
  set(_variant_headers)
  foreach(v IN LISTS _variants)
    add_custom_command(OUTPUT ${_gen}/${v}.hpp
      COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen}
      COMMAND wbwam_urdf2hpp --urdf ${WBWAM_DATA_DIR}/robots/g1/${v}.urdf --name ${v} --out ${_gen}/${v}.hpp
      DEPENDS wbwam_urdf2hpp ${WBWAM_DATA_DIR}/robots/g1/${v}.urdf
      COMMENT "urdf2hpp ${v}")
    list(APPEND _variant_headers ${_gen}/${v}.hpp)
  endforeach()
  add_custom_target(wbwam_kinematics_variants DEPENDS ${_variant_headers})

  wbwam_sources_use_data(runtime_model_test.cpp kdl_oracle_test.cpp)
  wbwam_add_test(test_kinematics_urdf SOURCES variants_test.cpp runtime_model_test.cpp LIBS wbwam::urdf)
  add_dependencies(test_kinematics_urdf wbwam_kinematics_variants)
  target_include_directories(test_kinematics_urdf PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)

  # The committed headers must be exactly what the generator writes from the shipped URDFs.
  foreach(pair "g1/g1_29dof_rev_1_0.urdf:g1_29dof_rev_1_0" "wuji_hand/left.urdf:wuji_hand_left" "wuji_hand/right.urdf:wuji_hand_right")
    string(REPLACE ":" ";" pair "${pair}")
    list(GET pair 0 urdf)
    list(GET pair 1 ident)
    add_test(NAME kinematics_generated_header_${ident}
      COMMAND ${CMAKE_COMMAND} -DGENERATOR=$<TARGET_FILE:wbwam_urdf2hpp> -DURDF=${WBWAM_DATA_DIR}/robots/${urdf}
              -DNAME=${ident} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/regenerated/${ident}.hpp
              -DCOMMITTED=${CMAKE_CURRENT_SOURCE_DIR}/../../include/wbwam/robots/${ident}.hpp
              -P ${CMAKE_CURRENT_SOURCE_DIR}/check_generated.cmake)
    set_tests_properties(kinematics_generated_header_${ident} PROPERTIES LABELS unit)
  endforeach()

  # kdl_parser's CMake package drags in ROS (ament, pluginlib); find the plain library instead.
  find_package(orocos_kdl QUIET)
  find_library(WBWAM_KDL_PARSER_LIBRARY kdl_parser)
  find_path(WBWAM_KDL_PARSER_INCLUDE kdl_parser/kdl_parser.hpp)
  if(orocos_kdl_FOUND AND WBWAM_KDL_PARSER_LIBRARY AND WBWAM_KDL_PARSER_INCLUDE)
    wbwam_add_test(test_kinematics_kdl SOURCES kdl_oracle_test.cpp LIBS wbwam::urdf ${orocos_kdl_LIBRARIES} ${WBWAM_KDL_PARSER_LIBRARY})
    target_include_directories(test_kinematics_kdl SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS} ${WBWAM_KDL_PARSER_INCLUDE})
    target_include_directories(test_kinematics_kdl PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
    add_dependencies(test_kinematics_kdl wbwam_kinematics_variants)
  else()
    message(STATUS "wbwam: KDL / kdl_parser not found; the kinematics KDL oracle test is not built")
  endif()
endif()

if(TARGET wbwam_cli AND TARGET wbwam::json)
  wbwam_sources_use_data(cli_test.cpp)
  wbwam_add_test(test_kinematics_cli SOURCES cli_test.cpp LIBS wbwam::json)
  add_dependencies(test_kinematics_cli wbwam_cli)
  target_compile_definitions(test_kinematics_cli PRIVATE WBWAM_CLI_PATH="$<TARGET_FILE:wbwam_cli>")
endif()
