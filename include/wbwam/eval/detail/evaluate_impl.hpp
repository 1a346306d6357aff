// SPDX-License-Identifier: BSD-3-Clause
#pragma once

#include <cmath>
#include <utility>

#include "wbwam/config.hpp"
#include "wbwam/layout/joint_order.hpp"

namespace wbwam::eval {

namespace detail {
template <KinematicModel Model>
std::array<int, g1::body_dof> model_joints_by_name(const Model& model) {
  std::array<int, g1::body_dof> map{};
  for (std::size_t i = 0; i < g1::body_dof; ++i) {
    int found = -1;
    for (int j = 0; j < model.nq(); ++j)
      if (model.joint_name(j) == g1::isaaclab_joint_names[i]) found = j;
    WBWAM_CHECK(found >= 0, "evaluator: expected the model to have joint '", g1::isaaclab_joint_names[i],
                "', it has not");
    map[i] = found;
  }
  return map;
}

template <KinematicModel Model>
frame_selection checked_loss_links(const Model& model) {
  const int pelvis = model.frame_id("pelvis");
  WBWAM_CHECK(model.frame_body(pelvis) < 0, "evaluator: expected 'pelvis' to be the model's root link");
  return frame_selection(model, std::span<const std::string_view>(fk_loss_links));
}

consteval bool scored_links_are_fk_loss_links() {
  for (std::size_t l = 0; l < fk_link_count; ++l)
    if (scored_links[l] != fk_loss_links[l]) return false;
  return scored_links.size() == fk_loss_links.size();
}
static_assert(scored_links_are_fk_loss_links(), "eval::scored_links must be kinematics' fk_loss_links");

inline std::string seed_range(std::uint64_t seed, int k) {
  return ::wbwam::detail::concat(seed, "..", seed + std::uint64_t(k - 1));
}
}  // namespace detail

template <KinematicModel Model>
evaluator<Model>::evaluator(evaluation_options options, const Model& model)
    : options_(options),
      model_(model),
      model_joint_(detail::model_joints_by_name(model)),
      frames_(detail::checked_loss_links(model)),
      data_(model_) {
  WBWAM_CHECK(options.executed_steps >= 1, "evaluator: expected executed_steps >= 1, got ", options.executed_steps);
  WBWAM_CHECK(options.horizon >= options.executed_steps, "evaluator: expected horizon >= executed_steps (",
              options.executed_steps, "), got ", options.horizon);
  WBWAM_CHECK(options.samples >= 1, "evaluator: expected samples (K) >= 1, got ", options.samples);
  WBWAM_CHECK(std::isfinite(options.success_threshold_mm) && options.success_threshold_mm > 0,
              "evaluator: expected a finite success threshold > 0 mm, got ", options.success_threshold_mm);
  static_assert(std::size_t(link_count) == fk_link_count, "the scored links are the FK-loss links");
  if constexpr (!CompileTimeKinematicModel<Model>) q_model_.resize(model_.nq());
  q_model_.setZero();
  truth_q_.resize(std::size_t(options.executed_steps));
  truth_p_.resize(std::size_t(options.executed_steps));
}

template <KinematicModel Model>
body_joints evaluator<Model>::joints_of(const Eigen::Ref<const Eigen::RowVectorXd>& row) {
  using L = g1_wuji_layout;
  WBWAM_CHECK(row.size() == row_dim, "evaluator: expected a row of ", row_dim, " dims, got ", row.size());
  body_joints q;
  for (std::size_t i = 0; i < g1::body_dof; ++i)
    q(index_t(i)) = row(index_t(L::offset<"body"> + i)) + g1::default_pose_sdk[std::size_t(g1::isaaclab_from_sdk[i])];
  return q;
}

template <KinematicModel Model>
link_positions evaluator<Model>::links_of(const Eigen::Ref<const Eigen::RowVectorXd>& row) {
  const body_joints q = joints_of(row);
  for (std::size_t i = 0; i < g1::body_dof; ++i) q_model_(model_joint_[i]) = typename Model::scalar_type(q(index_t(i)));
  forward_kinematics(model_, data_, q_model_, frames_);
  link_positions p;
  for (std::size_t l = 0; l < fk_link_count; ++l) p.col(index_t(l)) = frame_pose(model_, data_, frames_.ids()[l]).p.template cast<double>();
  return p;
}

template <KinematicModel Model>
void evaluator<Model>::load_truth(const demo_window& w, std::size_t index, std::string_view who) {
  check_window(w, options_.executed_steps, ::wbwam::detail::concat(who, ": held-out window ", index));
  for (index_t j = 0; j < options_.executed_steps; ++j) {
    truth_q_[std::size_t(j)] = joints_of(w.future.row(j));
    truth_p_[std::size_t(j)] = links_of(w.future.row(j));
  }
}

template <KinematicModel Model>
Eigen::MatrixXd evaluator<Model>::checked_chunk(Eigen::MatrixXd chunk, std::string_view who, std::size_t index) const {
  WBWAM_CHECK(chunk.rows() == options_.horizon && chunk.cols() == row_dim, who, ": window ", index,
              ": expected a [", options_.horizon, ", ", row_dim, "] chunk, got [", chunk.rows(), ", ", chunk.cols(), "]");
  WBWAM_CHECK(chunk.allFinite(), who, ": window ", index, ": the predicted chunk has NaN or inf");
  return chunk;
}

template <KinematicModel Model>
void evaluator<Model>::score(const Eigen::MatrixXd& chunk, metrics_accumulator& acc) {
  for (index_t j = 0; j < options_.executed_steps; ++j) {
    const body_joints q_hat = joints_of(chunk.row(j));
    const link_positions p_hat = links_of(chunk.row(j));
    acc.add_step(j, q_hat, truth_q_[std::size_t(j)], p_hat, truth_p_[std::size_t(j)]);
  }
  acc.end_window();
}

template <KinematicModel Model>
template <ChunkPredictor P>
policy_metrics evaluator<Model>::evaluate(std::span<const demo_window> windows, P&& predictor, std::string name,
                                          std::string kind) {
  const std::string who = "evaluate '" + name + "'";
  WBWAM_CHECK(!windows.empty(), who, ": expected at least one held-out window, got none");
  metrics_accumulator acc(options_.executed_steps, options_.success_threshold_mm);
  for (std::size_t i = 0; i < windows.size(); ++i) {
    const demo_window& w = windows[i];
    load_truth(w, i, who);
    const observation o{w.previous, w.state, w.text, i};
    score(checked_chunk(Eigen::MatrixXd(predictor(o)), who, i), acc);
  }
  return acc.result(std::move(name), std::move(kind), "deterministic");
}

template <KinematicModel Model>
template <SeededChunkPredictor P>
sampled_metrics evaluator<Model>::evaluate_sampled(std::span<const demo_window> windows, P&& predictor,
                                                   std::string name, std::string kind) {
  const std::string who = "evaluate_sampled '" + name + "'";
  WBWAM_CHECK(!windows.empty(), who, ": expected at least one held-out window, got none");
  const int k = options_.samples;
  std::vector<metrics_accumulator> per_seed(std::size_t(k),
                                            metrics_accumulator(options_.executed_steps, options_.success_threshold_mm));
  metrics_accumulator mean_acc(options_.executed_steps, options_.success_threshold_mm);
  Eigen::MatrixXd mean(options_.horizon, row_dim);
  for (std::size_t i = 0; i < windows.size(); ++i) {
    const demo_window& w = windows[i];
    load_truth(w, i, who);
    const observation o{w.previous, w.state, w.text, i};
    mean.setZero();
    for (int s = 0; s < k; ++s) {
      const Eigen::MatrixXd chunk =
          checked_chunk(Eigen::MatrixXd(predictor(o, options_.seed + std::uint64_t(s))), who, i);
      score(chunk, per_seed[std::size_t(s)]);
      mean += chunk;
    }
    mean /= double(k);
    score(mean, mean_acc);
  }
  const std::string range = detail::seed_range(options_.seed, k);
  sampled_metrics out;
  out.single = per_seed.front().result(name, kind, ::wbwam::detail::concat("seed ", options_.seed));
  out.chunk_mean = mean_acc.result(name, kind, ::wbwam::detail::concat("mean of ", k, " chunks (seeds ", range, ")"));
  std::vector<policy_metrics> each;
  for (int s = 0; s < k; ++s)
    each.push_back(per_seed[std::size_t(s)].result(name, kind, ::wbwam::detail::concat("seed ", options_.seed + std::uint64_t(s))));
  out.seed_mean = mean_of(each, std::move(name), std::move(kind),
                          ::wbwam::detail::concat("mean over ", k, " seeds (", range, ")"));
  return out;
}

template <KinematicModel Model>
evaluation_table evaluator<Model>::make_table(std::string split) const {
  evaluation_table t;
  t.options = options_;
  if constexpr (requires { model_.name(); })
    t.fk_model = std::string(model_.name());
  t.split = std::move(split);
  return t;
}

}  // namespace wbwam::eval
