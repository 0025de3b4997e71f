// Built-in fields against their published formulas.
#include "field/builtin_fields.h"
#include "field/field_spec.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace flowscene {
namespace {

// Crawfis's tornado, transcribed independently from the foundation issue's text
// (float arithmetic), so the built-in is checked against the formula, not itself.
void tornado_reference(float x, float y, float z, float t, float out[3]) {
  float xc = 0.5f + 0.1f * std::sin(0.04f * t + 10.0f * z);
  float yc = 0.5f + 0.1f * std::cos(0.03f * t + 3.0f * z);
  float d = std::sqrt((x - xc) * (x - xc) + (y - yc) * (y - yc));
  float r = 0.1f + 0.4f * z * z + 0.1f * z * std::sin(8.0f * z);
  float r2 = 0.2f + 0.1f * z;
  float s = std::fabs(r - d);
  if (s > r2) s = 0.8f - s;
  else s = 1.0f;
  float z0 = 0.1f * (0.1f - d * z);
  if (z0 < 0.0f) z0 = 0.0f;
  float e = std::sqrt(d * d + z0 * z0);
  s = (r + r2 - e) * s / (e + 1e-11f) / (1.0f + z);
  out[0] = s * (y - yc) + 0.1f * (x - xc);
  out[1] = -s * (x - xc) + 0.1f * (y - yc);
  out[2] = s * z0;
}

TEST(Tornado, GridNodesMatchFormula) {
  for (float t : {0.0f, 12.5f}) {
    const int res = 17;
    UniformGrid g = make_builtin_field("tornado", {{"res", std::to_string(res)}, {"time", std::to_string(t)}});
    for (int k = 0; k < res; ++k)
      for (int j = 0; j < res; ++j)
        for (int i = 0; i < res; ++i) {
          float e[3];
          tornado_reference(float(i) / (res - 1), float(j) / (res - 1), float(k) / (res - 1), t, e);
          auto v = g.node(i, j, k);
          ASSERT_NEAR(v[0], e[0], 1e-6) << i << "," << j << "," << k;
          ASSERT_NEAR(v[1], e[1], 1e-6);
          ASSERT_NEAR(v[2], e[2], 1e-6);
          // sample() at the node position interpolates to the node value.
          Sample s = g.sample(g.node_position(i, j, k));
          ASSERT_EQ(s.status, SampleStatus::ok);
          ASSERT_NEAR(s.v.x, e[0], 1e-6);
        }
  }
}

TEST(Rotation, RigidRotationAboutZ) {
  UniformGrid g = make_builtin_field("rotation", {{"res", "9"}});
  Sample s = g.sample({0.8, 0.5, 0.3});
  ASSERT_EQ(s.status, SampleStatus::ok);
  EXPECT_NEAR(s.v.x, 0.0, 1e-7);
  EXPECT_NEAR(s.v.y, 0.3, 1e-7);  // omega x r with omega = z, r = (0.3, 0, *)
  EXPECT_NEAR(s.v.z, 0.0, 1e-7);
}

TEST(Abc, NodesMatchFormula) {
  UniformGrid g = make_builtin_field("abc", {{"res", "8"}});
  const double A = std::sqrt(3.0), B = std::sqrt(2.0), C = 1.0;
  for (int n = 0; n < 8; ++n) {
    Point3 p = g.node_position(n, (n * 3) % 8, (n * 5) % 8);
    auto v = g.node(n, (n * 3) % 8, (n * 5) % 8);
    EXPECT_NEAR(v[0], A * std::sin(p.z) + C * std::cos(p.y), 1e-6);
    EXPECT_NEAR(v[1], B * std::sin(p.x) + A * std::cos(p.z), 1e-6);
    EXPECT_NEAR(v[2], C * std::sin(p.y) + B * std::cos(p.x), 1e-6);
  }
  EXPECT_NEAR(g.bounds().max.x, 2 * std::numbers::pi, 1e-12);
}

TEST(FieldSpec, Parses) {
  FieldSpec s = parse_field_spec("builtin:tornado?res=96&time=0");
  EXPECT_TRUE(s.builtin);
  EXPECT_EQ(s.name, "tornado");
  EXPECT_EQ(s.options.at("res"), "96");
  EXPECT_EQ(s.options.at("time"), "0");
  FieldSpec f = parse_field_spec("data/grid.bin?q=sol.bin");
  EXPECT_FALSE(f.builtin);
  EXPECT_EQ(f.name, "data/grid.bin");
}

TEST(FieldSpec, RejectsMalformed) {
  for (const char* bad : {"builtin:", "builtin:tornado?", "builtin:tornado?res", "builtin:tornado?=3",
                          "builtin:tornado?res=3&res=4", "builtin:tornado?res=3&", "?res=3"})
    EXPECT_THROW(parse_field_spec(bad), UsageError) << bad;
  EXPECT_THROW(load_field(parse_field_spec("builtin:nope")), UsageError);
  EXPECT_THROW(load_field(parse_field_spec("builtin:tornado?res=1")), UsageError);
  EXPECT_THROW(load_field(parse_field_spec("builtin:tornado?res=abc")), UsageError);
  EXPECT_THROW(load_field(parse_field_spec("builtin:tornado?colour=3")), UsageError);
  EXPECT_THROW(load_field(parse_field_spec("no/such/file.vti")), InputError);
}

}  // namespace
}  // namespace flowscene
