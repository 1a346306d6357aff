// SPDX-License-Identifier: BSD-3-Clause
// Kinematics facts checked at compile time: concepts, the generated G1's joint order and topology,
// compile-time frame sets and their ancestor sets, axis classification.
#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include "wbwam/kinematics.hpp"
#include "wbwam/layout/joint_order.hpp"
#include "wbwam/robots/g1.hpp"
#include "wbwam/robots/wuji_hand_left.hpp"
#include "wbwam/robots/wuji_hand_right.hpp"

namespace {
using G1 = wbwam::robots::g1<double>;
using G1Spec = wbwam::robots::g1_spec;

// Both model kinds satisfy the concept, for several scalars.
static_assert(wbwam::CompileTimeKinematicModel<G1>);
static_assert(wbwam::CompileTimeKinematicModel<wbwam::robots::g1<float>>);
static_assert(wbwam::CompileTimeKinematicModel<wbwam::robots::g1<Eigen::AutoDiffScalar<Eigen::Matrix<double, 29, 1>>>>);
static_assert(wbwam::CompileTimeKinematicModel<wbwam::robots::wuji_hand_left<wbwam::simd<4>>>);
static_assert(wbwam::KinematicModel<wbwam::runtime_model<double>>);
static_assert(!wbwam::CompileTimeKinematicModel<wbwam::runtime_model<double>>);
static_assert(!wbwam::KinematicModel<int>);

// The generated G1: 29 joints in SDK order (also asserted in robots/g1.hpp), 39 frames.
static_assert(G1::nq() == 29 && G1::n_frames() == 39);
constexpr bool g1_in_sdk_order() {
  for (int j = 0; j < 29; ++j)
    if (G1::joint_name(j) != wbwam::g1::sdk_joint_names[std::size_t(j)]) return false;
  return true;
}
static_assert(g1_in_sdk_order());
static_assert(G1::frame_name(0) == "pelvis" && G1::frame_body(0) == -1);

// Document order is topological for the G1: the evaluation order is the identity.
constexpr bool eval_order_is_identity() {
  for (int j = 0; j < 29; ++j)
    if (G1::compile_time_eval_order[std::size_t(j)] != j) return false;
  return true;
}
static_assert(eval_order_is_identity());

// Tree facts: the three chains from the pelvis (legs 6 + 6, waist 3 -> arms 7 + 7).
static_assert(G1::parent(G1::joint_index("left_hip_pitch_joint")) == -1);
static_assert(G1::parent(G1::joint_index("waist_yaw_joint")) == -1);
static_assert(G1::parent(G1::joint_index("left_shoulder_pitch_joint")) == G1::joint_index("waist_pitch_joint"));
static_assert(G1::chain(G1::joint_index("right_wrist_yaw_joint")).size() == 3 + 7);
static_assert(G1::chain(G1::joint_index("left_ankle_roll_joint")).size() == 6);

// Fixed joints are frames on their parent body.
static_assert(G1::frame_body(G1::frame_index("left_rubber_hand")) == G1::joint_index("left_wrist_yaw_joint"));
static_assert(G1::frame_body(G1::frame_index("d435_link")) == G1::joint_index("waist_pitch_joint"));
static_assert(G1::frame_body(G1::frame_index("imu_in_pelvis")) == -1);
static_assert(G1::frame_index("mid360_link") >= 0 && G1::frame_index("logo_link") >= 0 && G1::frame_index("head_link") >= 0);
static_assert(G1::frame_index("pelvis_contour_link") >= 0 && G1::frame_index("imu_in_torso") >= 0);

// Axis kinds: hip pitch about +y, hip roll about +x, waist yaw about +z; Wuji left finger1_joint2 about −y.
static_assert(G1::joint_axis_kind(0) == wbwam::axis_kind::y && G1::joint_axis_kind(1) == wbwam::axis_kind::x);
static_assert(G1::joint_axis_kind(12) == wbwam::axis_kind::z);
using LeftHand = wbwam::robots::wuji_hand_left<double>;
static_assert(LeftHand::joint_axis_kind(LeftHand::joint_index("left_finger1_joint2")) == wbwam::axis_kind::neg_y);
static_assert(wbwam::robots::wuji_hand_right<double>::joint_axis_kind(1) == wbwam::axis_kind::y);
static_assert(wbwam::classify_axis(0, 0, -1) == wbwam::axis_kind::neg_z);
static_assert(wbwam::classify_axis(0.6, 0, 0.8) == wbwam::axis_kind::general);

// Compile-time frame sets: ids in the given order and exactly the ancestor bodies.
using knee_and_torso = wbwam::frame_set<G1Spec, "left_knee_link", "torso_link">;
static_assert(knee_and_torso::size == 2 && knee_and_torso::ids[0] == G1::frame_index("left_knee_link"));
constexpr int count_bodies(const std::array<bool, 29>& b) {
  int n = 0;
  for (bool x : b) n += x;
  return n;
}
static_assert(count_bodies(knee_and_torso::bodies) == 4 + 3);
static_assert(knee_and_torso::bodies[3] && !knee_and_torso::bodies[4] && knee_and_torso::bodies[14] && !knee_and_torso::bodies[15]);
static_assert(count_bodies(wbwam::robots::g1_fk_loss_frames::bodies) == 29);
static_assert(count_bodies(wbwam::frame_set<G1Spec, "pelvis", "imu_in_pelvis">::bodies) == 0);

// Model/data types are fixed-size for generated models.
static_assert(std::is_same_v<G1::configuration_type, Eigen::Matrix<double, 29, 1>>);
static_assert(std::is_same_v<G1::jacobian_type, Eigen::Matrix<double, 6, 29>>);
static_assert(sizeof(G1::data_type) == (29 + 39) * sizeof(wbwam::transform<double>));
}  // namespace
