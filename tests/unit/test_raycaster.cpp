// The reference ray caster against analytic answers: an emissive tube's colour and
// projected width, and the emission-absorption integral through a uniform slab.
#include "render/camera.h"
#include "render/raycaster.h"
#include "scene/manifest.h"

#include "grey_quad.h"

#include <gtest/gtest.h>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

namespace flowscene {
namespace {

class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name)
      : path_(std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()))) {
    std::filesystem::create_directories(path_ / "curves");
    std::filesystem::create_directories(path_ / "volumes");
  }
  ~ScratchDir() { std::filesystem::remove_all(path_); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

Manifest base_manifest(int size) {
  Manifest m;
  m.camera.position = {0.5, -3, 0.5};
  m.camera.look_at = {0.5, 0.5, 0.5};
  m.camera.up = {0, 0, 1};
  m.camera.fov_deg = 30;
  m.render.width = m.render.height = size;
  m.render.background = {0.1, 0.2, 0.3};
  m.render.samples = 1;
  m.render.validation = true;
  return m;
}

void write_straight_tube(const std::filesystem::path& file, float radius, const float color[3]) {
  // One curve of 3 points along x through the look-at point.
  CurvesLayout l = curves_layout(1, 3);
  std::string bytes(l.total, '\0');
  std::uint32_t offsets[2] = {0, 3};
  float pos[9] = {-1, 0.5, 0.5, 0.5, 0.5, 0.5, 2, 0.5, 0.5};
  float rad[3] = {radius, radius, radius};
  float col[9];
  for (int i = 0; i < 3; ++i) std::memcpy(col + 3 * i, color, 12);
  std::memcpy(&bytes[l.offsets], offsets, sizeof offsets);
  std::memcpy(&bytes[l.positions], pos, sizeof pos);
  std::memcpy(&bytes[l.radius], rad, sizeof rad);
  std::memcpy(&bytes[l.color], col, sizeof col);
  std::ofstream(file, std::ios::binary) << bytes;
}

// The wall y = 0.8 facing the camera, two diffuse grey (0.5) triangles, written to
// DIR/meshes/wall.bin and added to m.
void add_grey_wall(Manifest& m, const std::filesystem::path& dir) {
  testing::add_grey_quad(m, dir, "wall", {{{-1, 0.8f, -1}, {2, 0.8f, -1}, {2, 0.8f, 2}, {-1, 0.8f, 2}}});
}

TEST(Reference, EmissiveTubeColourAndWidth) {
  ScratchDir dir("flowscene_tube");
  const int size = 101;
  Manifest m = base_manifest(size);
  const float color[3] = {0.8f, 0.4f, 0.1f};
  const float radius = 0.1f;
  m.curves.push_back({"tube", "curves/tube.bin", 1, 3, Shading::emission});
  write_straight_tube(dir.path() / "curves/tube.bin", radius, color);
  std::ofstream(dir.path() / "manifest.json") << manifest_to_json(m);

  Image img = render_reference(dir.path() / "manifest.json", {});
  const int c = size / 2;
  for (int k = 0; k < 3; ++k) EXPECT_FLOAT_EQ(img.pixel(c, c)[k], color[k]);
  EXPECT_FLOAT_EQ(img.pixel(c, 2)[2], 0.3f);  // background above the tube

  // Projected half-width of a cylinder of radius R at distance D: the silhouette
  // ray is tangent, at angle asin(R/D) from the axis.
  Camera cam(m.camera, size, size);
  double px, py;
  cam.project(m.camera.look_at, px, py);
  const double D = 3.5, angle = std::asin(radius / D);
  const double half_width_px = std::tan(angle) / std::tan(15.0 * std::numbers::pi / 180.0) * size / 2;
  int covered = 0;
  for (int y = 0; y < size; ++y) covered += img.pixel(c, y)[0] > 0.45f ? 1 : 0;
  EXPECT_NEAR(covered, 2 * half_width_px, 1.0);
}

// Depth of field: the tube lies at depth d = 3.5 behind a lens of radius r focused
// at f. Each point blurs into a disc of diameter 2 r |d - f| / d on the focus
// plane (CameraDesc); across the tube the picture is then the tube's band
// convolved with the disc's marginal, whose variance is R^2 / 4 for a disc of
// radius R. Focused on the tube the band stays sharp.
TEST(Reference, DepthOfFieldBlursByTheThinLensDisc) {
  ScratchDir dir("flowscene_dof");
  const int size = 101;
  const float color[3] = {0.8f, 0.4f, 0.1f};
  const float radius = 0.02f;
  write_straight_tube(dir.path() / "curves/tube.bin", radius, color);
  const double d = 3.5, r = 0.15;  // blur discs of 3 to 8 pixels radius: far above the sampling's grain
  // Variance (pixels^2) of the red excess over the background down the middle column.
  auto profile_variance = [&](double focus) {
    Manifest m = base_manifest(size);
    m.render.samples = 64;
    m.camera.aperture_radius = r, m.camera.focus_distance = focus;
    m.curves.push_back({"tube", "curves/tube.bin", 1, 3, Shading::emission});
    std::ofstream(dir.path() / "manifest.json") << manifest_to_json(m);
    const Image img = render_reference(dir.path() / "manifest.json", {});
    double w = 0, mean = 0, second = 0;
    for (int y = 0; y < size; ++y)
      for (int x = size / 2 - 2; x <= size / 2 + 2; ++x) {
        const double e = img.pixel(x, y)[0] - 0.1;
        w += e, mean += e * (y + 0.5), second += e * (y + 0.5) * (y + 0.5);
      }
    mean /= w;
    return second / w - mean * mean;
  };
  const double pixels_per_unit_at = size / (2.0 * std::tan(15.0 * std::numbers::pi / 180.0));  // times 1 / depth
  const double band_px = 2 * radius / d * pixels_per_unit_at;
  const double sharp = profile_variance(d);
  EXPECT_NEAR(sharp, band_px * band_px / 12 + 1.0 / 12, 0.15);  // the band and the pixel's box
  for (double focus : {1.75, 2.5, 6.0}) {
    // The blur disc's radius in pixels: 2 r |d - f| / d across at the focus plane, seen from distance f.
    const double blur_radius_px = r * std::fabs(d - focus) / d / focus * pixels_per_unit_at;
    const double expected = sharp + blur_radius_px * blur_radius_px / 4;
    EXPECT_NEAR(profile_variance(focus), expected, 0.06 * expected) << "focus " << focus;
  }
}

// One sun's shadows: a diffuse tube in front of a diffuse wall, lit from above
// and in front, shades the wall where the tube hides the sun: there the wall gets
// the ambient 0.12 alone, elsewhere 0.12 + 0.85 I cos (docs/manifest.md).
TEST(Reference, SunCastsAHardShadow) {
  ScratchDir dir("flowscene_shadow");
  std::filesystem::create_directories(dir.path() / "meshes");
  const int size = 101;
  Manifest m = base_manifest(size);
  m.render.validation = false;
  m.lights.push_back({});
  m.lights.back().direction = {0, 1, -1};  // travels away from the camera and down, 45 degrees
  m.lights.back().intensity = 1.0;
  const float grey[3] = {0.5f, 0.5f, 0.5f};
  m.curves.push_back({"tube", "curves/tube.bin", 1, 3, Shading::diffuse});
  write_straight_tube(dir.path() / "curves/tube.bin", 0.05f, grey);
  add_grey_wall(m, dir.path());
  std::ofstream(dir.path() / "manifest.json") << manifest_to_json(m);

  const Image img = render_reference(dir.path() / "manifest.json", {});
  const Camera cam(m.camera, size, size);
  auto wall_at = [&](double z) {
    double px, py;
    EXPECT_TRUE(cam.project({0.5, 0.8, z}, px, py));
    return img.pixel(int(px), int(py))[0];
  };
  // The tube's axis (z = 0.5) casts its shadow 0.3 lower on the wall (45 degrees).
  const double lit = 0.5 * (0.12 + 0.85 * std::sqrt(0.5)), dark = 0.5 * 0.12;
  EXPECT_NEAR(wall_at(0.2), dark, 1e-6);
  EXPECT_NEAR(wall_at(0.05), lit, 1e-6);
  EXPECT_NEAR(wall_at(0.75), lit, 1e-6);

  // An 8-degree disc, 4 x 4 rays per pixel: each edge of the shadow turns into a
  // penumbra about 0.08 tall on the wall (0.42 from the tube at 45 degrees), some
  // four pixels, while its middle stays dark. Counted down the wall's column of
  // pixels under the tube: values strictly between shadow and light.
  m.render.samples = 16;
  auto render_with_angle = [&](double angle) {
    m.lights.back().angle_deg = angle;
    std::ofstream(dir.path() / "manifest.json") << manifest_to_json(m);
    return render_reference(dir.path() / "manifest.json", {});
  };
  const Image hard = render_with_angle(0.0), soft = render_with_angle(8.0);
  double top_x, top_y, bottom_x, bottom_y;
  ASSERT_TRUE(cam.project({0.5, 0.8, 0.4}, top_x, top_y));
  ASSERT_TRUE(cam.project({0.5, 0.8, 0.0}, bottom_x, bottom_y));
  auto in_between = [&](const Image& image) {
    int n = 0;
    for (int y = int(top_y); y <= int(bottom_y); ++y) {
      const double v = image.pixel(int(top_x), y)[0];
      n += v > dark + 0.05 * (lit - dark) && v < lit - 0.05 * (lit - dark);
    }
    return n;
  };
  EXPECT_LE(in_between(hard), 2);  // the two edges, antialiased
  EXPECT_GE(in_between(soft), 5);
  double cx, cy;
  ASSERT_TRUE(cam.project({0.5, 0.8, 0.2}, cx, cy));
  EXPECT_NEAR(soft.pixel(int(cx), int(cy))[0], dark, 1e-6);
}

// A sun's light through an absorbing slab: the wall behind it is lit by
// 0.85 I cos * exp(-sigma * path) (Blender and POV-Ray let volumes shade what
// lies behind them, and so does the reference). The slab spans y in [0.5, 0.75]
// above the wall point, clear of the camera's ray; the sun travels down at 45
// degrees, so its path through the slab is 0.25 sqrt(2).
TEST(Reference, VolumesShadeTheSurfacesBehindThem) {
  ScratchDir dir("flowscene_volume_shadow");
  std::filesystem::create_directories(dir.path() / "meshes");
  openvdb::initialize();
  const double h = 0.0125;
  auto grid = openvdb::FloatGrid::create(0.0f);
  grid->setName("density");
  auto xform = openvdb::math::Transform::createLinearTransform(h);
  xform->postTranslate(openvdb::Vec3d(0.2 + 0.5 * h, 0.5 + 0.5 * h, 0.52 + 0.5 * h));
  grid->setTransform(xform);
  grid->fill(openvdb::CoordBBox(openvdb::Coord(0, 0, 0), openvdb::Coord(47, 19, 29)), 1.0f, true);  // 0.6 x 0.25 x 0.375
  openvdb::io::File(dir.path().string() + "/volumes/slab.vdb").write({grid});

  const int size = 101;
  Manifest m = base_manifest(size);
  m.render.validation = false;
  m.lights.push_back({});
  m.lights.back().direction = {0, 1, -1};
  m.lights.back().intensity = 1.0;
  add_grey_wall(m, dir.path());
  const Camera cam(m.camera, size, size);
  double px, py;
  ASSERT_TRUE(cam.project({0.5, 0.8, 0.5}, px, py));
  const double cosine = std::sqrt(0.5);
  for (double sigma : {0.0, 1.0, 4.0}) {
    VolumeDesc v;
    v.name = "slab", v.file = "volumes/slab.vdb", v.grid = "density";
    v.emission = 0, v.absorption = sigma, v.step_voxels = 0.25;
    m.volumes = {v};
    std::ofstream(dir.path() / "manifest.json") << manifest_to_json(m);
    const Image img = render_reference(dir.path() / "manifest.json", {});
    const double T = std::exp(-sigma * 0.25 * std::sqrt(2.0));
    EXPECT_NEAR(img.pixel(int(px), int(py))[0], 0.5 * (0.12 + 0.85 * cosine * T), 2e-3) << "sigma " << sigma;
  }
}

// A slab of density 1: voxels [0, n)^3 of spacing h, the first centred at
// 0.25 + h / 2 on every axis, as volumes/slab.vdb's grid "density".
void write_unit_slab(const std::filesystem::path& file, double h, int n) {
  openvdb::initialize();
  auto grid = openvdb::FloatGrid::create(0.0f);
  grid->setName("density");
  auto xform = openvdb::math::Transform::createLinearTransform(h);
  xform->postTranslate(openvdb::Vec3d(0.25 + 0.5 * h));
  grid->setTransform(xform);
  grid->fill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(n - 1)), 1.0f, true);
  openvdb::io::File(file.string()).write({grid});
}

