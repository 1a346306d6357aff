wbwam_add_compile_fail_test(compile_fail_unknown_block unknown_block.cpp "this action layout has no block with that name")
wbwam_add_compile_fail_test(compile_fail_unknown_mask_block unknown_mask_block.cpp "this action layout has no block with that name")
wbwam_add_compile_fail_test(compile_fail_duplicate_block duplicate_block.cpp "the blocks of an action layout must have distinct names")
wbwam_add_compile_fail_test(compile_fail_not_a_layout_mask not_a_layout_mask.cpp "ActionLayout")
