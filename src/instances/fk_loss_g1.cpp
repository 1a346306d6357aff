// SPDX-License-Identifier: BSD-3-Clause
// G1's FK loss for the default model at double (the extern declarations at the end of
// kinematics/fk_loss.hpp): the loss model, its workspace and the loss-and-gradient kernel that the
// Stage III training step, the trainer, the evaluation and the `wbwam fk-loss` tool call.
#include "wbwam/kinematics/fk_loss.hpp"
#include "wbwam/robots/g1.hpp"

namespace wbwam {
template class fk_loss_model<robots::g1<double>>;
template struct fk_loss_data<robots::g1<double>>;
template fk_loss_result<double, fk_group_count> fk_loss_value_and_gradient(const fk_loss_model<robots::g1<double>>&,
                                                                           fk_loss_data<robots::g1<double>>&,
                                                                           const fk_loss_batch<double>&,
                                                                           double*);
}  // namespace wbwam
