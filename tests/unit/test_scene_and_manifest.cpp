// Scene files (validation messages) and the manifest (round trip, bad input).
#include "scene/build_scene.h"
#include "scene/manifest.h"
#include "scene/scene_spec.h"
#include "shape/colormap.h"
#include "shape/transfer_function.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <filesystem>
#include <fstream>
#include <sstream>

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

// Names become file names: nothing that leaves the output folder or is not a
// plain name. Integers beyond 2^53 are numbers too (toml++ gave no double for them).
TEST(SceneSpec, NamesAreFileNamesAndBigIntegersAreNumbers) {
  EXPECT_NE(error_of("[streamlines.\"../x\"]\n").find("name '../x' must be 1 to 64 letters"), std::string::npos);
  EXPECT_NE(error_of("[[looks]]\ntype = \"section\"\nname = \"a/b\"\n").find("s.toml:line 3, key 'looks[0].name'"),
            std::string::npos);
  EXPECT_NE(error_of("[[looks]]\ntype = \"section\"\nname = \"" + std::string(65, 'n') + "\"\n").find("1 to 64"),
            std::string::npos);
  EXPECT_EQ(error_of("[streamlines.core-2_b]\n"), "");
  EXPECT_NE(error_of("[camera]\nshift = [9007199254740993, 0]\n"), "");  // a clear message, not a bad optional
}

// What the manifest reader or the renderers refuse is refused when the scene is
// read, with the scene file's line, before any work (a fuzzer found each).
TEST(SceneSpec, WhatTheRenderersCannotTakeIsRefusedFirst) {
  const std::string trace =
      "[streamlines.s]\nseeding = \"evenly\"\n[[looks]]\ntype = \"trace_volume\"\nstreamlines = \"s\"\nclip_planes = ";
  EXPECT_NE(error_of(trace + "[[1, 0, 0, nan]]\n").find("line 6, key 'looks[0].clip_planes': values must be finite"),
            std::string::npos);
  EXPECT_NE(error_of(trace + "[[1e-300, 0, 0, 1e300]]\n").find("too large for its normal"), std::string::npos);
  EXPECT_NE(error_of("[camera]\nposition = [1e308, -1e308, 1e308]\n").find("key 'camera.position': coordinates must lie within"),
            std::string::npos);
  EXPECT_NE(error_of("[camera]\nposition = [1e15, 1e15, 1e15]\nlook_at = [-1e15, -1e15, -1e15]\nup = [0, 1, 0]\n"
                     "projection = \"orthographic\"\n")
                .find("wider than 1e15; give ortho_width"),
            std::string::npos);
  EXPECT_NE(error_of("[camera]\northo_width = 1e30\n").find("camera.ortho_width"), std::string::npos);
  EXPECT_NE(error_of("[light]\ndirection = [0, 0, 0]\n").find("light.direction': must not be zero"), std::string::npos);
  // Depth of field focuses on look_at unless told otherwise: it too must be in reach.
  EXPECT_NE(error_of("[camera]\nposition = [1e15, 1e15, 1e15]\nlook_at = [-1e15, -1e15, -1e15]\nup = [0, 1, 0]\n"
                     "aperture_radius = 0.01\n")
                .find("too far to focus on; give focus_distance"),
            std::string::npos);
  // A built-in field's name and options, and a trace volume's radius against its
  // voxel, are checked where the message can name the scene file and line.
  EXPECT_NE(error_of("field = \"builtin:tornadoo\"\n").find("s.toml:line 1, key 'field': unknown built-in field"),
            std::string::npos);
  EXPECT_NE(error_of("field = \"builtin:tornado?res=abc\"\n").find("key 'field': builtin:tornado option res"),
            std::string::npos);
  EXPECT_NE(error_of("field = \"builtin:tornado?res=16&&time=0\"\n").find("option '' is not key=value"),
            std::string::npos);
  EXPECT_NE(error_of(trace.substr(0, trace.find("clip_planes")) + "voxel_size = 16385\nradius = 0.012\n")
                .find("line 7, key 'looks[0].radius': must be more than a millionth of voxel_size"),
            std::string::npos);
  // Directions of ordinary size are kept as written (the manifest shows them so).
  const SceneSpec plain = parse_scene("[light]\ndirection = [-1, 2, -3]\n", "s.toml");
  EXPECT_EQ(plain.lights.at(0).direction.x, -1.0);
  EXPECT_EQ(plain.lights.at(0).direction.z, -3.0);

  // Huge and tiny directions are directions: they normalize to the unit vector
  // they point along, where |v| itself would overflow to inf or underflow to 0.
  for (double scale : {1e200, 1e-300}) {
    std::ostringstream text;
    text << "[light]\ndirection = [" << scale << ", " << -scale << ", " << scale << "]\n[style]\ntone = true\n"
         << "[camera]\nup = [0, 0, " << scale << "]\n"
         << trace << "[[" << scale << ", 0, 0, 0.5]]\n";
    const SceneSpec s = parse_scene(text.str(), "s.toml");
    ASSERT_EQ(s.lights.size(), 1u);
    const Vec3 l = normalize(s.lights[0].direction);
    EXPECT_NEAR(l.x, 1 / std::sqrt(3.0), 1e-15) << scale;
    EXPECT_NEAR(l.y, -1 / std::sqrt(3.0), 1e-15) << scale;
    EXPECT_NEAR(length(s.render.style.light), 1.0, 1e-15) << scale;
    EXPECT_EQ(s.camera.up.z, 1.0) << scale;
    ASSERT_EQ(s.trace_volumes.size(), 1u);
    // The plane x = -0.5 / scale: the same plane, its normal now (1, 0, 0).
    const auto& c = s.trace_volumes[0].clip_planes.at(0);
    EXPECT_EQ(c[0], 1.0);
    EXPECT_DOUBLE_EQ(c[3], 0.5 / scale);
  }
}

