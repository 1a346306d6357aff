// SPDX-License-Identifier: BSD-3-Clause
// The action layout as a policy of the model and its checkpoints: mot_config_for derives the action
// and proprio widths from the layout; save_checkpoint_for stores Layout::name; load_checkpoint_for
// refuses a file made for another layout (naming both) before touching any weight, and a net whose
// widths are not the layout's.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <string>

#include "tiny_mot.hpp"
#include "wbwam/core/random.hpp"
#include "wbwam/layout/g1_wuji.hpp"
#include "wbwam/model/checkpoint.hpp"
#include "wbwam/model/layout_config.hpp"

using namespace wbwam;
using namespace wbwam::model;

namespace {

// Two layouts of the same width (so the weights alone cannot tell them apart), different names.
using arm4 = named_action_layout<"arm4", 4, block<"arm", 3>, block<"gripper", 1>>;
using leg4 = named_action_layout<"leg4", 4, block<"leg", 4>>;

std::string temp_path(const std::string& name) { return ::testing::TempDir() + "wbwam_layout_checkpoint_" + std::to_string(::getpid()) + "_" + name; }

std::string message_of(const auto& f) {
  try {
    f();
  } catch (const error& e) {
    return e.what();
  }
  return "(no error)";
}

normalization_stats stats_for(std::string layout) {
  normalization_stats s;
  s.mode = norm_mode::q01_q99;
  s.layout = std::move(layout);
  s.dim = 4;
  s.q01 = Eigen::MatrixXd::Constant(1, 4, -0.5);
  s.q99 = Eigen::MatrixXd::Constant(1, 4, 0.5);
  return s;
}

}  // namespace

TEST(LayoutConfig, WidthsComeFromTheLayout) {
  constexpr mot_config c = mot_config_for<g1_wuji_layout>();
  static_assert(c.action_channels == 96 && c.proprio_dim == 96);
  const mot_config base = test::tiny_mot_config(7);
  const mot_config t = mot_config_for<arm4>(base);
  EXPECT_EQ(t.action_channels, 4);
  EXPECT_EQ(t.proprio_dim, 4);
  EXPECT_EQ(t.video_dim, base.video_dim);  // every other field kept
  EXPECT_EQ(t.head_dim, base.head_dim);
  EXPECT_NO_THROW(check_config_for_layout<arm4>(t));
  const std::string msg = message_of([&] { check_config_for_layout<g1_wuji_layout>(t); });
  EXPECT_NE(msg.find("'g1_wuji' expects action_channels = 96, got 4"), std::string::npos) << msg;
  mot_config p = t;
  p.proprio_dim = 5;
  const std::string msg2 = message_of([&] { check_config_for_layout<arm4>(p); });
  EXPECT_NE(msg2.find("proprio_dim = 4, got 5"), std::string::npos) << msg2;
}

TEST(LayoutCheckpoint, NameComesFromTheTypeAndAnotherLayoutIsRefusedNamingBoth) {
  pcg32 g(5);
  nn::parameter_registry<float> reg;
  const mot<float> net(reg, mot_config_for<arm4>(test::tiny_mot_config()));
  net.init_default(g);
  const std::string path = temp_path("arm4.safetensors");
  save_checkpoint_for<arm4>(path, reg, net, stats_for("arm4"));
  const io::safetensors_file file = io::safetensors_file::read(path);
  EXPECT_EQ(file.metadata(checkpoint_keys::layout), "arm4");
  EXPECT_EQ(checkpoint_info_for<g1_wuji_layout>().layout, "g1_wuji");

  // Same layout: loads, and the weights arrive.
  nn::parameter_registry<float> reg2;
  const mot<float> net2(reg2, mot_config_for<arm4>(test::tiny_mot_config()));
  const checkpoint_info got = load_checkpoint_for<arm4>(file, reg2, net2);
  EXPECT_EQ(got.layout, "arm4");
  for (std::size_t i = 0; i < reg.size(); ++i) EXPECT_TRUE(reg2[i].value == reg[i].value) << reg[i].name;

  // Another layout of the same widths: refused, naming both, and no weight overwritten.
  nn::parameter_registry<float> reg3;
  const mot<float> net3(reg3, mot_config_for<leg4>(test::tiny_mot_config()));
  for (auto& p : reg3) p.value.setConstant(3.0f);
  const std::string msg = message_of([&] { load_checkpoint_for<leg4>(file, reg3, net3); });
  EXPECT_NE(msg.find("the model uses action layout 'leg4', the file was made for layout 'arm4'"), std::string::npos)
      << msg;
  for (auto& p : reg3) EXPECT_TRUE((p.value.array() == 3.0f).all()) << p.name;
  // The untyped load knows only registered layout names (model::known_layout_dim): it refuses the
  // file, naming the layout and the typed call that reads it.
  const std::string plain = message_of([&] { load_checkpoint(file, reg3, net3); });
  EXPECT_NE(plain.find("unknown action layout 'arm4'"), std::string::npos) << plain;
  EXPECT_NE(plain.find("load_checkpoint_for<Layout>"), std::string::npos) << plain;
  std::remove(path.c_str());
}

TEST(LayoutCheckpoint, WidthsAndStatsMustMatchTheLayout) {
  pcg32 g(6);
  nn::parameter_registry<float> reg;
  const mot<float> net(reg, mot_config_for<arm4>(test::tiny_mot_config()));
  net.init_default(g);
  const std::string path = temp_path("widths.safetensors");
  // A net of 4 action channels is not a g1_wuji (96) model.
  const std::string w = message_of([&] { save_checkpoint_for<g1_wuji_layout>(path, reg, net); });
  EXPECT_NE(w.find("action layout 'g1_wuji' expects action_channels = 96, got 4"), std::string::npos) << w;
  // Stats made for another layout are refused on save ...
  const std::string s = message_of([&] { save_checkpoint_for<arm4>(path, reg, net, stats_for("leg4")); });
  EXPECT_NE(s.find("the file's action stats are for layout 'leg4'"), std::string::npos) << s;
  // ... and on load (a file written by hand or by another tool: stats naming another layout).
  auto md = checkpoint_metadata(net.config(), checkpoint_info{"arm4", stats_for("leg4")});
  md[checkpoint_keys::tensor_crc32] = tensor_checksums(reg, io::dtype::f32);
  io::save_safetensors(path, reg, md, io::dtype::f32);
  nn::parameter_registry<float> reg2;
  const mot<float> net2(reg2, mot_config_for<arm4>(test::tiny_mot_config()));
  const std::string l = message_of([&] { load_checkpoint_for<arm4>(path, reg2, net2); });
  EXPECT_NE(l.find("uses action layout 'arm4', the file's action stats are for layout 'leg4'"), std::string::npos) << l;
  // Unnamed stats ("") are accepted.
  save_checkpoint_for<arm4>(path, reg, net, stats_for(""));
  EXPECT_NO_THROW(load_checkpoint_for<arm4>(path, reg2, net2));
  std::remove(path.c_str());
}
