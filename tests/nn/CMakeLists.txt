# SPDX-License-Identifier: BSD-3-Clause
wbwam_add_test(test_nn_layers SOURCES layers_test.cpp)
wbwam_add_test(test_nn_attention SOURCES attention_test.cpp)
wbwam_add_test(test_nn_block SOURCES block_test.cpp)
wbwam_add_test(test_nn_optim SOURCES optim_test.cpp)
if(TARGET wbwam::json)
  wbwam_add_test(test_nn_safetensors SOURCES safetensors_test.cpp LIBS wbwam::json)
endif()
wbwam_add_test(test_nn_no_alloc SOURCES no_alloc_test.cpp)