// A 50 mm lens on Blender's default 36 mm sensor (fit Horizontal) spans
// 2 atan(18 / 50) = 39.6 degrees across.
TEST(SceneSpec, FocalLengthGivesTheFieldOfView) {
  SceneSpec a = parse_scene("[camera]\nfocal_length = 50\n", "s.toml");
  EXPECT_NEAR(a.camera.fov_deg, 2 * std::atan(18.0 / 50.0) * 180 / std::numbers::pi, 1e-12);
  SceneSpec b = parse_scene("[camera]\nfocal_length = 35\nsensor_width = 23.6\n", "s.toml");
  EXPECT_NEAR(b.camera.fov_deg, 2 * std::atan(11.8 / 35.0) * 180 / std::numbers::pi, 1e-12);
  EXPECT_NE(error_of("[camera]\nfov = 40\nfocal_length = 50\n").find("either fov or focal_length"), std::string::npos);
  EXPECT_NE(error_of("[camera]\nsensor_width = 36\n").find("only with focal_length"), std::string::npos);
}

TEST(SceneSpec, ProductionPresets) {
  // Resolution presets, overridden by explicit sizes.
  SceneSpec a = parse_scene("[render]\nresolution = \"4k\"\n", "s.toml");
  EXPECT_EQ(a.render.width, 3840);
  EXPECT_EQ(a.render.height, 2160);
  SceneSpec b = parse_scene("[render]\nresolution = \"1080p\"\nwidth = 1000\n", "s.toml");
  EXPECT_EQ(b.render.width, 1000);
  EXPECT_EQ(b.render.height, 1080);
  EXPECT_NE(error_of("[render]\nresolution = \"8k\"\n").find("render.resolution"), std::string::npos);
  // Three-point lighting from the camera: the key comes from the camera's side and
  // above, the rim from behind; fill and rim are weaker and the fill softest.
  SceneSpec c = parse_scene("[camera]\nposition = [0, -3, 0]\nlook_at = [0, 0, 0]\n[light]\npreset = \"three_point\"\n"
                            "intensity = 2.0\n",
                            "s.toml");
  ASSERT_EQ(c.lights.size(), 3u);
  const Vec3 view{0, 1, 0};  // camera to look_at
  EXPECT_GT(dot(c.lights[0].direction, view), 0);  // key travels away from the camera
  EXPECT_LT(c.lights[0].direction.z, 0);           // downwards
  EXPECT_LT(c.lights[2].direction.y, 0);           // rim travels towards the camera
  EXPECT_DOUBLE_EQ(c.lights[0].intensity, 2.0);
  EXPECT_DOUBLE_EQ(c.lights[1].intensity, 0.6);
  EXPECT_DOUBLE_EQ(c.lights[2].intensity, 1.0);
  EXPECT_GT(c.lights[1].angle_deg, c.lights[0].angle_deg);
  EXPECT_NE(error_of("[light]\npreset = \"three_point\"\ndirection = [0, 0, -1]\n").find("light.direction"),
            std::string::npos);
}

