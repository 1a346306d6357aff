// SPDX-License-Identifier: BSD-3-Clause
// The evaluation as a library function (docs/eval.md): run a chunk predictor on held-out
// demonstration windows and compare the executed steps with the recording — joint RMSE [rad] over
// the 29 body joints, the position error [mm] of the 13 FK-loss links in the pelvis frame
// (kinematics/fk_loss.hpp `fk_loss_links`, forward kinematics of the compile-time G1 rev_1_0 by
// default), and the success rate. A seeded predictor is reported as the reference deploys it (one
// fixed seed, 42) and as the mean of K sampled chunks, side by side.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "wbwam/eval/metrics.hpp"
#include "wbwam/eval/observation.hpp"
#include "wbwam/kinematics/fk_loss.hpp"
#include "wbwam/kinematics/forward_kinematics.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"

namespace wbwam::eval {

/// The three rows of a sampling predictor: the fixed seed alone (`options.seed`), the element-wise
/// mean of the K chunks of seeds seed … seed+K−1 (evaluated as one chunk), and the mean of the K
/// single-seed metrics (how good one random draw is on average; `single` is its first seed).
struct sampled_metrics {
  policy_metrics single, chunk_mean, seed_mean;
};

/// The evaluator (Pinocchio's Model + Data in one): the kinematic model, the name-resolved maps
/// (IsaacLab joint i → model joint, loss link l → model frame) and the FK workspace. Cold
/// construction allocates; evaluation allocates only the predictors' chunks.
template <KinematicModel Model = robots::g1_29dof_rev_1_0<double>>
class evaluator {
 public:
  /// Throws wbwam::error for bad options (horizon < executed_steps, executed_steps < 1, samples < 1,
  /// non-finite or non-positive threshold) or a model without the 29 G1 body joints (by name), the
  /// 13 loss links, or `pelvis` as its root.
  explicit evaluator(evaluation_options options = {}, const Model& model = Model{});

  const evaluation_options& options() const { return options_; }
  const Model& model() const { return model_; }

  /// The absolute body joints of a 96-D row, IsaacLab order: q = Δq + q_default (g1/joint_order.hpp).
  static body_joints joints_of(const Eigen::Ref<const Eigen::RowVectorXd>& row);
  /// The 13 loss links' positions in the pelvis frame [m] for the body joints of a 96-D row.
  link_positions links_of(const Eigen::Ref<const Eigen::RowVectorXd>& row);

  /// Scores a deterministic predictor on `windows` (each with at least executed_steps future rows;
  /// a predicted chunk must be [horizon, 96] and finite). Throws wbwam::error naming the entry and
  /// the window otherwise.
  template <ChunkPredictor P>
  policy_metrics evaluate(std::span<const demo_window> windows, P&& predictor, std::string name,
                          std::string kind = "baseline");

  /// Scores a seeded predictor: K = options.samples calls per window with seeds seed … seed+K−1.
  template <SeededChunkPredictor P>
  sampled_metrics evaluate_sampled(std::span<const demo_window> windows, P&& predictor, std::string name,
                                   std::string kind = "policy");

  /// An empty table carrying this evaluator's options and model name.
  evaluation_table make_table(std::string split) const;

 private:
  using configuration = std::conditional_t<CompileTimeKinematicModel<Model>, typename Model::configuration_type,
                                           Eigen::Matrix<typename Model::scalar_type, Eigen::Dynamic, 1>>;
  void load_truth(const demo_window& w, std::size_t index, std::string_view who);
  void score(const Eigen::MatrixXd& chunk, metrics_accumulator& acc);
  Eigen::MatrixXd checked_chunk(Eigen::MatrixXd chunk, std::string_view who, std::size_t index) const;

  evaluation_options options_;
  Model model_;
  std::array<int, g1::body_dof> model_joint_{};
  frame_selection frames_;
  typename Model::data_type data_;
  configuration q_model_;
  std::vector<body_joints> truth_q_;
  std::vector<link_positions> truth_p_;
};

}  // namespace wbwam::eval

#include "wbwam/eval/detail/evaluate_impl.hpp"
