wbwam_add_test(test_core SOURCES random_test.cpp)
