wbwam_add_compile_fail_test(compile_fail_unknown_block unknown_block.cpp "this action layout has no block with that name")
