wbwam_add_test(test_backend SOURCES backend_test.cpp)
