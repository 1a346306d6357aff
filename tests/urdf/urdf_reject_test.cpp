// SPDX-License-Identifier: BSD-3-Clause
// Every rejection path of the URDF loader, each with a small inline URDF, and the message must
// name what was wrong (the link or joint, or the limit).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "wbwam/io/urdf.hpp"

namespace {

std::string robot(const std::string& body) { return "<robot name=\"t\">\n" + body + "</robot>\n"; }
std::string link(const std::string& name) { return "<link name=\"" + name + "\"/>\n"; }
std::string joint(const std::string& name, const std::string& type, const std::string& parent,
                  const std::string& child, const std::string& extra = "") {
  return "<joint name=\"" + name + "\" type=\"" + type + "\"><parent link=\"" + parent + "\"/><child link=\"" +
         child + "\"/>" + extra + "</joint>\n";
}
std::string revolute(const std::string& name, const std::string& parent, const std::string& child,
                     const std::string& axis = "0 0 1", const std::string& limit = "lower=\"-1\" upper=\"1\"",
                     const std::string& origin = "xyz=\"0 0 0.1\" rpy=\"0 0 0\"") {
  return joint(name, "revolute", parent, child,
               "<origin " + origin + "/><axis xyz=\"" + axis + "\"/><limit " + limit +
                   " effort=\"1\" velocity=\"1\"/>");
}
std::string two_links(const std::string& j) { return robot(link("a") + link("b") + j); }

// Expects wbwam::error whose message contains every one of `parts`.
void expect_rejected(const std::string& xml, const std::vector<std::string>& parts,
                     const wbwam::urdf_limits& limits = {}) {
  try {
    (void)wbwam::parse_urdf(xml, limits);
    ADD_FAILURE() << "accepted:\n" << xml.substr(0, 400);
  } catch (const wbwam::error& e) {
    const std::string m = e.what();
    for (const auto& p : parts) EXPECT_NE(m.find(p), std::string::npos) << "message '" << m << "' lacks '" << p << "'";
  }
}

TEST(UrdfReject, AValidMinimalRobotParses) {
  const auto d = wbwam::parse_urdf(two_links(revolute("j", "a", "b")));
  EXPECT_EQ(d.root_link, "a");
  ASSERT_EQ(d.joints.size(), 1u);
  EXPECT_EQ(d.joints[0].axis, (std::array<double, 3>{0, 0, 1}));
}

TEST(UrdfReject, ZeroAndTinyAxes) {
  expect_rejected(two_links(revolute("j_zero", "a", "b", "0 0 0")), {"j_zero", "axis"});
  expect_rejected(two_links(revolute("j_tiny", "a", "b", "0 1e-10 0")), {"j_tiny", "axis", "1e-9"});
}

TEST(UrdfReject, NonUnitAxisIsNormalized) {
  // Documented decision (docs/urdf_loader.md): a finite axis with norm >= 1e-9 is scaled to unit length.
  const auto d = wbwam::parse_urdf(two_links(revolute("j", "a", "b", "0 0 7")));
  EXPECT_EQ(d.joints[0].axis, (std::array<double, 3>{0, 0, 1}));
  const auto e = wbwam::parse_urdf(two_links(revolute("j", "a", "b", "3 4 0")));
  EXPECT_DOUBLE_EQ(e.joints[0].axis[0], 0.6);
  EXPECT_DOUBLE_EQ(e.joints[0].axis[1], 0.8);
  EXPECT_DOUBLE_EQ(e.joints[0].axis[2], 0.0);
}

TEST(UrdfReject, LimitsEffortVelocity) {
  expect_rejected(two_links(revolute("j_lim", "a", "b", "0 0 1", "lower=\"5\" upper=\"1\"")),
                  {"j_lim", "lower <= upper", "5", "1"});
  expect_rejected(two_links(joint("j_neg_effort", "revolute", "a", "b",
                                  "<axis xyz=\"1 0 0\"/><limit lower=\"0\" upper=\"1\" effort=\"-2\" velocity=\"1\"/>")),
                  {"j_neg_effort", "effort"});
  expect_rejected(two_links(joint("j_neg_vel", "revolute", "a", "b",
                                  "<axis xyz=\"1 0 0\"/><limit lower=\"0\" upper=\"1\" effort=\"2\" velocity=\"-1\"/>")),
                  {"j_neg_vel", "velocity"});
  expect_rejected(two_links(joint("j_nolimit", "revolute", "a", "b", "<axis xyz=\"1 0 0\"/>")), {"j_nolimit", "limit"});
}

TEST(UrdfReject, NonFiniteNumbers) {
  for (const char* bad : {"nan", "inf", "-inf", "NaN", "1e999"}) {
    const std::string v = bad;
    expect_rejected(two_links(revolute("j_xyz", "a", "b", "0 0 1", "lower=\"-1\" upper=\"1\"",
                                       "xyz=\"0 " + v + " 0\" rpy=\"0 0 0\"")),
                    {"j_xyz"});
    expect_rejected(two_links(revolute("j_rpy", "a", "b", "0 0 1", "lower=\"-1\" upper=\"1\"",
                                       "xyz=\"0 0 0\" rpy=\"" + v + " 0 0\"")),
                    {"j_rpy"});
    expect_rejected(two_links(revolute("j_axis", "a", "b", "0 " + v + " 1")), {"j_axis"});
    expect_rejected(two_links(revolute("j_l", "a", "b", "0 0 1", "lower=\"" + v + "\" upper=\"1\"")), {"j_l"});
  }
}

TEST(UrdfReject, MassAndInertia) {
  const std::string j = revolute("j", "a", "b");
  expect_rejected(robot("<link name=\"heavy\"><inertial><mass value=\"-5\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" "
                        "iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>" + link("b") +
                        revolute("j", "heavy", "b")),
                  {"heavy", "mass", "-5"});
  expect_rejected(robot("<link name=\"bad_inertia\"><inertial><mass value=\"1\"/><inertia ixx=\"-3\" ixy=\"0\" "
                        "ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>" + link("b") +
                        revolute("j", "bad_inertia", "b")),
                  {"bad_inertia", "inertia"});
  expect_rejected(robot("<link name=\"skew_inertia\"><inertial><mass value=\"1\"/><inertia ixx=\"1\" ixy=\"5\" "
                        "ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>" + link("b") +
                        revolute("j", "skew_inertia", "b")),
                  {"skew_inertia", "inertia"});
  const auto ok = wbwam::parse_urdf(robot("<link name=\"m\"><inertial><mass value=\"2.5\"/><inertia ixx=\"1\" "
                                          "ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>" +
                                          link("b") + revolute("j", "m", "b")));
  EXPECT_TRUE(ok.links[0].has_inertial);
  EXPECT_DOUBLE_EQ(ok.links[0].mass, 2.5);
  EXPECT_FALSE(ok.links[1].has_inertial);
}

TEST(UrdfReject, UnsupportedJointTypes) {
  expect_rejected(two_links(joint("slider", "prismatic", "a", "b",
                                  "<axis xyz=\"1 0 0\"/><limit lower=\"0\" upper=\"1\" effort=\"1\" velocity=\"1\"/>")),
                  {"slider", "prismatic", "not supported"});
  expect_rejected(two_links(joint("flat", "planar", "a", "b", "<axis xyz=\"0 0 1\"/>")), {"flat", "planar"});
  expect_rejected(two_links(joint("free", "floating", "a", "b")), {"free", "floating"});
  expect_rejected(robot(link("a") + link("b") + link("c") + revolute("j1", "a", "b") +
                        joint("j2", "revolute", "a", "c",
                              "<axis xyz=\"1 0 0\"/><limit lower=\"0\" upper=\"1\" effort=\"1\" velocity=\"1\"/>"
                              "<mimic joint=\"j1\"/>")),
                  {"j2", "mimic"});
}

TEST(UrdfReject, TreeShape) {
  // A cycle with no root at all.
  expect_rejected(two_links(revolute("ab", "a", "b") + revolute("ba", "b", "a")), {"root"});
  // A cycle next to a proper root: urdfdom accepts it, the loader must not.
  expect_rejected(robot(link("r") + link("a") + link("b") + link("c") + revolute("ra", "r", "a") +
                        revolute("bc", "b", "c") + revolute("cb", "c", "b")),
                  {"link 'b'", "reachable", "'r'"});
  // Two roots.
  expect_rejected(robot(link("a") + link("b") + link("c") + revolute("ab", "a", "b")), {"root"});
  // Unknown links.
  expect_rejected(two_links(revolute("dangling", "a", "nowhere")), {"dangling", "nowhere"});
  // Duplicates.
  expect_rejected(robot(link("a") + link("a") + link("b") + revolute("j", "a", "b")), {"'a'", "twice"});
  expect_rejected(robot(link("a") + link("b") + link("c") + revolute("dup", "a", "b") + revolute("dup", "a", "c")),
                  {"'dup'", "twice"});
  // A link with two parents.
  expect_rejected(robot(link("a") + link("b") + link("c") + revolute("ac", "a", "c") + revolute("bc", "b", "c")), {"root"});
  // No links.
  expect_rejected("<robot name=\"empty\"></robot>", {"link"});
}

TEST(UrdfReject, MalformedXml) {
  expect_rejected("", {"empty"});
  expect_rejected("<robot name=\"t\"><link name=\"a\">", {"malformed", "unclosed"});
  expect_rejected("<robot name=\"t\"><link name=\"a\"></joint></robot>", {"malformed"});
  expect_rejected("<robot name=\"t\"><link name=a/></robot>", {"malformed"});
  expect_rejected("<robot name=\"t\"><link name=\"a\" name=\"b\"/></robot>", {"twice"});
  expect_rejected("<robot name=\"t\"><link name=\"a\"/></robot><robot name=\"u\"/>", {"second top-level"});
  expect_rejected("<model name=\"t\"><link name=\"a\"/></model>", {"<robot>"});
  expect_rejected("garbage<robot name=\"t\"><link name=\"a\"/></robot>", {"malformed"});
  expect_rejected("<robot name=\"t\"><!-- unterminated <link name=\"a\"/></robot>", {"comment"});
  expect_rejected(std::string("<robot name=\"t\"><link name=\"a\"/>\0</robot>", 37), {"NUL"});
  expect_rejected("<robot name=\"t\"><link name=\"a&foo;\"/></robot>", {"entity"});
  expect_rejected("<robot name=\"t\"><link/></robot>", {"without a name"});
  std::string many = "<robot name=\"t\"><link name=\"a\"";
  for (int k = 0; k < 100; ++k) many += " a" + std::to_string(k) + "=\"1\"";
  expect_rejected(many + "/></robot>", {"more than 64 attributes"});
  // Comments, CDATA, declarations and entities that are fine.
  const auto d = wbwam::parse_urdf(
      "\xEF\xBB\xBF<?xml version=\"1.0\" encoding=\"utf-8\"?>\r\n<!-- <joint name=\"ghost\" type=\"fixed\"/> -->\r\n"
      "<robot name=\"t\">\r\n<link name=\"a&amp;b\"/><link name='c'><![CDATA[ <joint name=\"x\"> ]]></link>\r\n" +
      joint("j", "fixed", "a&amp;b", "c") + "</robot>\r\n");
  ASSERT_EQ(d.links.size(), 2u);
  EXPECT_EQ(d.links[0].name, "a&b");
  ASSERT_EQ(d.joints.size(), 1u);
  EXPECT_EQ(d.joints[0].name, "j");
}

TEST(UrdfReject, NestingDepthAndSize) {
  auto nested = [](std::size_t depth) {
    std::string s = "<robot name=\"t\"><link name=\"a\"/>";
    for (std::size_t k = 0; k < depth; ++k) s += "<x>";
    for (std::size_t k = 0; k < depth; ++k) s += "</x>";
    return s + "</robot>";
  };
  EXPECT_NO_THROW((void)wbwam::parse_urdf(nested(90)));
  expect_rejected(nested(150), {"nesting depth", "100"});
  // 100,000 levels crash TinyXML 1 (stack exhaustion); the pre-scan must stop it first.
  expect_rejected(nested(100000), {"nesting depth"});
  wbwam::urdf_limits small;
  small.max_bytes = 64;
  expect_rejected(nested(10), {"at most 64 bytes"}, small);
  small.max_bytes = std::size_t(32) << 20;
  small.max_depth = 3;
  expect_rejected(nested(3), {"at most 3"}, small);
}

TEST(UrdfReject, DocumentOrderIsNotAlphabetical) {
  const auto d = wbwam::parse_urdf(robot(link("z") + link("m") + link("a") + revolute("zz", "z", "m") +
                                         revolute("aa", "m", "a")));
  EXPECT_EQ(d.links[0].name, "z");
  EXPECT_EQ(d.links[2].name, "a");
  EXPECT_EQ(d.joints[0].name, "zz");
  EXPECT_EQ(d.joints[1].name, "aa");
  EXPECT_EQ(d.root_link, "z");
}

TEST(UrdfReject, Files) {
  try {
    (void)wbwam::load_urdf_file("/nonexistent/robot.urdf");
    ADD_FAILURE();
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/robot.urdf"), std::string::npos);
  }
  EXPECT_THROW((void)wbwam::load_urdf_file(WBWAM_DATA_DIR), wbwam::error);  // a directory
  try {
    (void)wbwam::load_urdf_file(std::string(WBWAM_DATA_DIR) + "/robots/g1/NOTICE");
    ADD_FAILURE();
  } catch (const wbwam::error& e) {
    EXPECT_NE(std::string(e.what()).find("NOTICE"), std::string::npos);
  }
}

}  // namespace

TEST(UrdfReject, AxisWhoseSquaredLengthOverflowsIsNormalizedNotZeroed) {
  // |axis|^2 = 2e600 overflows a double: the norm is taken after scaling by the largest component,
  // so the direction survives instead of becoming (0 0 0) (issue 17).
  const auto d = wbwam::parse_urdf(two_links(revolute("j", "a", "b", "1e300 1e300 0")));
  EXPECT_NEAR(d.joints[0].axis[0], std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(d.joints[0].axis[1], std::sqrt(0.5), 1e-15);
  EXPECT_EQ(d.joints[0].axis[2], 0.0);
  const auto e = wbwam::parse_urdf(two_links(revolute("j", "a", "b", "-1.7e308 1.7e308 1.7e308")));
  EXPECT_NEAR(e.joints[0].axis[0], -1 / std::sqrt(3.0), 1e-15);
  EXPECT_NEAR(e.joints[0].axis[2], 1 / std::sqrt(3.0), 1e-15);
  // Tiny axes are still refused with their real components and norm.
  expect_rejected(two_links(revolute("j_small", "a", "b", "1e-200 1e-200 0")), {"j_small", "1.414213562373095e-200"});
}
