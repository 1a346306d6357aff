# SPDX-License-Identifier: BSD-3-Clause
wbwam_add_test(test_model_encoders SOURCES encoders_test.cpp)
wbwam_add_test(test_model_inference SOURCES inference_test.cpp)
wbwam_add_test(test_io_png SOURCES png_test.cpp)
wbwam_add_test(test_model_mot_teacher_forcing SOURCES mot_teacher_forcing_test.cpp)