TEST(Reference, UniformSlabMatchesEmissionAbsorptionIntegral) {
  ScratchDir dir("flowscene_slab");
  const double h = 1.0 / 32;
  const int n = 16;  // active voxels per axis
  write_unit_slab(dir.path() / "volumes/slab.vdb", h, n);

  for (double sigma : {0.5, 4.0}) {
    Manifest m = base_manifest(33);
    const double emission = 2.0;
    VolumeDesc v;
    v.name = "slab", v.file = "volumes/slab.vdb", v.grid = "density";
    v.emission_color = {1.0, 0.5, 0.25}, v.emission = emission, v.absorption = sigma, v.step_voxels = 0.25;
    m.volumes.push_back(v);
    std::ofstream(dir.path() / "manifest.json") << manifest_to_json(m);
    Image img = render_reference(dir.path() / "manifest.json", {});
    // Trilinear density is 1 inside and ramps to 0 over one voxel at each face, so
    // the optical depth along the axis is exactly sigma * n * h; with emission
    // proportional to absorption, L = (e / sigma) c (1 - T) + T * background.
    const double T = std::exp(-sigma * n * h);
    const double bg[3] = {0.1, 0.2, 0.3}, c[3] = {1.0, 0.5, 0.25};
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(img.pixel(16, 16)[k], emission / sigma * c[k] * (1 - T) + T * bg[k], 2e-4) << sigma;
  }
}

