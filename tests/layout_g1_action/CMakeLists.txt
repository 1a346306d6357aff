# SPDX-License-Identifier: BSD-3-Clause
wbwam_add_test(layout_g1_action_test SOURCES g1_action_test.cpp LIBS wbwam_test_alloc_counter)
