# SPDX-License-Identifier: BSD-3-Clause
wbwam_add_test(test_masking SOURCES strategies_test.cpp video_loss_test.cpp mask_builder_test.cpp)
# Counts operator new (tests/support) and defines EIGEN_RUNTIME_NO_MALLOC.
wbwam_add_test(test_masking_no_alloc SOURCES no_alloc_test.cpp LIBS wbwam_test_alloc_counter)
