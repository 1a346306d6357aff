wbwam_add_test(test_layout SOURCES layout_test.cpp joint_order_test.cpp)
