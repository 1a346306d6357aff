// SPDX-License-Identifier: BSD-3-Clause
// Implementation of kinematics/model.hpp.
#pragma once

#include <algorithm>
#include <string>

namespace wbwam {
namespace detail {

template <class Scalar>
transform<Scalar> make_transform(const std::array<double, 9>& R, const std::array<double, 3>& p) {
  transform<Scalar> X;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) X.R(r, c) = Scalar(R[std::size_t(3 * r + c)]);
  for (int r = 0; r < 3; ++r) X.p(r) = Scalar(p[std::size_t(r)]);
  return X;
}

template <class Scalar>
vector3<Scalar> make_vector(const std::array<double, 3>& v) {
  vector3<Scalar> out;
  for (int r = 0; r < 3; ++r) out(r) = Scalar(v[std::size_t(r)]);
  return out;
}

[[noreturn, gnu::cold]] inline void unknown_frame(std::string_view model, std::string_view name, int n_frames,
                                                  std::string_view first, std::string_view last) {
  raise(concat("model '", model, "': unknown frame '", name, "'; expected one of its ", n_frames,
               " link names ('", first, "' ... '", last, "')"));
}

}  // namespace detail

template <ModelSpec Spec, class Scalar>
static_model<Spec, Scalar>::static_model() {
  for (std::size_t j = 0; j < Spec::joints.size(); ++j) {
    X_parent_joint_[j] = detail::make_transform<Scalar>(Spec::joints[j].R, Spec::joints[j].p);
    axis_[j] = detail::make_vector<Scalar>(Spec::joints[j].axis_xyz);
  }
  for (std::size_t f = 0; f < Spec::frames.size(); ++f)
    X_body_frame_[f] = detail::make_transform<Scalar>(Spec::frames[f].R, Spec::frames[f].p);
}

template <ModelSpec Spec, class Scalar>
int static_model<Spec, Scalar>::frame_id(std::string_view name) {
  const int f = frame_index(name);
  if (f < 0) detail::unknown_frame(Spec::name, name, n_frames(), Spec::frames.front().name, Spec::frames.back().name);
  return f;
}

template <class Scalar>
runtime_model<Scalar>::runtime_model(detail::flat_tree tree) : tree_(std::move(tree)) {
  const std::size_t n = tree_.joints.size();
  for (std::size_t j = 0; j < n; ++j) {
    const int p = tree_.joints[j].parent;
    WBWAM_CHECK(p >= -1 && p < int(n) && p != int(j), "model '", tree_.name, "': joint '", tree_.joints[j].name,
                "' has parent body ", p, "; expected -1 (root) or another of the ", n, " bodies");
  }
  std::vector<char> placed(n, 0);
  while (eval_order_.size() < n) {
    const std::size_t before = eval_order_.size();
    for (std::size_t j = 0; j < n; ++j) {
      const int p = tree_.joints[j].parent;
      if (!placed[j] && (p < 0 || placed[std::size_t(p)])) {
        placed[j] = 1;
        eval_order_.push_back(int(j));
      }
    }
    WBWAM_CHECK(eval_order_.size() > before, "model '", tree_.name, "': the joint parents form a cycle (expected a tree)");
  }
  chain_begin_.push_back(0);
  for (std::size_t j = 0; j < n; ++j) {
    std::vector<int> rev;
    for (int b = int(j); b >= 0; b = tree_.joints[std::size_t(b)].parent) rev.push_back(b);
    chain_ids_.insert(chain_ids_.end(), rev.rbegin(), rev.rend());
    chain_begin_.push_back(int(chain_ids_.size()));
  }
  for (const auto& j : tree_.joints) {
    X_parent_joint_.push_back(detail::make_transform<Scalar>(j.R, j.p));
    axis_.push_back(detail::make_vector<Scalar>(j.axis_xyz));
  }
  for (const auto& f : tree_.frames) {
    WBWAM_CHECK(f.body >= -1 && f.body < int(n), "model '", tree_.name, "': frame '", f.name, "' rides on body ", f.body,
                "; expected -1 (root) or one of the ", n, " bodies");
    X_body_frame_.push_back(detail::make_transform<Scalar>(f.R, f.p));
  }
  WBWAM_CHECK(!tree_.frames.empty(), "model '", tree_.name, "': expected at least the root frame, got no frames");
}

template <class Scalar>
int runtime_model<Scalar>::frame_id(std::string_view name) const {
  for (std::size_t f = 0; f < tree_.frames.size(); ++f)
    if (tree_.frames[f].name == name) return int(f);
  detail::unknown_frame(tree_.name, name, n_frames(), tree_.frames.front().name, tree_.frames.back().name);
}

template <class Scalar>
int runtime_model<Scalar>::joint_index(std::string_view name) const {
  for (std::size_t j = 0; j < tree_.joints.size(); ++j)
    if (tree_.joints[j].name == name) return int(j);
  return -1;
}

template <KinematicModel Runtime, KinematicModel CompileTime>
void check_joint_order(const Runtime& runtime, const CompileTime& compile_time) {
  const int n = std::min(runtime.nq(), compile_time.nq());
  for (int j = 0; j < n; ++j) {
    WBWAM_CHECK(runtime.joint_name(j) == compile_time.joint_name(j), "joint order: at position ", j, " expected joint '",
                compile_time.joint_name(j), "', got '", runtime.joint_name(j), "'");
  }
  WBWAM_CHECK(runtime.nq() == compile_time.nq(), "joint order: expected ", compile_time.nq(), " moving joints, got ",
              runtime.nq(), runtime.nq() > n ? detail::concat(" (first extra joint '", runtime.joint_name(n), "')")
                                             : detail::concat(" (first missing joint '", compile_time.joint_name(n), "')"));
}

}  // namespace wbwam
