// SPDX-License-Identifier: BSD-3-Clause
// The G1 → Wuji hand mount. Neither Unitree nor Wuji publishes the transform from the G1 wrist to
// the Wuji palm (robot-models.md §6, §10), so it is a parameter: a G1 frame and the palm's pose in
// it. The default puts the palm frame on the G1 `<side>_rubber_hand` frame with no offset.
#pragma once

#include <string_view>

#include "wbwam/config.hpp"
#include "wbwam/kinematics/forward_kinematics.hpp"

namespace wbwam {

enum class hand_side { left, right };

/// Where a hand's root (palm) frame sits on the body model.
template <class Scalar = double>
struct wrist_mount {
  std::string_view parent_frame;     ///< body-model frame the palm is attached to
  transform<Scalar> X_parent_palm;   ///< pose of the palm frame in `parent_frame`
};

/// The default mount: palm frame = `left_rubber_hand` / `right_rubber_hand`, identity offset.
template <class Scalar = double>
wrist_mount<Scalar> default_wrist_mount(hand_side side) {
  return {side == hand_side::left ? std::string_view("left_rubber_hand") : std::string_view("right_rubber_hand"),
          transform<Scalar>::identity()};
}

/// Pose of a hand frame in the body's root frame:
///   X_root_f = X_root_parent · X_parent_palm · X_palm_f,
/// with X_root_parent from the body's forward_kinematics and X_palm_f from the hand's (both run
/// first). Throws wbwam::error for an unknown mount frame or hand frame id.
template <KinematicModel Body, KinematicModel Hand>
transform<typename Body::scalar_type> hand_frame_in_root(const Body& body, const typename Body::data_type& body_data,
                                                         const wrist_mount<typename Body::scalar_type>& mount, const Hand& hand,
                                                         const typename Hand::data_type& hand_data, int hand_frame) {
  static_assert(std::is_same_v<typename Body::scalar_type, typename Hand::scalar_type>,
                "hand_frame_in_root: body and hand models must share the Scalar");
  const transform<typename Body::scalar_type>& X_root_parent = frame_pose(body, body_data, body.frame_id(mount.parent_frame));
  const transform<typename Body::scalar_type>& X_palm_f = frame_pose(hand, hand_data, hand_frame);
  return compose(compose(X_root_parent, mount.X_parent_palm), X_palm_f);
}

}  // namespace wbwam