TEST(Manifest, RoundTrip) {
  Manifest m;
  m.scene_name = "t";
  m.camera.fov_deg = 33;
  m.render.width = 64;
  m.render.height = 48;
  m.render.background = {0.1, 0.2, 0.3};
  m.lights.push_back({});
  m.lights.back().angle_deg = 7.5;
  m.camera.orthographic = true, m.camera.ortho_width = 2.5, m.camera.shift_x = 0.1, m.camera.shift_y = -0.2;
  m.render.transparent = true;
  m.curves.push_back({"c", "curves/c.bin", 2, 10, Shading::diffuse});
  VolumeDesc v;
  v.name = "helicity", v.file = "volumes/helicity.vdb", v.grid = "helicity";
  v.value_min = -2, v.value_max = 3;
  v.transfer = make_transfer_table("coolwarm", {{0.0, 1.0}, {0.4, 0.0}, {1.0, 0.5}});
  v.emission_color = {1, 0.5, 0.25}, v.emission = 2.0, v.absorption = 3.0, v.step_voxels = 0.25;
  m.volumes.push_back(v);
  auto dir = std::filesystem::temp_directory_path() / ("flowscene_manifest_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "manifest.json") << manifest_to_json(m);
  Manifest r = read_manifest(dir / "manifest.json");
  EXPECT_EQ(r.scene_name, "t");
  EXPECT_DOUBLE_EQ(r.camera.fov_deg, 33);
  EXPECT_EQ(r.render.height, 48);
  EXPECT_DOUBLE_EQ(r.render.background[2], 0.3);
  EXPECT_TRUE(r.render.transparent);
  ASSERT_EQ(r.lights.size(), 1u);
  EXPECT_DOUBLE_EQ(r.lights[0].angle_deg, 7.5);
  EXPECT_TRUE(r.camera.orthographic);
  EXPECT_DOUBLE_EQ(r.camera.ortho_width, 2.5);
  EXPECT_DOUBLE_EQ(r.camera.shift_x, 0.1);
  EXPECT_DOUBLE_EQ(r.camera.shift_y, -0.2);
  ASSERT_EQ(r.curves.size(), 1u);
  EXPECT_EQ(r.curves[0].points, 10u);
  EXPECT_EQ(r.curves[0].shading, Shading::diffuse);
  ASSERT_EQ(r.volumes.size(), 1u);
  EXPECT_DOUBLE_EQ(r.volumes[0].step_voxels, 0.25);
  EXPECT_DOUBLE_EQ(r.volumes[0].value_min, -2);
  EXPECT_DOUBLE_EQ(r.volumes[0].value_max, 3);
  ASSERT_EQ(r.volumes[0].transfer.t.size(), v.transfer.t.size());
  for (double t : {0.0, 0.13, 0.4, 0.77, 1.0}) {
    EXPECT_NEAR(r.volumes[0].transfer.absorption_at(t), v.transfer.absorption_at(t), 1e-12);
    EXPECT_NEAR(r.volumes[0].transfer.emission_at(t)[2], v.transfer.emission_at(t)[2], 1e-12);
  }

  // Other versions, 1.9 included (it was once read as 1), are refused.
  for (const char* version : {"99", "1.9"}) {
    std::ofstream(dir / "bad.json") << "{\"format\": \"flowscene-scene\", \"manifest_version\": " << version << "}";
    try {
      read_manifest(dir / "bad.json");
      ADD_FAILURE() << "version " << version << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("manifest_version': version " + std::string(version) + " is not supported"),
                std::string::npos)
          << e.what();
    }
  }
  // A curves file whose size does not match its manifest entry is refused.
  std::ofstream(dir / "short.bin") << "abc";
  EXPECT_THROW(read_curves_file(dir / "short.bin", 2, 10), InputError);

  // Edited manifests a fuzzer found: a negative curve count (its size check
  // wrapped around, then an empty file was read: SIGSEGV), a camera 1e30 away
  // (Embree's assertion ended the process), a number beyond double and a value of
  // the wrong type (the JSON library's own message, no file).
  const std::string good = manifest_to_json(m);
  auto error_of_edit = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    const std::size_t at = text.find(from);
    if (at == std::string::npos) return std::string("edit not found: ") + from;
    text.replace(at, from.size(), to);
    std::ofstream(dir / "edited.json") << text;
    try {
      read_manifest(dir / "edited.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of_edit("\"curves\": 2", "\"curves\": -1").find("key 'curves[].curves': expected a count"),
            std::string::npos);
  EXPECT_NE(error_of_edit("\"points\": 10", "\"points\": 4.6e18").find("curves[].points"), std::string::npos);
  EXPECT_NE(error_of_edit("\"ortho_width\": 2.5", "\"ortho_width\": 1e300").find("within +-1e15"), std::string::npos);
  EXPECT_NE(error_of_edit("\"ortho_width\": 2.5", "\"ortho_width\": 1e999").find("edited.json: unexpected JSON value"),
            std::string::npos);
  const std::string validation = std::string("\"validation\": ") + (m.render.validation ? "true" : "false");
  const std::string wrong_type = error_of_edit(validation, "\"validation\": 3");
  EXPECT_NE(wrong_type.find("type must be boolean"), std::string::npos) << wrong_type;
  std::filesystem::remove_all(dir);
}

