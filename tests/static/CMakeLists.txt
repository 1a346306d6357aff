# Each .cpp here holds only static_asserts: compiling it is the test.
file(GLOB _static_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(wbwam_static_tests OBJECT ${_static_sources})
target_link_libraries(wbwam_static_tests PRIVATE wbwam::wbwam)
wbwam_target_defaults(wbwam_static_tests)