// Two media over the same slab (two volumes on one grid, as the combustor's density
// and helicity): one medium whose coefficients are the sums, so
// L = (e1 c1 + e2 c2) / (s1 + s2) (1 - T) + T bg with T = exp(-(s1 + s2) n h), as
// Blender and POV-Ray integrate overlapping media. Marching the volumes one after
// the other instead would dim the second by all of the first (blue here: 0.12
// instead of 0.40).
TEST(Reference, OverlappingVolumesAreIntegratedTogether) {
  ScratchDir dir("flowscene_two_slabs");
  const double h = 1.0 / 32;
  const int n = 16;  // active voxels per axis
  write_unit_slab(dir.path() / "volumes/slab.vdb", h, n);

  Manifest m = base_manifest(33);
  const double sigma[2] = {4.0, 0.5}, emission = 2.0;
  const Rgb colour[2] = {{1, 0, 0}, {0, 0, 1}};
  for (int v = 0; v < 2; ++v) {
    VolumeDesc desc;
    desc.name = v ? "blue" : "red", desc.file = "volumes/slab.vdb", desc.grid = "density";
    desc.emission_color = colour[v], desc.emission = emission, desc.absorption = sigma[v], desc.step_voxels = 0.25;
    m.volumes.push_back(desc);
  }
  std::ofstream(dir.path() / "manifest.json") << manifest_to_json(m);
  const Image img = render_reference(dir.path() / "manifest.json", {});
  const double s = sigma[0] + sigma[1], T = std::exp(-s * n * h), bg[3] = {0.1, 0.2, 0.3};
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(img.pixel(16, 16)[k], emission * (colour[0][k] + colour[1][k]) / s * (1 - T) + T * bg[k], 2e-4)
        << "channel " << k;
}

