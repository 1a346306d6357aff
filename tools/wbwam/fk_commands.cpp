// SPDX-License-Identifier: BSD-3-Clause
// `wbwam fk`: forward kinematics of one configuration, printed as JSON (poses in the root frame).
#include <cmath>
#include <iomanip>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "command.hpp"
#include "wbwam/config.hpp"
#include "wbwam/kinematics.hpp"
#include "wbwam/layout/joint_order.hpp"
#include "wbwam/robots/g1.hpp"

#ifdef WBWAM_HAS_URDF  // defined by the wbwam::urdf target
#include "wbwam/io/urdf.hpp"
#define WBWAM_FK_CLI_URDF 1
#endif

namespace {

std::vector<std::string> split_names(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    WBWAM_CHECK(!item.empty(), "--frames: expected comma-separated frame names, got an empty name in '", text, "'");
    out.push_back(item);
  }
  WBWAM_CHECK(!out.empty(), "--frames: expected comma-separated frame names, got nothing");
  return out;
}

std::string json_string(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

// Runs FK on `model` and prints the selected frames (all frames when `names` is empty).
template <class Model>
int print_fk(const Model& model, const Eigen::VectorXd& q, const std::vector<std::string>& names, const std::string& order,
             std::ostream& out) {
  std::vector<int> ids;
  for (const auto& n : names) ids.push_back(model.frame_id(n));
  if (ids.empty())
    for (int f = 0; f < model.n_frames(); ++f) ids.push_back(f);
  typename Model::data_type data(model);
  wbwam::forward_kinematics(model, data, q);
  for (const int id : ids) {  // never print inf / nan as a pose
    const wbwam::transform<double>& X = data.X_root_frame[std::size_t(id)];
    WBWAM_CHECK(X.p.allFinite() && X.R.allFinite(), "fk: the pose of frame '", model.frame_name(id),
                "' is not finite; refusing to print it");
  }
  out << std::setprecision(17);
  out << "{\n  \"model\": " << json_string(model.name()) << ",\n  \"root_frame\": " << json_string(model.frame_name(0))
      << ",\n  \"order\": " << json_string(order) << ",\n  \"frames\": [\n";
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const wbwam::transform<double>& X = data.X_root_frame[std::size_t(ids[k])];
    const Eigen::Vector4d quat = wbwam::rotation_to_quaternion_wxyz(X.R);
    out << "    {\"name\": " << json_string(model.frame_name(ids[k])) << ", \"position\": [" << X.p(0) << ", " << X.p(1) << ", "
        << X.p(2) << "], \"quaternion_wxyz\": [" << quat(0) << ", " << quat(1) << ", " << quat(2) << ", " << quat(3) << "]}"
        << (k + 1 < ids.size() ? ",\n" : "\n");
  }
  out << "  ]\n}\n";
  return 0;
}

/// The largest accepted |q| [rad]: two turns. Beyond it an angle is a unit error or garbage (and
/// sin/cos of 1e300 are finite but meaningless).
constexpr double max_abs_q = 4 * 3.14159265358979323846;

/// q in the model's order; `--order isaaclab` is only meaningful for the G1's 29 joints.
Eigen::VectorXd configuration(const std::vector<double>& values, int nq, const std::string& order) {
  WBWAM_CHECK(order == "sdk" || order == "isaaclab", "--order: expected 'sdk' or 'isaaclab', got '", order, "'");
  WBWAM_CHECK_SIZE(int(values.size()), nq, "--q: number of joint angles");
  for (std::size_t i = 0; i < values.size(); ++i)
    WBWAM_CHECK(std::abs(values[i]) <= max_abs_q, "--q item ", i + 1, ": expected a joint angle in [-4 pi, 4 pi] rad (",
                max_abs_q, "), got ", values[i], " (degrees instead of radians?)");
  Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(values.data(), Eigen::Index(values.size()));
  if (order == "isaaclab") {
    Eigen::VectorXd sdk(q.size());
    wbwam::g1::isaaclab_to_sdk(q, sdk);
    q = sdk;
  }
  return q;
}

int run_fk(const wbwam::cli::arguments& args, std::ostream& out) {
  args.allow_only({"urdf", "q", "order", "frames"});
  const std::vector<double> values = args.get_doubles("q");
  const std::string order = args.get_or("order", "sdk");
  const std::vector<std::string> names = args.has("frames") ? split_names(args.get("frames")) : std::vector<std::string>{};
  if (!args.has("urdf")) {
    const wbwam::robots::g1<double> model;
    return print_fk(model, configuration(values, model.nq(), order), names, order, out);
  }
#ifdef WBWAM_FK_CLI_URDF
  const wbwam::runtime_model<double> model = wbwam::build_model(wbwam::load_urdf_file(args.get("urdf")));
  if (order == "isaaclab") wbwam::check_joint_order(model, wbwam::robots::g1<double>());
  return print_fk(model, configuration(values, model.nq(), order), names, order, out);
#else
  wbwam::detail::raise("--urdf: this wbwam was built without urdfdom; only the compiled-in G1 is available");
#endif
}

const wbwam::cli::register_command fk_command{wbwam::cli::command{
    "fk",
    "fk [--urdf PATH] --q v1,...,vN [--order sdk|isaaclab] [--frames a,b]   poses (position, quaternion w,x,y,z) in the root frame as JSON",
    &run_fk}};

}  // namespace
