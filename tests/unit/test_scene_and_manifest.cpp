// Scene files (validation messages) and the manifest (round trip, bad input).
#include "scene/manifest.h"
#include "scene/scene_spec.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace flowscene {
namespace {

std::string error_of(const std::string& text) {
  try {
    parse_scene(text, "s.toml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(SceneSpec, DemoParses) {
  SceneSpec s = parse_scene(demo_scene_text(), "<demo>");
  EXPECT_EQ(s.name, "tornado");
  ASSERT_EQ(s.streamlines.size(), 1u);
  EXPECT_EQ(s.streamlines[0].seeding.count, 40);
  ASSERT_EQ(s.tubes.size(), 1u);
  ASSERT_TRUE(s.density.has_value());
  EXPECT_EQ(s.render.width, 320);
}

TEST(SceneSpec, TypoNamesLineKeyAndSuggestion) {
  std::string e = error_of("name = \"x\"\n[camera]\nfvo = 30\n");
  EXPECT_NE(e.find("s.toml:line 3"), std::string::npos) << e;
  EXPECT_NE(e.find("camera.fvo"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'fov'"), std::string::npos) << e;
}

TEST(SceneSpec, StreamlineSetsChooseTheirIntegrator) {
  SceneSpec s = parse_scene(
      "[streamlines.a]\nintegrator = \"dopri5\"\ndirection = \"both\"\nrtol = 1e-8\n"
      "[streamlines.b]\n",
      "s.toml");
  ASSERT_EQ(s.streamlines.size(), 2u);
  const auto& a = s.streamlines[0].name == "a" ? s.streamlines[0] : s.streamlines[1];
  const auto& b = s.streamlines[0].name == "a" ? s.streamlines[1] : s.streamlines[0];
  EXPECT_EQ(a.trace.integrator, Integrator::dopri5);
  EXPECT_EQ(a.trace.direction, TraceDirection::both);
  EXPECT_DOUBLE_EQ(a.trace.rtol, 1e-8);
  EXPECT_EQ(b.trace.integrator, Integrator::rk4);
  EXPECT_NE(error_of("[streamlines.a]\nintegrator = \"rk5\"\n").find("is not one of euler, rk4, dopri5, cellface"),
            std::string::npos);
}

TEST(SceneSpec, RejectsBadValues) {
  EXPECT_NE(error_of("[render]\nwidth = -5\n").find("render.width"), std::string::npos);
  EXPECT_NE(error_of("[[looks]]\ntype = \"tube\"\nstreamlines = \"none\"\n").find("no streamline set"),
            std::string::npos);
  EXPECT_NE(error_of("[[looks]]\ntype = \"glow\"\n").find("not one of"), std::string::npos);
  EXPECT_NE(error_of("name = = 3\n").find("s.toml:line 1"), std::string::npos);
  EXPECT_NE(error_of("[camera]\nposition = [0,0,0]\nlook_at = [0,0,0]\n").find("camera"), std::string::npos);
}

TEST(Manifest, RoundTrip) {
  Manifest m;
  m.scene_name = "t";
  m.camera.fov_deg = 33;
  m.render.width = 64;
  m.render.height = 48;
  m.render.background = {0.1, 0.2, 0.3};
  m.lights.push_back({});
  m.curves.push_back({"c", "curves/c.bin", 2, 10, Shading::diffuse});
  m.volumes.push_back({"density", "volumes/density.vdb", "density", {1, 0.5, 0.25}, 2.0, 3.0, 0.25});
  auto dir = std::filesystem::temp_directory_path() / ("flowscene_manifest_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "manifest.json") << manifest_to_json(m);
  Manifest r = read_manifest(dir / "manifest.json");
  EXPECT_EQ(r.scene_name, "t");
  EXPECT_DOUBLE_EQ(r.camera.fov_deg, 33);
  EXPECT_EQ(r.render.height, 48);
  EXPECT_DOUBLE_EQ(r.render.background[2], 0.3);
  ASSERT_EQ(r.curves.size(), 1u);
  EXPECT_EQ(r.curves[0].points, 10u);
  EXPECT_EQ(r.curves[0].shading, Shading::diffuse);
  ASSERT_EQ(r.volumes.size(), 1u);
  EXPECT_DOUBLE_EQ(r.volumes[0].step_voxels, 0.25);

  std::ofstream(dir / "bad.json") << "{\"format\": \"flowscene-scene\", \"manifest_version\": 99}";
  try {
    read_manifest(dir / "bad.json");
    ADD_FAILURE() << "version 99 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("manifest_version"), std::string::npos);
  }
  // A curves file whose size does not match its manifest entry is refused.
  std::ofstream(dir / "short.bin") << "abc";
  EXPECT_THROW(read_curves_file(dir / "short.bin", 2, 10), InputError);
  std::filesystem::remove_all(dir);
}

TEST(Manifest, CurvesLayoutIsPacked) {
  CurvesLayout l = curves_layout(2, 10);
  EXPECT_EQ(l.positions, 12u);
  EXPECT_EQ(l.radius, 12u + 120u);
  EXPECT_EQ(l.color, 12u + 120u + 40u);
  EXPECT_EQ(l.total, 12u + 120u + 40u + 120u);
}

}  // namespace
}  // namespace flowscene