// A volume file with NaN and infinite voxels (written by another tool, or by hand):
// the reference must render it, as a volume and as an isosurface, without reading
// outside its tables (a NaN indexed the step table with an undefined integer and
// crashed it), and every pixel is finite. A NaN value counts as t = 0 (clamp_unit);
// a NaN colour emits nothing.
TEST(Reference, NonFiniteVoxelsGiveFinitePictures) {
  ScratchDir dir("flowscene_nan_slab");
  const double h = 1.0 / 32;
  const int n = 16;
  write_unit_slab(dir.path() / "volumes/slab.vdb", h, n);
  openvdb::io::File file((dir.path() / "volumes/slab.vdb").string());
  file.open();
  auto grid = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("density"));
  file.close();
  // Every voxel of the slab's central column in z NaN, the next column +inf, the one before -inf.
  for (int k = 0; k < n; ++k) {
    grid->tree().setValue(openvdb::Coord(n / 2, n / 2, k), std::numeric_limits<float>::quiet_NaN());
    grid->tree().setValue(openvdb::Coord(n / 2 + 1, n / 2, k), std::numeric_limits<float>::infinity());
    grid->tree().setValue(openvdb::Coord(n / 2 - 1, n / 2, k), -std::numeric_limits<float>::infinity());
  }
  // A colour grid on the same voxels, NaN along the slab's central column in y.
  auto colour = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
  colour->setName("colour");
  colour->setTransform(grid->transform().copy());
  colour->fill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(n - 1)), openvdb::Vec3s(1.0f, 0.5f, 0.25f), true);
  for (int j = 0; j < n; ++j)
    colour->tree().setValue(openvdb::Coord(n / 2, j, n / 2), openvdb::Vec3s(std::numeric_limits<float>::quiet_NaN()));
  openvdb::io::File((dir.path() / "volumes/slab.vdb").string()).write({grid, colour});
  Manifest m = base_manifest(33);
  VolumeDesc v;
  v.name = "slab", v.file = "volumes/slab.vdb", v.grid = "density", v.emission = 2.0, v.absorption = 4.0;
  for (const char* colours : {"", "colour"}) {
    v.color_grid = colours;
    m.volumes = {v};
    std::ofstream(dir.path() / "manifest.json") << manifest_to_json(m);
    const Image img = render_reference(dir.path() / "manifest.json", {});
    for (float value : img.rgba) ASSERT_TRUE(std::isfinite(value)) << "colour grid '" << colours << "'";
  }
  // The same grid as an isosurface at 0.5, lit and casting shadows.
  m.volumes.clear();
  m.isosurfaces.push_back({"slab", "volumes/slab.vdb", "density", 0.5, {0.8, 0.8, 0.8}, Shading::diffuse});
  m.lights.push_back({});
  m.render.validation = false;
  std::ofstream(dir.path() / "manifest.json") << manifest_to_json(m);
  const Image surface = render_reference(dir.path() / "manifest.json", {});
  for (float value : surface.rgba) ASSERT_TRUE(std::isfinite(value));
}

}  // namespace
}  // namespace flowscene