TEST(TransferFunction, TableHoldsOpacityExactlyAndEmissionIsOpacityTimesColour) {
  const std::vector<std::array<double, 2>> opacity{{0.0, 0.0}, {0.3, 0.0}, {0.55, 0.8}, {1.0, 1.0}};
  TransferTable t = make_transfer_table("viridis", opacity);
  ASSERT_LE(t.t.size(), TransferTable::max_entries);
  EXPECT_EQ(t.t.front(), 0.0);
  EXPECT_EQ(t.t.back(), 1.0);
  // The opacity is piecewise linear through its points and every point is an
  // entry, so the table reproduces it everywhere.
  for (double x = 0; x <= 1.0; x += 0.01) EXPECT_NEAR(t.absorption_at(x), opacity_at(opacity, x), 1e-12) << x;
  // At the entries E = O * C exactly; between them within the colormap's curvature.
  for (std::size_t i = 0; i < t.t.size(); ++i) {
    const Rgb c = colormap_linear("viridis", t.t[i]);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(t.emission[i][k], t.absorption[i] * c[k], 1e-12);
  }
  for (double x = 0; x <= 1.0; x += 0.01) {
    const Rgb c = colormap_linear("viridis", x);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(t.emission_at(x)[k], opacity_at(opacity, x) * c[k], 0.02) << x;
  }
  // Diverging maps default to opacity |2t - 1|: transparent at zero.
  TransferTable d = make_transfer_table("coolwarm", default_opacity("coolwarm"));
  EXPECT_NEAR(d.absorption_at(0.5), 0.0, 1e-12);
  EXPECT_NEAR(d.absorption_at(0.0), 1.0, 1e-12);
  EXPECT_NEAR(d.absorption_at(0.75), 0.5, 1e-12);
  // Colour points of one's own are entries too, so the colour is exact there.
  TransferTable own = make_transfer_table("gray", {{0.0, 1.0}, {1.0, 1.0}}, {{0.0, 1, 0, 0}, {0.3, 0, 1, 0}, {1.0, 0, 0, 1}});
  EXPECT_NEAR(own.emission_at(0.3)[1], 1.0, 1e-12);
  EXPECT_NEAR(own.emission_at(0.15)[0], 0.5, 1e-12);
  EXPECT_NEAR(own.emission_at(0.65)[2], 0.5, 1e-12);
  // Sixteen opacity points still fit in 32 entries.
  std::vector<std::array<double, 2>> many;
  for (int i = 0; i < 16; ++i) many.push_back({i / 15.0, (i % 2) * 1.0});
  TransferTable m = make_transfer_table("magma", many);
  EXPECT_LE(m.t.size(), TransferTable::max_entries);
  for (const auto& p : many) EXPECT_NEAR(m.absorption_at(p[0]), p[1], 1e-12);
}

