// SPDX-License-Identifier: BSD-3-Clause
// `wbwam fk-loss --input FILE.json`: runs the CLI (compiled-in G1) on a stored batch and compares
// its loss, metrics and gradient with the library evaluated here on the model built from the URDF.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "wbwam/io/urdf.hpp"
#include "wbwam/kinematics/fk_loss.hpp"

namespace {

using json = nlohmann::json;

std::vector<double> flat(const json& j) {
  std::vector<double> out;
  if (j.is_array()) {
    for (const auto& e : j) {
      const auto sub = flat(e);
      out.insert(out.end(), sub.begin(), sub.end());
    }
  } else if (j.is_boolean()) {
    out.push_back(j.get<bool>() ? 1 : 0);
  } else {
    out.push_back(j.get<double>());
  }
  return out;
}

json run_cli(const std::string& extra) {
  const std::string out = testing::TempDir() + "fk_loss_cli_out_" + std::to_string(::getpid()) + ".json";
  const std::string cmd = std::string(WBWAM_CLI) + " fk-loss --input " + FK_LOSS_BATCH_JSON + extra + " > " + out;
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(out);
  return json::parse(in);
}

TEST(FkLossCli, MatchesTheLibraryOnTheUrdfModel) {
  std::ifstream in(FK_LOSS_BATCH_JSON);
  const json doc = json::parse(in);
  const std::size_t B = doc["v_hat"].size(), T = doc["v_hat"][0].size(), D = doc["v_hat"][0][0].size();

  wbwam::normalization_stats s;
  s.mode = wbwam::norm_mode::q01_q99;
  s.horizon = wbwam::index_t(doc["stats"]["q01"].size());
  s.dim = wbwam::index_t(doc["stats"]["q01"][0].size());
  s.q01.resize(s.horizon, s.dim);
  s.q99.resize(s.horizon, s.dim);
  const auto lo = flat(doc["stats"]["q01"]), hi = flat(doc["stats"]["q99"]);
  for (std::size_t k = 0; k < lo.size(); ++k) {
    s.q01.data()[k] = lo[k];
    s.q99.data()[k] = hi[k];
  }
  using Model = wbwam::runtime_model<double>;
  const Model model =
      wbwam::build_model<double>(wbwam::load_urdf_file(std::string(WBWAM_DATA_DIR) + "/robots/g1/g1_29dof_rev_1_0.urdf"));
  const wbwam::fk_loss_model<Model> loss(model, wbwam::normalizer(s));
  wbwam::fk_loss_data<Model> data(loss, wbwam::index_t(B), wbwam::index_t(T));
  const auto v = flat(doc["v_hat"]), y = flat(doc["y_sigma"]), sigma = flat(doc["sigma"]), target = flat(doc["target"]),
             w = flat(doc["timestep_weight"]), dpad = flat(doc["action_dim_is_pad"]), tpad = flat(doc["action_is_pad"]);
  std::vector<std::uint8_t> dim_pad(dpad.begin(), dpad.end()), step_pad(tpad.begin(), tpad.end());
  wbwam::fk_loss_batch<double> batch;
  batch.batch = wbwam::index_t(B);
  batch.horizon = wbwam::index_t(T);
  batch.dim = wbwam::index_t(D);
  batch.v_hat = v.data();
  batch.y_sigma = y.data();
  batch.sigma = sigma.data();
  batch.target = target.data();
  batch.action_dim_is_pad = dim_pad.data();
  batch.action_is_pad = step_pad.data();
  batch.timestep_weight = w.data();
  std::vector<double> grad(v.size());
  const auto r = wbwam::fk_loss_value_and_gradient(loss, data, batch, grad.data());
  ASSERT_GT(r.loss, 0.0);
  ASSERT_GT(r.metrics.clipped_joint_ratio, 0.0);

  const json out = run_cli("");
  EXPECT_NEAR(out["loss"].get<double>(), r.loss, 1e-12 * r.loss);
  const json& m = out["metrics"];
  EXPECT_NEAR(m["loss_fk_weighted"].get<double>(), r.metrics.loss_fk_weighted, 1e-12 * r.loss);
  EXPECT_NEAR(m["loss_fk_position"].get<double>(), r.metrics.loss_fk_position, 1e-12);
  EXPECT_NEAR(m["loss_fk_orientation"].get<double>(), r.metrics.loss_fk_orientation, 1e-11);
  EXPECT_NEAR(m["fk_clipped_joint_ratio"].get<double>(), r.metrics.clipped_joint_ratio, 1e-15);
  for (std::size_t g = 0; g < wbwam::fk_group_count; ++g) {
    const std::string name(wbwam::fk_group_names[g]);
    EXPECT_NEAR(m["fk_" + name + "_rmse_m"].get<double>(), r.metrics.rmse_m[g], 1e-12);
    EXPECT_NEAR(m["fk_" + name + "_valid_ratio"].get<double>(), r.metrics.valid_ratio[g], 1e-15);
    EXPECT_NEAR(m["fk_" + name + "_orientation_rmse_deg"].get<double>(), r.metrics.orientation_rmse_deg[g], 1e-9);
  }
  const auto cli_grad = flat(out["grad_v_hat"]);
  ASSERT_EQ(cli_grad.size(), grad.size());
  for (std::size_t k = 0; k < grad.size(); ++k) EXPECT_NEAR(cli_grad[k], grad[k], 1e-12) << k;

  const json no_grad = run_cli(" --no-gradient");
  EXPECT_FALSE(no_grad.contains("grad_v_hat"));
  EXPECT_EQ(no_grad["loss"].get<double>(), out["loss"].get<double>());
}

}  // namespace
