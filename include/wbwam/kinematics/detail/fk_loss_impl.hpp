// SPDX-License-Identifier: BSD-3-Clause
// Implementation of kinematics/fk_loss.hpp.
//
// Gradient: for a body j with root-frame axis ω_j and origin o_j, the geometric Jacobian gives
//   ∂L/∂q_j = Σ_{links l below j} [ f_l · (ω_j × (p̂_l − o_j)) + τ_l · ω_j ]
//           = ω_j · ( M_j − o_j × F_j ),   F_j = Σ f_l,  M_j = Σ (p̂_l × f_l + τ_l),
// with f_l = ∂L/∂p̂_l = c_pos · 2(p̂_l − p_l) and τ_l = c_ori · ∂θ²/∂δ = −2 c_ori · Log(R_l R̂_lᵀ)
// (a rotation δ of R̂_l in the root frame). F and M are summed over subtrees in one reverse pass
// over the bodies, so the whole gradient costs O(nq) per configuration instead of 13 Jacobians.
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace wbwam {
namespace detail {

/// The link set's links as a compile-time frame selection of a generated model (what frame_set
/// is for a list of names): `ids` in link order, `bodies` the union of their chains. A generated
/// model without one of the links does not compile.
template <class Spec, class Links>
struct fk_loss_frame_set {
  using spec = Spec;
  static constexpr std::size_t size = Links::links.size();
  static constexpr std::array<int, size> ids = [] {
    std::array<int, size> f{};
    for (std::size_t k = 0; k < size; ++k) f[k] = spec_frame_index<Spec>(Links::links[k]);
    return f;
  }();
  static_assert(
      [] {
        for (int f : ids)
          if (f < 0) return false;
        return true;
      }(),
      "fk_loss: every link of the FK-loss link set must be a frame (link name) of the model");
  static constexpr std::array<bool, Spec::joints.size()> bodies = needed_bodies<Spec>(ids);
};

/// FK of the loss links: the unrolled compile-time frame list for generated models, the run-time
/// selection otherwise.
template <KinematicModel Model, class Links, class Data, class Q>
inline void fk_loss_forward(const fk_loss_model<Model, Links>& loss, Data& data, const Q& q) {
  if constexpr (CompileTimeKinematicModel<Model>) {
    check_configuration(loss.model(), q);
    forward_kinematics_frames(loss.model(), data, q.derived(), fk_loss_frame_set<typename Model::spec, Links>{});
  } else {
    forward_kinematics(loss.model(), data, q, loss.frames());
  }
}


/// Largest accepted un-normalized joint angle (the simd sin/cos is accurate to a few ulp up to here).
inline constexpr double fk_loss_max_angle = 1e5;

/// The exact error of the lane path's input gathering (cold): the same checks, in the same order,
/// as the scalar path.
template <KinematicModel Model, class Links>
[[gnu::cold, gnu::noinline]] void fk_loss_lane_input_error(const fk_loss_model<Model, Links>& loss, const fk_loss_data<Model, Links>& data,
                                                          const fk_loss_batch<double>& batch, index_t b, index_t t,
                                                          double sigma, const double* zero) {
  const normalizer& norm = loss.action_normalizer();
  const auto& p = loss.parameters();
  const index_t T = batch.horizon, D = batch.dim, off = loss.body_offset(), bt = b * T + t, r = norm.stats_row(t);
  constexpr index_t J = index_t(Links::joints.size());
  for (index_t k = 0; k < J; ++k) {
    if (!data.valid_joint[std::size_t(t * J + k)]) continue;
    const index_t d = off + k;
    const double y = batch.y_sigma[bt * D + d], v = batch.v_hat[bt * D + d];
    WBWAM_CHECK(std::isfinite(y) && std::isfinite(v), "fk_loss y_sigma/v_hat[", b, ", ", t, ", ", d,
                "]: expected finite, got ", y, " / ", v);
    const double q_zero = zero ? zero[k] : p.joint_zero[std::size_t(k)];
    const double qh = (y - sigma * v - norm.offset()(r, d)) / norm.scale()(r, d) + q_zero;
    WBWAM_CHECK(std::abs(qh) <= fk_loss_max_angle, "fk_loss: expected |q_hat| <= 1e5 rad, got ", qh, " at [", b, ", ",
                t, "] joint '", Links::joints[std::size_t(k)], "'");
  }
}

/// The reverse pass on lanes, unrolled over the compile-time tree (children before parents):
/// dq_j = ω_j · (M_j − o_j × F_j), then F, M handed to the parent.
template <class Links, class Model, class Lanes>
[[gnu::always_inline]] inline void fk_loss_reverse_lanes(Lanes& ln) {
  using lane = typename Lanes::lane;
  constexpr std::size_t n = std::size_t(Model::compile_time_nq);
  [&]<std::size_t... I>(std::index_sequence<I...>) {
    (
        [&] {
          constexpr int j = Model::compile_time_eval_order[n - 1 - I];
          if constexpr (!Links::bodies[std::size_t(j)]) {
            ln.dq[std::size_t(j)] = lane(0.0);
          } else {
            constexpr joint_spec js = Model::spec::joints[std::size_t(j)];
            const transform<lane>& X_j = ln.predicted.X_root_body[std::size_t(j)];
            vector3<lane> omega;
            axis_in_parent<js.axis>(X_j.R, ln.model.joint_axis(j), omega);
            const vector3<lane>& F = ln.force[std::size_t(j)];
            const vector3<lane>& M = ln.moment[std::size_t(j)];
            const lane m0 = M(0) - (X_j.p(1) * F(2) - X_j.p(2) * F(1));
            const lane m1 = M(1) - (X_j.p(2) * F(0) - X_j.p(0) * F(2));
            const lane m2 = M(2) - (X_j.p(0) * F(1) - X_j.p(1) * F(0));
            ln.dq[std::size_t(j)] = fma(omega(0), m0, fma(omega(1), m1, omega(2) * m2));
            if constexpr (js.parent >= 0) {
              for (int r = 0; r < 3; ++r) {
                ln.force[std::size_t(js.parent)](r) += F(r);
                ln.moment[std::size_t(js.parent)](r) += M(r);
              }
            }
          }
        }(),
        ...);
  }(std::make_index_sequence<n>{});
}

/// Pass 2 of one sample on simd lanes: W consecutive chunk steps share one FK evaluation, one
/// error pass and one reverse pass, all on packets (sqrt and atan2 included).
template <KinematicModel Model, class Links, std::size_t G>
void fk_loss_pass2_lanes(const fk_loss_model<Model, Links>& loss, fk_loss_data<Model, Links>& data,
                         const fk_loss_batch<double>& batch, index_t b, double sigma, const double* zero,
                         const std::array<double, G>& c_pos, const std::array<double, G>& c_ori,
                         std::array<double, G>& S_pos, std::array<double, G>& S_ori, double* grad_v_hat) {
  constexpr std::size_t W = fk_loss_lane_width;
  using lane = simd<W>;
  using links = fk_loss_frame_set<typename Model::spec, Links>;
  auto& ln = data.lanes;
  const normalizer& norm = loss.action_normalizer();
  const auto& p = loss.parameters();
  const auto& scale = norm.scale();
  const auto& offset = norm.offset();
  const index_t T = batch.horizon, D = batch.dim, off = loss.body_offset();
  constexpr std::size_t nJ = Links::joints.size();
  constexpr index_t J = index_t(nJ);
  constexpr index_t L = index_t(Links::links.size());
  static_assert(std::size_t(Model::compile_time_nq) == nJ,
                "fk_loss: the model must have exactly the joints of the FK-loss link set");
  const bool orient = p.orientation_weight > 0;
  std::array<double, nJ> q_zero;
  for (index_t k = 0; k < J; ++k) q_zero[std::size_t(k)] = zero ? zero[k] : p.joint_zero[std::size_t(k)];
  std::array<lane, G> sum_pos, sum_ori;
  sum_pos.fill(lane(0.0));
  sum_ori.fill(lane(0.0));

  for (index_t t0 = 0; t0 < T; t0 += index_t(W)) {
    const index_t n = std::min<index_t>(index_t(W), T - t0);
    bool any_link = false;
    for (index_t i = 0; i < n; ++i)
      for (index_t l = 0; l < L; ++l) any_link = any_link || data.valid_link[std::size_t((t0 + i) * L + l)];
    if (!any_link) continue;
    // Gather: lane i = step t0 + i (a short tail repeats its last step; its lanes are masked off).
    alignas(8 * W) double qh_lanes[nJ][W], qt_lanes[nJ][W];
    for (std::size_t i = 0; i < W; ++i) {
      const index_t t = t0 + std::min<index_t>(index_t(i), n - 1), bt = b * T + t, r = norm.stats_row(t);
      const bool live = index_t(i) < n;
      const double* y = batch.y_sigma + bt * D + off;
      const double* v = batch.v_hat + bt * D + off;
      const double* tg = batch.target + bt * J;
      const double* sc = &scale(r, off);
      const double* of = &offset(r, off);
      const std::uint8_t* ok = data.valid_joint.data() + t * J;
      double qh[nJ], qt[nJ];
      bool in_range = true;  // false for NaN/inf inputs too: the exact error is found in the cold path
      for (index_t k = 0; k < J; ++k) {
        const bool use = live && ok[k] != 0;
        const double h = (y[k] - sigma * v[k] - of[k]) / sc[k] + q_zero[std::size_t(k)];
        in_range &= !use || std::abs(h) <= fk_loss_max_angle;
        qh[k] = use ? h : 0.0;
        qt[k] = use ? tg[k] + q_zero[std::size_t(k)] : 0.0;
      }
      if (!in_range) [[unlikely]]
        fk_loss_lane_input_error(loss, data, batch, b, t, sigma, zero);
      for (index_t k = 0; k < J; ++k) {
        const std::size_t j = std::size_t(loss.model_joint(std::size_t(k)));
        qh_lanes[j][i] = qh[k];
        qt_lanes[j][i] = qt[k];
      }
    }
    for (std::size_t j = 0; j < nJ; ++j) {
      ln.q_hat(Eigen::Index(j)) = lane::load(qh_lanes[j]);
      ln.q(Eigen::Index(j)) = lane::load(qt_lanes[j]);
    }
    forward_kinematics_frames(ln.model, ln.predicted, ln.q_hat, links{});
    forward_kinematics_frames(ln.model, ln.target, ln.q, links{});
    if (grad_v_hat != nullptr)
      for (std::size_t j = 0; j < ln.force.size(); ++j) {
        ln.force[j].setConstant(lane(0.0));
        ln.moment[j].setConstant(lane(0.0));
      }
    for (index_t l = 0; l < L; ++l) {
      alignas(8 * W) double on[W];
      bool any = false;
      for (std::size_t i = 0; i < W; ++i) {
        on[i] = index_t(i) < n && data.valid_link[std::size_t((t0 + index_t(i)) * L + l)] ? 1.0 : 0.0;
        any = any || on[i] != 0;
      }
      if (!any) continue;
      const lane mask = lane::load(on);
      const std::size_t g = std::size_t(Links::link_groups[std::size_t(l)]);
      const int f = loss.link_frame(std::size_t(l));
      const transform<lane>& X_hat = ln.predicted.X_root_frame[std::size_t(f)];
      const transform<lane>& X = ln.target.X_root_frame[std::size_t(f)];
      const lane e0 = X_hat.p(0) - X.p(0), e1 = X_hat.p(1) - X.p(1), e2 = X_hat.p(2) - X.p(2);
      sum_pos[g] = fma(mask, fma(e0, e0, fma(e1, e1, e2 * e2)), sum_pos[g]);
      lane k0(0.0), k1(0.0), k2(0.0), tau_factor(0.0);
      if (orient) {
        const matrix3<lane> M = lane_transpose_mul(X_hat.R, X.R);
        k0 = M(2, 1) - M(1, 2);
        k1 = M(0, 2) - M(2, 0);
        k2 = M(1, 0) - M(0, 1);
        const lane kn = sqrt(fma(k0, k0, fma(k1, k1, k2 * k2)));
        const lane cosine = lane(0.5) * (M(0, 0) + M(1, 1) + M(2, 2) - lane(1.0));
        const lane theta = atan2_nonnegative(lane(0.5) * kn, cosine);
        sum_ori[g] = fma(mask, theta * theta, sum_ori[g]);
        // on && kn > 0 ? −2 c_ori θ / kn : 0   (kn = 0 only at θ = 0, where the torque is 0)
        alignas(8 * W) double kn_l[W];
        kn.store(kn_l);
        alignas(8 * W) double safe[W], live[W];
        for (std::size_t i = 0; i < W; ++i) {
          live[i] = kn_l[i] > 0 ? on[i] : 0.0;
          safe[i] = kn_l[i] > 0 ? kn_l[i] : 1.0;
        }
        tau_factor = lane(-2.0 * c_ori[g]) * theta / lane::load(safe) * lane::load(live);
      }
      const int body = Model::frame_body(f);
      if (grad_v_hat != nullptr && body >= 0) {
        const lane scale_f = lane(2.0 * c_pos[g]) * mask;
        const lane f0 = scale_f * e0, f1 = scale_f * e1, f2 = scale_f * e2;
        vector3<lane>& F = ln.force[std::size_t(body)];
        vector3<lane>& Mo = ln.moment[std::size_t(body)];
        F(0) += f0;
        F(1) += f1;
        F(2) += f2;
        Mo(0) += X_hat.p(1) * f2 - X_hat.p(2) * f1;
        Mo(1) += X_hat.p(2) * f0 - X_hat.p(0) * f2;
        Mo(2) += X_hat.p(0) * f1 - X_hat.p(1) * f0;
        if (orient) {
          const lane s0 = tau_factor * k0, s1 = tau_factor * k1, s2 = tau_factor * k2;
          for (int r = 0; r < 3; ++r) Mo(r) += fma(X_hat.R(r, 0), s0, fma(X_hat.R(r, 1), s1, X_hat.R(r, 2) * s2));
        }
      }
    }
    if (grad_v_hat == nullptr) continue;
    fk_loss_reverse_lanes<links, typename fk_loss_lanes<Model>::lane_model>(ln);
    alignas(8 * W) double dq[nJ][W];
    for (std::size_t j = 0; j < nJ; ++j) ln.dq[j].store(dq[j]);
    for (index_t i = 0; i < n; ++i) {
      const index_t t = t0 + i, bt = b * T + t, r = norm.stats_row(t);
      const double* sc = &scale(r, off);
      double* gr = grad_v_hat + bt * D + off;
      const std::uint8_t* ok = data.valid_joint.data() + t * J;
      for (index_t k = 0; k < J; ++k)
        if (ok[k]) gr[k] = -sigma / sc[k] * dq[std::size_t(loss.model_joint(std::size_t(k)))][std::size_t(i)];
    }
  }
  for (std::size_t g = 0; g < G; ++g)
    for (std::size_t i = 0; i < W; ++i) {
      S_pos[g] += sum_pos[g][i];
      S_ori[g] += sum_ori[g][i];
    }
}

}  // namespace detail

template <KinematicModel Model, FkLossLinkSet Links>
fk_loss_model<Model, Links>::fk_loss_model(const Model& model, const normalizer& action_normalizer,
                                           const parameters_type& parameters, index_t body_offset)
    : model_(model),
      normalizer_(action_normalizer),
      parameters_(parameters),
      body_offset_(body_offset),
      frames_(model, std::span<const int>()) {  // the links are resolved below, after the joint checks
  constexpr std::size_t J = joint_count;
  const parameters_type& p = parameters_;
  WBWAM_CHECK(std::isfinite(p.weight) && p.weight >= 0, "fk_loss weight: expected finite and >= 0, got ", p.weight);
  WBWAM_CHECK(std::isfinite(p.position_scale) && p.position_scale > 0,
              "fk_loss position_scale: expected finite and > 0, got ", p.position_scale);
  WBWAM_CHECK(std::isfinite(p.orientation_weight) && p.orientation_weight >= 0,
              "fk_loss orientation_weight: expected finite and >= 0, got ", p.orientation_weight);
  WBWAM_CHECK(std::isfinite(p.orientation_scale) && p.orientation_scale > 0,
              "fk_loss orientation_scale: expected finite and > 0, got ", p.orientation_scale);
  for (std::size_t g = 0; g < group_count; ++g)
    WBWAM_CHECK(std::isfinite(p.group_weights[g]) && p.group_weights[g] >= 0, "fk_loss group weight '",
                Links::group_names[g], "': expected finite and >= 0, got ", p.group_weights[g]);
  WBWAM_CHECK(std::isfinite(p.clip_threshold) && p.clip_threshold > 0,
              "fk_loss clip_threshold: expected finite and > 0, got ", p.clip_threshold);
  for (std::size_t i = 0; i < J; ++i)
    WBWAM_CHECK(std::isfinite(p.joint_zero[i]), "fk_loss joint_zero['", Links::joints[i],
                "']: expected finite, got ", p.joint_zero[i]);
  WBWAM_CHECK(action_normalizer.mode() == norm_mode::q01_q99, "fk_loss: expected a q01/q99 action normalizer, got ",
              to_string(action_normalizer.mode()));
  WBWAM_CHECK(body_offset >= 0 && action_normalizer.dim() >= body_offset + index_t(J),
              "fk_loss: expected normalizer stats covering dims [", body_offset, ", ", body_offset + index_t(J),
              "), got ", action_normalizer.dim(), " dims");
  WBWAM_CHECK_SIZE(model.nq(), int(J), "fk_loss: model moving-joint count (the link set's joints)");
  for (std::size_t i = 0; i < J; ++i) {
    int found = -1;
    for (int j = 0; j < model.nq(); ++j)
      if (model.joint_name(j) == Links::joints[i]) found = j;
    WBWAM_CHECK(found >= 0, "fk_loss: expected the model to have joint '", Links::joints[i], "', it has not");
    model_joint_[i] = found;
  }
  const int root = model.frame_id(Links::root_link);
  WBWAM_CHECK(model.frame_body(root) < 0, "fk_loss: expected '", Links::root_link, "' to be the model's root link");
  for (std::size_t l = 0; l < link_count; ++l) {
    link_frame_[l] = model.frame_id(Links::links[l]);
    chain_mask_[l] = 0;
    for (int b = model.frame_body(link_frame_[l]); b >= 0; b = model.parent(b))
      for (std::size_t i = 0; i < J; ++i)
        if (model_joint_[i] == b) chain_mask_[l] |= std::uint64_t(1) << i;
  }
  frames_ = frame_selection(model, std::span<const int>(link_frame_.data(), link_frame_.size()));
}

template <KinematicModel Model, FkLossLinkSet Links>
fk_loss_data<Model, Links>::fk_loss_data(const fk_loss_model<Model, Links>& loss, index_t max_batch_, index_t max_horizon_)
    : max_batch(max_batch_),
      max_horizon(max_horizon_),
      predicted(loss.model()),
      target(loss.model()),
      q_hat(loss.model().nq()),
      q(loss.model().nq()),
      force(std::size_t(loss.model().nq())),
      moment(std::size_t(loss.model().nq())),
      valid_joint(std::size_t(max_horizon_) * Links::joints.size()),
      valid_link(std::size_t(max_horizon_) * Links::links.size()),
      lanes(loss.model()) {
  WBWAM_CHECK(max_batch_ > 0 && max_horizon_ > 0, "fk_loss_data: expected a positive batch and horizon, got ",
              max_batch_, " x ", max_horizon_);
}

template <KinematicModel Model, FkLossLinkSet Links>
fk_loss_result<typename Model::scalar_type, Links::group_names.size()> fk_loss_value_and_gradient(
    const fk_loss_model<Model, Links>& loss, fk_loss_data<Model, Links>& data,
    const fk_loss_batch<typename Model::scalar_type>& batch, typename Model::scalar_type* grad_v_hat) {
  using Scalar = typename Model::scalar_type;
  constexpr std::size_t G = Links::group_names.size();
  using std::abs;
  using std::sqrt;
  const Model& model = loss.model();
  const normalizer& norm = loss.action_normalizer();
  const auto& p = loss.parameters();
  const index_t B = batch.batch, T = batch.horizon, D = batch.dim, off = loss.body_offset();
  constexpr index_t J = index_t(Links::joints.size());
  constexpr index_t L = index_t(Links::links.size());

  WBWAM_CHECK(B > 0 && T > 0, "fk_loss batch: expected B > 0 and T > 0, got [", B, ", ", T, "]");
  WBWAM_CHECK(D >= off + J, "fk_loss batch: expected dim >= ", off + J, " (the loss's joint dims), got ", D);
  WBWAM_CHECK(B <= data.max_batch && T <= data.max_horizon, "fk_loss: workspace sized for [", data.max_batch, ", ",
              data.max_horizon, "], got a batch of [", B, ", ", T, "]");
  WBWAM_CHECK(!norm.step_wise() || T <= norm.horizon(), "fk_loss: step-wise stats have horizon ", norm.horizon(),
              ", shorter than the action horizon ", T);
  WBWAM_CHECK(batch.v_hat && batch.y_sigma && batch.sigma && batch.target && batch.action_dim_is_pad &&
                  batch.action_is_pad && batch.timestep_weight,
              "fk_loss batch: expected v_hat, y_sigma, sigma, target, action_dim_is_pad, action_is_pad and "
              "timestep_weight, got a null pointer");
  if (grad_v_hat != nullptr)
    for (index_t k = 0; k < B * T * D; ++k) grad_v_hat[k] = Scalar(0);

  const auto& scale = norm.scale();
  const auto& offset = norm.offset();
  const double thr = p.clip_threshold;
  const bool orient = p.orientation_weight > 0;
  const double inv_ps2 = 1.0 / (p.position_scale * p.position_scale);
  const double inv_os2 = 1.0 / (p.orientation_scale * p.orientation_scale);
  const std::span<const int> order = model.eval_order();
  const std::span<const char> evaluated = loss.frames().bodies();

  fk_loss_result<Scalar, G> result;
  basic_fk_loss_metrics<G>& m = result.metrics;
  Scalar loss_position(0), loss_orientation(0);
  std::array<double, G> valid_total{};

  for (index_t b = 0; b < B; ++b) {
    const Scalar sigma = batch.sigma[b];
    const Scalar w_tau = batch.timestep_weight[b];
    WBWAM_CHECK(is_finite(sigma), "fk_loss sigma[", b, "]: expected finite, got ", value_of(sigma));
    WBWAM_CHECK(is_finite(w_tau), "fk_loss timestep_weight[", b, "]: expected finite, got ", value_of(w_tau));
    const Scalar* zero = batch.joint_zero ? batch.joint_zero + b * J : nullptr;

    // Pass 1: which joints and links count (masks and target clipping only; no FK needed).
    std::array<index_t, G> count{};
    index_t clipped = 0, usable = 0;
    for (index_t t = 0; t < T; ++t) {
      const index_t bt = b * T + t, r = norm.stats_row(t);
      const bool step_pad = batch.action_is_pad[bt] != 0;
      for (index_t i = 0; i < J; ++i) {
        const index_t d = off + i;
        bool ok = !step_pad && batch.action_dim_is_pad[bt * D + d] == 0;
        if (ok) {
          const Scalar x = batch.target[bt * J + i];
          WBWAM_CHECK(is_finite(x), "fk_loss target[", b, ", ", t, ", ", i, "] ('", Links::joints[std::size_t(i)],
                      "'): expected finite, got ", value_of(x));
          ++usable;
          if (abs(value_of(x) * scale(r, d) + offset(r, d)) > thr) {
            ++clipped;
            ok = false;
          }
        }
        data.valid_joint[std::size_t(t * J + i)] = ok;
      }
      std::uint64_t excluded = 0;  // bit i: joint i is invalid or clipped at this step
      for (index_t i = 0; i < J; ++i)
        if (!data.valid_joint[std::size_t(t * J + i)]) excluded |= std::uint64_t(1) << i;
      for (index_t l = 0; l < L; ++l) {
        const bool ok = (loss.chain_mask(std::size_t(l)) & excluded) == 0;
        data.valid_link[std::size_t(t * L + l)] = ok;
        if (ok) ++count[std::size_t(Links::link_groups[std::size_t(l)])];
      }
    }
    if (zero != nullptr)
      for (index_t i = 0; i < J; ++i)
        WBWAM_CHECK(is_finite(zero[i]), "fk_loss joint_zero[", b, ", ", i, "]: expected finite, got ", value_of(zero[i]));

    std::array<Scalar, G> c_pos, c_ori, S_pos, S_ori;
    for (std::size_t g = 0; g < G; ++g) {
      const double n = double(count[g] > 0 ? count[g] : 1);
      c_pos[g] = Scalar(p.weight * p.group_weights[g] * inv_ps2 / (double(B) * n)) * w_tau;
      c_ori[g] = Scalar(p.weight * p.orientation_weight * p.group_weights[g] * inv_os2 / (double(B) * n)) * w_tau;
      S_pos[g] = Scalar(0);
      S_ori[g] = Scalar(0);
    }

    // Pass 2: FK of q̂ and q at every step, errors, and the reverse pass for the gradient.
    if constexpr (detail::fk_loss_use_lanes<Model>) {
      detail::fk_loss_pass2_lanes(loss, data, batch, b, sigma, zero, c_pos, c_ori, S_pos, S_ori, grad_v_hat);
    } else {
      for (index_t t = 0; t < T; ++t) {
        const index_t bt = b * T + t, r = norm.stats_row(t);
        bool any_link = false;
        for (index_t l = 0; l < L; ++l) any_link = any_link || data.valid_link[std::size_t(t * L + l)];
        if (!any_link) continue;  // nothing to compare at this step; gradient stays 0
        for (index_t i = 0; i < J; ++i) {
          const int j = loss.model_joint(std::size_t(i));
          if (!data.valid_joint[std::size_t(t * J + i)]) {
            data.q_hat(j) = Scalar(0);
            data.q(j) = Scalar(0);
            continue;
          }
          const index_t d = off + i;
          const Scalar y = batch.y_sigma[bt * D + d], v = batch.v_hat[bt * D + d];
          WBWAM_CHECK(is_finite(y) && is_finite(v), "fk_loss y_sigma/v_hat[", b, ", ", t, ", ", d,
                      "]: expected finite, got ", value_of(y), " / ", value_of(v));
          const Scalar q_zero = zero ? zero[i] : Scalar(p.joint_zero[std::size_t(i)]);
          const Scalar x0_hat = y - sigma * v;
          data.q_hat(j) = (x0_hat - Scalar(offset(r, d))) / Scalar(scale(r, d)) + q_zero;
          WBWAM_CHECK(abs(value_of(data.q_hat(j))) <= detail::fk_loss_max_angle, "fk_loss: expected |q_hat| <= 1e5 rad, got ",
                      value_of(data.q_hat(j)), " at [", b, ", ", t, "] joint '", Links::joints[std::size_t(i)], "'");
          data.q(j) = batch.target[bt * J + i] + q_zero;
        }
        detail::fk_loss_forward(loss, data.predicted, data.q_hat);
        detail::fk_loss_forward(loss, data.target, data.q);
        if (grad_v_hat != nullptr)
          for (std::size_t j = 0; j < data.force.size(); ++j) {
            data.force[j].setZero();
            data.moment[j].setZero();
          }
        for (index_t l = 0; l < L; ++l) {
          if (!data.valid_link[std::size_t(t * L + l)]) continue;
          const std::size_t g = std::size_t(Links::link_groups[std::size_t(l)]);
          const int f = loss.link_frame(std::size_t(l));
          const transform<Scalar>& X_hat = data.predicted.X_root_frame[std::size_t(f)];
          const transform<Scalar>& X = data.target.X_root_frame[std::size_t(f)];
          const vector3<Scalar> e = X_hat.p - X.p;
          S_pos[g] += e.squaredNorm();
          vector3<Scalar> tau = vector3<Scalar>::Zero();
          if (orient) {
            vector3<Scalar> dtheta2;
            S_ori[g] += detail::geodesic_squared_and_gradient(X_hat.R, X.R, dtheta2);
            tau = c_ori[g] * dtheta2;
          }
          const int body = model.frame_body(f);
          if (grad_v_hat != nullptr && body >= 0) {
            const vector3<Scalar> force = (Scalar(2) * c_pos[g]) * e;
            data.force[std::size_t(body)] += force;
            data.moment[std::size_t(body)] += X_hat.p.cross(force) + tau;
          }
        }
        if (grad_v_hat == nullptr) continue;
        for (std::size_t k = order.size(); k-- > 0;) {
          const int j = order[k];
          Scalar dq(0);
          if (evaluated[std::size_t(j)]) {
            const transform<Scalar>& X_j = data.predicted.X_root_body[std::size_t(j)];
            const vector3<Scalar> omega = X_j.R * model.joint_axis(j);
            dq = omega.dot(data.moment[std::size_t(j)] - X_j.p.cross(data.force[std::size_t(j)]));
            const int parent = model.parent(j);
            if (parent >= 0) {
              data.force[std::size_t(parent)] += data.force[std::size_t(j)];
              data.moment[std::size_t(parent)] += data.moment[std::size_t(j)];
            }
          }
          data.q_hat(j) = dq;  // q̂ is no longer needed: reuse it for ∂L/∂q̂ (model order)
        }
        for (index_t i = 0; i < J; ++i) {
          if (!data.valid_joint[std::size_t(t * J + i)]) continue;
          const index_t d = off + i;
          // x̂0 = y − σ v̂,  q̂ = (x̂0 − offset)/scale + zero  ⇒  ∂q̂/∂v̂ = −σ/scale.
          grad_v_hat[bt * D + d] = -sigma / Scalar(scale(r, d)) * data.q_hat(loss.model_joint(std::size_t(i)));
        }
      }

    }

    // Per-sample terms and metrics (reference: count.clamp_min(1), RMSE averaged over samples).
    Scalar P(0), O(0);
    for (std::size_t g = 0; g < G; ++g) {
      const double n = double(count[g] > 0 ? count[g] : 1);
      const Scalar mean_pos = S_pos[g] / Scalar(n), mean_ori = S_ori[g] / Scalar(n);
      P += Scalar(p.group_weights[g] * inv_ps2) * mean_pos;
      O += Scalar(p.group_weights[g] * inv_os2) * mean_ori;
      m.rmse_m[g] += std::sqrt(double(value_of(mean_pos))) / double(B);
      m.orientation_rmse_deg[g] += std::sqrt(double(value_of(mean_ori))) * (180.0 / std::numbers::pi) / double(B);
      valid_total[g] += double(count[g]);
    }
    loss_position += w_tau * P / Scalar(double(B));
    loss_orientation += w_tau * O / Scalar(double(B));
    m.clipped_joint_ratio += double(clipped) / double(usable > 0 ? usable : 1) / double(B);
  }
  for (std::size_t g = 0; g < G; ++g) {
    std::size_t links = 0;
    for (std::size_t lg : Links::link_groups) links += lg == g;
    m.valid_ratio[g] = valid_total[g] / (double(B) * double(T) * double(links));
  }
  if (!orient) {
    loss_orientation = Scalar(0);
    m.orientation_rmse_deg = {};
  }
  m.loss_fk_position = double(value_of(loss_position));
  m.loss_fk_orientation = double(value_of(loss_orientation));
  result.loss = Scalar(p.weight) * (loss_position + Scalar(p.orientation_weight) * loss_orientation);
  m.loss_fk = double(value_of(loss_position + Scalar(p.orientation_weight) * loss_orientation));
  m.loss_fk_weighted = double(value_of(result.loss));
  return result;
}

}  // namespace wbwam
