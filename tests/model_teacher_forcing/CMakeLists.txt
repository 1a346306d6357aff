# SPDX-License-Identifier: BSD-3-Clause
# The teacher-forced training step (model/teacher_forcing.hpp, flow-matching.md §b.3).
wbwam_add_test(test_model_teacher_forcing_step SOURCES teacher_forcing_test.cpp teacher_forcing_fk_test.cpp)
# Counts operator new (tests/support) and defines EIGEN_RUNTIME_NO_MALLOC.
wbwam_add_test(test_model_teacher_forcing_no_alloc SOURCES no_alloc_test.cpp LIBS wbwam_test_alloc_counter)