TEST(SceneSpec, ScalarVolumeLooks) {
  SceneSpec s = parse_scene(
      "[[looks]]\ntype = \"scalar_volume\"\nquantity = \"helicity\"\ncolormap = \"coolwarm\"\nrange = [-2, 2]\n"
      "opacity = [[0, 1], [0.5, 0], [1, 1]]\n",
      "s.toml");
  ASSERT_EQ(s.scalar_volumes.size(), 1u);
  EXPECT_EQ(s.scalar_volumes[0].quantity, "helicity");
  EXPECT_DOUBLE_EQ((*s.scalar_volumes[0].range)[0], -2);
  EXPECT_EQ(s.scalar_volumes[0].opacity.size(), 3u);
  const std::string head = "[[looks]]\ntype = \"scalar_volume\"\n";
  EXPECT_NE(error_of(head + "quantity = \"helicty\"\n").find("unknown quantity"), std::string::npos);
  EXPECT_NE(error_of(head + "colormap = \"jet\"\n").find("not one of"), std::string::npos);
  EXPECT_NE(error_of(head + "range = [2, 1]\n").find("max > min"), std::string::npos);
  EXPECT_NE(error_of(head + "opacity = [[0.5, 1], [0.2, 0]]\n").find("increase"), std::string::npos);
  EXPECT_NE(error_of(head + "opacty = [[0, 1], [1, 0]]\n").find("opacity"), std::string::npos);  // did you mean
  EXPECT_NE(error_of(head + "colors = [[0, 1, 0, 0], [0, 0, 1, 0]]\n").find("increase"), std::string::npos);
  EXPECT_NE(error_of(head + "quantity = \"line_density\"\nstreamlines = \"none\"\n").find("no streamline set"),
            std::string::npos);
}

TEST(SceneSpec, PerCellAttenuationScalesByTheVoxel) {
  // Seed 002's equal weight per cell: coefficients per cell crossed become per
  // world unit divided by the voxel size, so halving the voxel doubles them.
  const std::string look = "field = \"builtin:tornado?res=16\"\n[[looks]]\ntype = \"scalar_volume\"\n"
                           "quantity = \"speed\"\nemission = 2.0\nabsorption = 3.0\nattenuation = \"per_cell\"\n";
  BuiltScene coarse = build_scene(parse_scene(look + "voxel_size = 0.1\n", "s.toml"));
  BuiltScene fine = build_scene(parse_scene(look + "voxel_size = 0.05\n", "s.toml"));
  ASSERT_EQ(coarse.volumes.size(), 1u);
  EXPECT_NEAR(coarse.volumes[0].absorption, 30.0, 1e-9);
  EXPECT_NEAR(coarse.volumes[0].emission, 20.0, 1e-9);
  EXPECT_NEAR(fine.volumes[0].absorption, 60.0, 1e-9);
  BuiltScene exponential = build_scene(parse_scene(
      "field = \"builtin:tornado?res=16\"\n[[looks]]\ntype = \"scalar_volume\"\nquantity = \"speed\"\n"
      "absorption = 3.0\nvoxel_size = 0.1\n",
      "s.toml"));
  EXPECT_NEAR(exponential.volumes[0].absorption, 3.0, 1e-12);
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
