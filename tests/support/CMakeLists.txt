# Shared test support: a counting replacement of the global operator new (link it into a test that
# proves a hot call allocates nothing). Its own static library, so every replacement form is defined once.
add_library(wbwam_test_alloc_counter STATIC alloc_counter.cpp)
target_include_directories(wbwam_test_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(wbwam_test_alloc_counter PUBLIC wbwam::wbwam)  # C++20, like every test
wbwam_target_defaults(wbwam_test_alloc_counter)
