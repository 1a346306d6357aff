# SPDX-License-Identifier: BSD-3-Clause
add_executable(flow_sampling main.cpp)
target_link_libraries(flow_sampling PRIVATE wbwam::wbwam)
wbwam_target_defaults(flow_sampling)
