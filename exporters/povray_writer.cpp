#include "exporters/povray_writer.h"

#include "exporters/povray_template.h"  // generated: the text of povray_templates/flowscene.inc
#include "io/vdb_file.h"
#include "render/camera.h"
#include "render/raycaster.h"  // pixel_grid_side
#include "scene/plan.h"      // povray_identifier
#include "util/errors.h"
#include "util/format_number.h"
#include "util/write_file.h"

#include <openvdb/openvdb.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "shape/mesh.h"  // frame_around

#include <algorithm>
#include <functional>
#include <map>
#include <cmath>
#include <numbers>
#include <cstdio>
#include <sstream>

namespace flowscene {

namespace {

// Appends `opening` a, b, c> with each number as %.{precision}g.
void append_triple(std::string& out, const char* opening, double a, double b, double c, int precision) {
  out += opening;
  for (double v : {a, b}) {
    append_general(out, v, precision);
    out += ", ";
  }
  append_general(out, c, precision);
  out += '>';
}
// flowscene's world is right-handed, z up; POV-Ray is left-handed, y up.
// Swapping y and z converts between them (one swap = one handedness flip).
void append_pov_vec(std::string& out, double x, double y, double z) { append_triple(out, "<", x, z, y, 9); }
std::string pov_vec(double x, double y, double z) {
  std::string s;
  append_pov_vec(s, x, y, z);
  return s;
}
std::string pov_vec(Point3 p) { return pov_vec(p.x, p.y, p.z); }
std::string pov_vec(Vec3 v) { return pov_vec(v.x, v.y, v.z); }
void append_pov_rgb(std::string& out, double r, double g, double b) { append_triple(out, "rgb <", r, g, b, 7); }
std::string pov_rgb(double r, double g, double b) {
  std::string s;
  append_pov_rgb(s, r, g, b);
  return s;
}
std::string pov_rgb(const Rgb& c) { return pov_rgb(c[0], c[1], c[2]); }

// The curve arrays as POV-Ray declarations. Appended to one string, numbers by
// to_chars: 15,000 streamlines carry 2.7 M points, seven numbers each.
std::string curves_include(const std::string& id, const CurvesData& d) {
  const std::size_t n = d.radius.size(), curves = d.offsets.size() - 1;
  std::string s = "// flowscene curve set '" + id + "': " + std::to_string(curves) + " curves, " + std::to_string(n) +
                  " points\n";
  s += "#declare FS_" + id + "_NCurves = " + std::to_string(curves) + ";\n";
  s += "#declare FS_" + id + "_Offsets = array[" + std::to_string(curves + 1) + "] {";
  for (std::size_t i = 0; i <= curves; ++i) {
    s += i ? "," : "";
    s += i % 16 ? "" : "\n  ";
    s += std::to_string(d.offsets[i]);
  }
  s += "\n};\n";
  if (n == 0) return s;
  s.reserve(s.size() + 100 * n);
  s += "#declare FS_" + id + "_P = array[" + std::to_string(n) + "] {";
  for (std::size_t i = 0; i < n; ++i) {
    s += i ? ",\n  " : "\n  ";
    append_pov_vec(s, d.positions[3 * i], d.positions[3 * i + 1], d.positions[3 * i + 2]);
  }
  s += "\n};\n#declare FS_" + id + "_R = array[" + std::to_string(n) + "] {";
  for (std::size_t i = 0; i < n; ++i) {
    s += i ? "," : "";
    s += i % 8 ? " " : "\n  ";
    append_general(s, d.radius[i], 7);
  }
  s += "\n};\n#declare FS_" + id + "_C = array[" + std::to_string(n) + "] {";
  for (std::size_t i = 0; i < n; ++i) {
    s += i ? ",\n  " : "\n  ";
    append_pov_rgb(s, d.color[3 * i], d.color[3 * i + 1], d.color[3 * i + 2]);
  }
  s += "\n};\n";
  return s;
}

std::string pov_number(double x) {
  std::string s;
  append_general(s, x, 9);
  return s;
}
// A vector as three entries of a POV-Ray `matrix`, in POV-Ray's axis order.
std::string pov_matrix_row(Vec3 w) { return pov_number(w.x) + ", " + pov_number(w.z) + ", " + pov_number(w.y); }

// A mesh2's vertex_vectors: either in world (converted to POV-Ray's frame) or, for glyph
// shapes, in the shape's own frame (a matrix places it).
std::string mesh2_body(const MeshData& d, bool world_frame) {
  std::ostringstream s;
  const std::size_t n = d.positions.size() / 3;
  s << "  vertex_vectors { " << n;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = d.positions[3 * i], y = d.positions[3 * i + 1], z = d.positions[3 * i + 2];
    s << (i % 4 ? ", " : ",\n    ") << (world_frame ? pov_vec(x, y, z) : "<" + pov_number(x) + ", " + pov_number(y) + ", " + pov_number(z) + ">");
  }
  s << " }\n";
  return s.str();
}

// The mesh as a POV-Ray declaration FS_<id>_Mesh with its colours in a
// texture_list: one texture per distinct colour, per face or interpolated between
// a triangle's vertices.
std::string mesh_include(const std::string& id, const MeshDesc& desc, const MeshData& d, bool emissive,
                         const SurfaceStyle& style) {
  std::ostringstream s;
  const std::size_t t = d.triangles.size() / 3, colors = d.color.size() / 3;
  std::map<std::array<float, 3>, std::size_t> index_of;
  std::vector<std::size_t> texture(colors);
  std::vector<std::array<float, 3>> distinct;
  for (std::size_t i = 0; i < colors; ++i) {
    const std::array<float, 3> c{d.color[3 * i], d.color[3 * i + 1], d.color[3 * i + 2]};
    auto [it, fresh] = index_of.emplace(c, distinct.size());
    if (fresh) distinct.push_back(c);
    texture[i] = it->second;
  }
  s << "// flowscene mesh '" << desc.name << "': " << desc.vertices << " vertices, " << t << " triangles\n";
  // Each colour's texture declared first: a texture_list takes layered textures
  // (the style's layers) only by name, and a layered #declare takes its layers
  // only written out (a macro call there is a parse error).
  const std::string layers = std::string(style.tone ? " texture { FS_Tone }" : "") +
                             (style.silhouette ? " texture { FS_Silhouette }" : "");
  for (std::size_t k = 0; k < distinct.size(); ++k)
    s << "#declare FS_" << id << "_T" << k << " = texture { pigment { "
      << pov_rgb(distinct[k][0], distinct[k][1], distinct[k][2]) << " } FS_TubeFinish(" << (emissive ? "true" : "false")
      << ") }" << layers << "\n";
  s << "#declare FS_" << id << "_Mesh = mesh2 {\n" << mesh2_body(d, true);
  s << "  texture_list { " << distinct.size();
  for (std::size_t k = 0; k < distinct.size(); ++k) s << ",\n    texture { FS_" << id << "_T" << k << " }";
  s << " }\n  face_indices { " << t;
  for (std::size_t i = 0; i < t; ++i) {
    const std::uint32_t a = d.triangles[3 * i], b = d.triangles[3 * i + 1], c = d.triangles[3 * i + 2];
    s << ",\n    <" << a << ", " << b << ", " << c << ">, ";
    if (desc.face_colors) s << texture[i];
    else s << texture[a] << ", " << texture[b] << ", " << texture[c];
  }
  s << " }\n}\n";
  return s.str();
}

// A glyph shape declared once (FS_<id>_Shape) and placed per instance by a matrix
// whose rows are the images of the shape's x, y, z axes and its origin.
std::string glyphs_include(const std::string& id, const GlyphsDesc& desc, const MeshData& shape, const GlyphsData& g,
                           bool emissive) {
  std::ostringstream s;
  const std::size_t t = shape.triangles.size() / 3;
  s << "// flowscene glyphs '" << desc.name << "': " << desc.instances << " instances of a " << t << "-triangle shape\n";
  s << "#declare FS_" << id << "_Shape = mesh2 {\n" << mesh2_body(shape, false) << "  face_indices { " << t;
  for (std::size_t i = 0; i < t; ++i)
    s << (i % 4 ? ", " : ",\n    ") << "<" << shape.triangles[3 * i] << ", " << shape.triangles[3 * i + 1] << ", "
      << shape.triangles[3 * i + 2] << ">";
  s << " }\n}\n";
  for (std::size_t i = 0; i < desc.instances; ++i) {
    const Vec3 v{g.vector[3 * i], g.vector[3 * i + 1], g.vector[3 * i + 2]};
    const double scale = length(v);
    if (!(scale > 0)) continue;
    Vec3 e1, e2;
    const Vec3 axis = v / scale;
    frame_around(axis, e1, e2);
    e1 = e1 * scale, e2 = e2 * scale;
    const Vec3 e3 = axis * scale;
    s << "object { FS_" << id << "_Shape texture { pigment { " << pov_rgb(g.color[3 * i], g.color[3 * i + 1], g.color[3 * i + 2])
      << " } FS_TubeFinish(" << (emissive ? "true" : "false") << ") } FS_StyleLayers() matrix <" << pov_matrix_row(e1) << ", " << pov_matrix_row(e2)
      << ", " << pov_matrix_row(e3) << ", " << pov_matrix_row(Vec3{g.position[3 * i], g.position[3 * i + 1], g.position[3 * i + 2]}) << "> }\n";
  }
  return s.str();
}

struct Df3Volume {
  std::string bytes;
  Point3 box_min, box_max;  // world
};

// Dense df3 files over a grid's active region padded by one background voxel on
// every side, axes permuted to POV-Ray's (x, z, y) order; `value` gives each
// voxel's number in [0, 1], stored in `bits` = 8, 16 or 32 bits (big-endian
// integers over their full range; POV-Ray tells the depth from the file's size).
// POV-Ray puts sample m of n at unit coordinate m/n (measured), so the df3 unit
// cube spans index [start, start + n). Slices are filled in parallel: make_value()
// gives each task its own `value` (OpenVDB's accessors cache nodes, so a task
// needs its own); each voxel's bytes have their own place, the same for any
// thread count.
template <typename MakeValue>
Df3Volume make_df3(const openvdb::GridBase& grid, const std::string& file, int bits, const MakeValue& make_value) {
  Df3Volume out;
  openvdb::CoordBBox bbox = grid.evalActiveVoxelBoundingBox();
  if (bbox.empty()) bbox = openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(0));
  bbox.expand(1);
  const openvdb::Coord lo = bbox.min(), dim = bbox.dim();
  if (std::max({dim.x(), dim.y(), dim.z()}) > 65535 || double(dim.x()) * dim.y() * dim.z() > 512.0 * 1024 * 1024)
    throw RunError(file + ": volume too large for a df3 file");

  // POV axes: px = world x, py = world z, pz = world y.
  const int nx = dim.x(), ny = dim.z(), nz = dim.y();
  const int bytes_per_value = bits / 8;
  const double full = bits == 32 ? 4294967295.0 : bits == 16 ? 65535.0 : 255.0;
  out.bytes.assign(6 + std::size_t(bytes_per_value) * nx * ny * nz, '\0');
  auto put = [&](std::size_t at, std::uint32_t v, int bytes) {  // big-endian
    for (int b = bytes - 1; b >= 0; --b) out.bytes[at++] = char((v >> (8 * b)) & 0xff);
  };
  put(0, std::uint32_t(nx), 2);
  put(2, std::uint32_t(ny), 2);
  put(4, std::uint32_t(nz), 2);
  tbb::parallel_for(tbb::blocked_range<int>(0, nz), [&](const tbb::blocked_range<int>& slices) {
    auto value = make_value();
    for (int pz = slices.begin(); pz != slices.end(); ++pz)
      for (int py = 0; py < ny; ++py) {
        std::size_t at = 6 + std::size_t(bytes_per_value) * nx * (std::size_t(py) + std::size_t(ny) * pz);
        for (int px = 0; px < nx; ++px, at += std::size_t(bytes_per_value))
          put(at, std::uint32_t(std::llround(std::clamp(value(lo + openvdb::Coord(px, pz, py)), 0.0, 1.0) * full)),
              bytes_per_value);
      }
  });
  openvdb::Vec3d a = grid.indexToWorld(lo.asVec3d()), b = grid.indexToWorld((lo + dim).asVec3d());
  out.box_min = {a.x(), a.y(), a.z()};
  out.box_max = {b.x(), b.y(), b.z()};
  return out;
}

// A make_value for make_df3: each task reads `grid` through an accessor of its
// own and maps each value by f.
template <typename GridT, typename F>
auto through_accessor(const GridT& grid, F f) {
  return [&grid, f] {
    return [a = grid.getConstAccessor(), f](const openvdb::Coord& ijk) mutable { return f(a.getValue(ijk)); };
  };
}

}  // namespace

std::filesystem::path write_povray_scene(const Manifest& m, const std::filesystem::path& scene_dir) {
  const std::filesystem::path dir = scene_dir / "povray";
  const bool emissive = m.render.validation;
  const int bits = m.render.df3_bits;
  // Surfaces draw unlit for validation and under tone shading (the tone layer
  // takes their colour as it is).
  const bool tone = m.render.style.tone;
  std::ostringstream pov;
  pov << "// POV-Ray 3.7 scene written by flowscene from manifest.json ('" << m.scene_name << "').\n"
      << "// Render from this folder: povray +Iscene.pov +Oout.png +W" << m.render.width << " +H" << m.render.height
      << " -D +A0.0 +AM1 +R" << pixel_grid_side(m.render.samples) << " -J File_Gamma=sRGB"
      << (m.render.transparent ? " +UA" : "") << "\n"
      << "#version 3.7;\n"
      << "global_settings { assumed_gamma 1.0 max_trace_level 16 ambient_light rgb 1 }\n"
      << "#include \"flowscene.inc\"\n\n";
  const CameraDesc& c = m.camera;
  if (c.aperture_radius > 0 && !c.orthographic) {
    // POV-Ray's aperture behaves as a lens of half its size in diameter (measured:
    // blur discs of A |1/F - 1/d| / 2 on the unit image plane), so aperture = 4 r.
    const Camera camera(c, m.render.width, m.render.height);
    // POV-Ray focuses on the plane normal to its `direction` at |focal_point -
    // location|; a shifted lens's direction leans off the view axis by theta, so
    // the point lies F / cos(theta) along it: the same distance at the picture's
    // centre as the reference's plane (which stays normal to the view; POV-Ray's
    // tilts by theta).
    const double W = m.render.width, H = m.render.height;
    const Vec3 centre = normalize(camera.image_plane_point(0.5 * W, 0.5 * H, 1.0) - c.position);
    pov << "#declare FS_Aperture = " << pov_number(4.0 * c.aperture_radius) << ";\n"
        << "#declare FS_FocalPoint = " << pov_vec(c.position + centre * (c.focus() / dot(centre, camera.forward()))) << ";\n"
        << "#declare FS_BlurSamples = " << std::clamp(4 * m.render.samples, 64, 256) << ";\n";
  }
  if (c.shift_x == 0 && c.shift_y == 0) {
    pov << (c.orthographic ? "FS_OrthoCamera(" : "FS_Camera(") << pov_vec(c.position) << ", " << pov_vec(c.look_at)
        << ", " << pov_vec(c.up) << ", " << (c.orthographic ? c.ortho_width : c.fov_deg) << ", "
        << double(m.render.width) / m.render.height << ")\n";
  } else {
    // A shifted lens: the camera's own vectors, the direction pointing at the
    // shifted picture's centre (POV-Ray's ray = direction + u right + v up).
    const Camera camera(c, m.render.width, m.render.height);
    const double W = m.render.width, H = m.render.height;
    const Point3 centre = camera.image_plane_point(0.5 * W, 0.5 * H, 1.0);
    const Vec3 right = camera.image_plane_point(W, 0.5 * H, 1.0) - camera.image_plane_point(0, 0.5 * H, 1.0);
    const Vec3 up = camera.image_plane_point(0.5 * W, 0, 1.0) - camera.image_plane_point(0.5 * W, H, 1.0);
    const Point3 location = c.orthographic ? camera.image_plane_point(0.5 * W, 0.5 * H, 0.0) : c.position;
    pov << "FS_CameraVectors(" << pov_vec(location) << ", " << pov_vec(centre - location) << ", " << pov_vec(right)
        << ", " << pov_vec(up) << ", " << (c.orthographic ? "true" : "false") << ")\n";
  }
  if (m.render.transparent)  // with +UA (Output_Alpha) the background is clear
    pov << "background { rgbt <" << m.render.background[0] << ", " << m.render.background[1] << ", "
        << m.render.background[2] << ", 1> }\n";
  else
    pov << "background { " << pov_rgb(m.render.background) << " }\n";
  if (!emissive)
    for (const auto& l : m.lights) {
      // A sun: a parallel light far away against its travel direction.
      Vec3 d = normalize(l.direction);
      Point3 at = m.bounds.center() - d * (1000.0 * (length(m.bounds.extent()) + 1.0));
      pov << "light_source { " << pov_vec(at) << " color "
          << pov_rgb(l.color[0] * l.intensity, l.color[1] * l.intensity, l.color[2] * l.intensity)
          << " parallel point_at " << pov_vec(m.bounds.center());
      if (l.soft_shadows()) {
        // Soft shadows: a disc of the light's angular diameter seen from the scene
        // (Blender's sun angle), 4 x 4 samples refined where shadows have edges.
        const double size = 2.0 * distance(at, m.bounds.center()) * std::tan(l.angle_deg * std::numbers::pi / 360.0);
        pov << " area_light <" << size << ", 0, 0>, <0, 0, " << size << ">, 4, 4 adaptive 1 circular orient";
      }
      pov << " }\n";
    }
  const SurfaceStyle& style = m.render.style;
  if (style.tone) {
    // The tone layer over the slope pattern S = 0.5 + asin(N.L) / pi: entries at
    // even S, where N.L = sin(pi (S - 1/2)) and w = (1 + N.L) / 2.
    pov << "#declare FS_Tone = texture { pigment { slope { " << pov_vec(style.light) << " } color_map {";
    for (int k = 0; k <= 32; ++k) {
      const double S = k / 32.0, w = 0.5 * (1 + std::sin(std::numbers::pi * (S - 0.5)));
      const double mk = std::min(0.999, style.alpha + (style.beta - style.alpha) * w);
      Rgb tone_colour;
      for (int i = 0; i < 3; ++i) tone_colour[i] = (w * style.warm[i] + (1 - w) * style.cool[i]) / (1 - mk);
      pov << (k % 2 ? " " : "\n  ") << "[" << pov_number(S) << " rgbt <" << pov_number(tone_colour[0]) << ", " << pov_number(tone_colour[1])
          << ", " << pov_number(tone_colour[2]) << ", " << pov_number(mk) << ">]";
    }
    pov << " } } finish { emission 1 ambient 0 diffuse 0 specular 0 } }\n";
  }
  if (style.silhouette) {
    // The outline layer over the aoi pattern v = 1 - angle / pi in [1/2, 1] on the
    // faces the eye sees: |N.E| = -cos(pi v), transmit s = |N.E|^p.
    pov << "#declare FS_Silhouette = texture { pigment { aoi color_map {";
    for (int k = 0; k <= 32; ++k) {
      const double v = 0.5 + 0.5 * k / 32.0;
      const double s_k = style.edge_weight(std::cos(std::numbers::pi * (1 - v)));
      pov << (k % 2 ? " " : "\n  ") << "[" << pov_number(v) << " rgbt <" << pov_number(style.silhouette_color[0]) << ", "
          << pov_number(style.silhouette_color[1]) << ", " << pov_number(style.silhouette_color[2]) << ", "
          << pov_number(s_k) << ">]";
    }
    pov << " } } finish { emission 1 ambient 0 diffuse 0 specular 0 } }\n";
  }
  pov << "\n";

  for (const auto& cd : m.curves) {
    std::string id = povray_identifier(cd.name);
    CurvesData data = read_curves_file(scene_dir / cd.file, cd.curves, cd.points);
    std::string inc = "curves_" + id + ".inc";
    write_file_atomic(dir / inc, curves_include(id, data));
    pov << "#include \"" << inc << "\"\n";
    if (cd.points > 0)
      pov << "FS_Tubes(FS_" << id << "_P, FS_" << id << "_R, FS_" << id << "_C, FS_" << id << "_Offsets, FS_" << id
          << "_NCurves, " << (cd.shading == Shading::emission || tone ? "true" : "false") << ")\n";
  }

  for (const auto& v : m.volumes) {
    openvdb::initialize();
    const std::string path = (scene_dir / v.file).string();
    const std::vector<openvdb::GridBase::Ptr> grids = read_grids_in_parallel(path, {v.grid, v.color_grid});
    const openvdb::FloatGrid::Ptr grid = openvdb::gridPtrCast<openvdb::FloatGrid>(grids[0]);
    const openvdb::Vec3SGrid::Ptr color = openvdb::gridPtrCast<openvdb::Vec3SGrid>(grids[1]);
    if (!grid) throw InputError(path, "grid '" + v.grid + "'", "not a float grid");
    if (!v.color_grid.empty() && !color) throw InputError(path, "grid '" + v.color_grid + "'", "not a Vec3 float grid");
    const std::string id = povray_identifier(v.name);
    // The df3 holds u, the value over the data's whole extent (background 0
    // included), not t: POV-Ray then interpolates values, as the other renderers
    // do, before the color_map clamps them to the range. Storing the clamped t
    // would dim every voxel next to one beyond the range (measured: 22 dB).
    double lo = std::min(v.value_min, 0.0), hi = std::max(v.value_max, 0.0);
    for (auto it = grid->cbeginValueOn(); it; ++it) lo = std::min(lo, double(*it)), hi = std::max(hi, double(*it));
    auto u_of_value = [&](double value) { return (value - lo) / (hi - lo); };
    const std::string df3_name = id + ".df3";
    Df3Volume df3 = make_df3(*grid, path, bits, through_accessor(*grid, u_of_value));
    write_file_atomic(dir / df3_name, df3.bytes);
    const double voxel = grid->voxelSize()[0];
    const double diagonal = length(df3.box_max - df3.box_min);
    const int samples = std::clamp(int(std::ceil(diagonal / (voxel * v.step_voxels))), 8, 4096);
    // The transfer table, entry for entry at the u of each t (POV-Ray interpolates
    // color_maps linearly too, and holds the end entries beyond them).
    std::ostringstream absorb, emit;
    absorb.precision(9), emit.precision(9);
    for (std::size_t i = 0; i < v.transfer.t.size(); ++i) {
      const double a = v.absorption * v.transfer.absorption[i];
      const Rgb& e = v.transfer.emission[i];
      const double u = u_of_value(v.value_min + v.transfer.t[i] * (v.value_max - v.value_min));
      absorb << " [" << u << " " << pov_rgb(a, a, a) << "]";
      emit << " [" << u << " "
           << pov_rgb(v.emission * e[0] * v.emission_color[0], v.emission * e[1] * v.emission_color[1],
                      v.emission * e[2] * v.emission_color[2])
           << "]";
    }
    pov << "#declare FS_" << id << "_Absorption = color_map {" << absorb.str() << " }\n";
    if (!color) {
      pov << "#declare FS_" << id << "_Emission = color_map {" << emit.str() << " }\n"
          << "FS_TransferVolume(\"" << df3_name << "\", " << pov_vec(df3.box_min) << ", " << pov_vec(df3.box_max)
          << ", FS_" << id << "_Absorption, FS_" << id << "_Emission, " << samples << ")\n";
      continue;
    }
    // Per-voxel colour: one df3 per channel holding A(t) * colour (both in [0, 1]).
    std::string channel_files[3];
    for (int k = 0; k < 3; ++k) {
      channel_files[k] = id + "_" + "rgb"[k] + ".df3";
      Df3Volume ch = make_df3(*grid, path, bits, [&] {
        return [&v, k, a = grid->getConstAccessor(), c = color->getConstAccessor()](const openvdb::Coord& ijk) mutable {
          return v.transfer.absorption_at(v.normalized(a.getValue(ijk))) * double(c.getValue(ijk)[k]);
        };
      });
      write_file_atomic(dir / channel_files[k], ch.bytes);
    }
    pov << "FS_ColorVolume(\"" << df3_name << "\", \"" << channel_files[0] << "\", \"" << channel_files[1] << "\", \""
        << channel_files[2] << "\", " << pov_vec(df3.box_min) << ", " << pov_vec(df3.box_max) << ", FS_" << id
        << "_Absorption, "
        << pov_rgb(v.emission * v.emission_color[0], v.emission * v.emission_color[1], v.emission * v.emission_color[2])
        << ", " << samples << ")\n";
  }

  // Trace volumes (seed 003): one df3 per grid over the alpha grid's active box,
  // the appearance texture, and FS_TraceVolume evaluating the manifest's formula
  // (scene/manifest.h, TraceVolumeDesc) with POV-Ray functions.
  for (const auto& tv : m.trace_volumes) {
    const std::string path = (scene_dir / tv.file).string();
    const std::vector<std::string> names = {tv.trace_id, tv.trace_param, tv.alpha, tv.trace_id2, tv.normal, tv.speed};
    const std::vector<openvdb::GridBase::Ptr> read = read_grids_in_parallel(path, names);
    std::map<std::string, openvdb::GridBase::Ptr> grids;
    for (std::size_t i = 0; i < names.size(); ++i)
      if (!names[i].empty()) grids[names[i]] = read[i];
    auto float_grid = [&](const std::string& name) {
      auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(grids.at(name));
      if (!g) throw InputError(path, "grid '" + name + "'", "not a float grid");
      return g;
    };
    const std::string id = povray_identifier(tv.name);
    const openvdb::FloatGrid::Ptr alpha = float_grid(tv.alpha), shape = float_grid(tv.trace_id);
    Df3Volume box;
    // Every df3 spans the box of trace_id (the lines and their shell), so one unit
    // cube maps them all.
    using Value = std::function<double(const openvdb::Coord&)>;
    auto write_channel = [&](const std::string& suffix, const std::function<Value()>& make_value) {
      box = make_df3(*shape, path, std::max(bits, 16), make_value);  // identifiers and parameters: 16 bits at least
      write_file_atomic(dir / (id + "_" + suffix + ".df3"), box.bytes);
      return "\"" + id + "_" + suffix + ".df3\"";
    };
    auto float_channel = [&](const std::string& grid, const std::string& suffix, double scale) {
      if (grid.empty()) return std::string("\"\"");
      const openvdb::FloatGrid::Ptr g = float_grid(grid);
      return write_channel(suffix, through_accessor(*g, [scale](float value) { return double(value) * scale; }));
    };
    const std::string f_id = float_channel(tv.trace_id, "trace_id", 1.0);
    const std::string f_param = float_channel(tv.trace_param, "trace_param", 1.0);
    const std::string f_alpha = float_channel(tv.alpha, "alpha", 1.0);
    const std::string f_id2 = float_channel(tv.trace_id2, "trace_id2", 1.0);
    const std::string f_speed = float_channel(tv.speed, "speed", 1.0 / tv.speed_max);
    std::string f_normal[3] = {"\"\"", "\"\"", "\"\""};
    if (!tv.normal.empty()) {
      auto normal = openvdb::gridPtrCast<openvdb::Vec3SGrid>(grids.at(tv.normal));
      if (!normal) throw InputError(path, "grid '" + tv.normal + "'", "not a Vec3 float grid");
      // POV-Ray's axes (x, z, y), each component stored as (n + 1) / 2.
      const int world_axis[3] = {0, 2, 1};
      for (int k = 0; k < 3; ++k)
        f_normal[k] = write_channel(std::string("normal_") + "xyz"[k],
                                    through_accessor(*normal, [axis = world_axis[k]](const openvdb::Vec3s& n) {
                                      return 0.5 * (double(n[axis]) + 1.0);
                                    }));
    }
    const double voxel = alpha->voxelSize()[0];
    const int samples = std::clamp(int(std::ceil(length(box.box_max - box.box_min) / (voxel * tv.step_voxels))), 8, 4096);
    pov << "#declare FS_" << id << "_Clip = array[" << std::max<std::size_t>(1, tv.clip_planes.size()) << "] {";
    for (std::size_t k = 0; k < std::max<std::size_t>(1, tv.clip_planes.size()); ++k) {
      // A world plane a x + b y + c z + d >= 0 in POV-Ray's axes: <a, c, b>, d.
      const std::array<double, 4> c4 = k < tv.clip_planes.size() ? tv.clip_planes[k] : std::array<double, 4>{0, 0, 0, 1};
      pov << (k ? ", " : " ") << "<" << pov_number(c4[0]) << ", " << pov_number(c4[2]) << ", " << pov_number(c4[1])
          << ", " << pov_number(c4[3]) << ">";
    }
    pov << " }\n";
    const Camera camera(c, m.render.width, m.render.height);
    pov << "FS_TraceVolume(" << f_id << ", " << f_param << ", " << f_alpha << ", " << f_id2 << ", " << f_normal[0]
        << ", " << f_normal[1] << ", " << f_normal[2] << ", " << f_speed << ",\n  \"../" << tv.appearance << "\", "
        << tv.slices << ", " << pov_number(tv.param_shift) << ", " << pov_vec(box.box_min) << ", "
        << pov_vec(box.box_max) << ", " << pov_number(tv.emission) << ", " << pov_number(tv.absorption) << ", "
        << samples << ",\n  " << int(tv.cue) << ", " << pov_vec(tv.light) << ", " << pov_number(tv.k_diffuse) << ", "
        << pov_rgb(tv.specular) << ", " << pov_number(tv.shininess) << ", " << pov_number(tv.silhouette_power) << ", "
        << pov_rgb(tv.silhouette_color) << ", " << pov_rgb(tv.warm) << ", " << pov_rgb(tv.cool) << ",\n  "
        << pov_number(tv.speed_low) << ", " << pov_number(tv.speed_high) << ", FS_" << id << "_Clip, "
        << tv.clip_planes.size() << ", " << pov_vec(c.position) << ", " << (c.orthographic ? "true" : "false") << ", "
        << pov_vec(camera.forward()) << ", " << pov_number(voxel) << ")\n";
  }

  // Isosurfaces: the grid as a df3 of u = (value - lo) / (hi - lo), and POV-Ray's
  // isosurface object where the trilinear u equals the level's u.
  for (const auto& iso : m.isosurfaces) {
    openvdb::initialize();
    const std::string path = (scene_dir / iso.file).string();
    const openvdb::FloatGrid::Ptr grid = openvdb::gridPtrCast<openvdb::FloatGrid>(read_grids_in_parallel(path, {iso.grid})[0]);
    if (!grid) throw InputError(path, "grid '" + iso.grid + "'", "not a float grid");
    double lo = grid->background(), hi = lo;
    for (auto it = grid->cbeginValueOn(); it; ++it) lo = std::min(lo, double(*it)), hi = std::max(hi, double(*it));
    if (!(hi > iso.level && lo < iso.level)) throw InputError(path, "grid '" + iso.grid + "'", "the level is outside the values");
    auto acc = grid->getConstAccessor();
    auto u_of = [&](double value) { return (value - lo) / (hi - lo); };
    auto u_at = [&](const openvdb::Coord& ijk) { return u_of(acc.getValue(ijk)); };
    const std::string id = povray_identifier(iso.name);
    const std::string df3_name = "isosurface_" + id + ".df3";
    const Df3Volume df3 = make_df3(*grid, path, std::max(bits, 16), through_accessor(*grid, u_of));  // the surface: 16 bits at least
    write_file_atomic(dir / df3_name, df3.bytes);
    // max_gradient bounds |grad u| in the isosurface's unit cube, where one voxel
    // along an axis is 1/n of it: each component of the trilinear gradient is a
    // blend of neighbour differences along its axis, so the largest such
    // difference per axis times that axis's n bounds it (with a margin: POV-Ray
    // misses parts of the surface where the bound is too low).
    openvdb::CoordBBox bbox = grid->evalActiveVoxelBoundingBox();
    bbox.expand(1);
    const openvdb::Coord lo_ijk = bbox.min(), dim = bbox.dim();
    double gmax[3] = {0, 0, 0};
    for (int k = 0; k < dim.z(); ++k)
      for (int j = 0; j < dim.y(); ++j)
        for (int i = 0; i < dim.x(); ++i) {
          const openvdb::Coord q = lo_ijk + openvdb::Coord(i, j, k);
          const double u = u_at(q);
          gmax[0] = std::max(gmax[0], std::fabs(u_at(q.offsetBy(1, 0, 0)) - u) * dim.x());
          gmax[1] = std::max(gmax[1], std::fabs(u_at(q.offsetBy(0, 1, 0)) - u) * dim.y());
          gmax[2] = std::max(gmax[2], std::fabs(u_at(q.offsetBy(0, 0, 1)) - u) * dim.z());
        }
    // POV-Ray's unit cube axes: x, then world z, then world y (make_df3).
    pov << "FS_Isosurface(\"" << df3_name << "\", " << pov_vec(df3.box_min) << ", " << pov_vec(df3.box_max) << ", <"
        << dim.x() << ", " << dim.z() << ", " << dim.y() << ">, " << pov_number((iso.level - lo) / (hi - lo)) << ", "
        << pov_number(1.1 * std::sqrt(gmax[0] * gmax[0] + gmax[1] * gmax[1] + gmax[2] * gmax[2]) + 1e-6) << ", " << pov_rgb(iso.color) << ", "
        << (iso.shading == Shading::emission || tone ? "true" : "false") << ", " << pov_number(iso.specular) << ", "
        << pov_number(iso.shininess) << ")\n";
  }

  for (const auto& md : m.meshes) {
    const std::string id = povray_identifier(md.name);
    const std::string inc = "mesh_" + id + ".inc";
    write_file_atomic(dir / inc,
                      mesh_include(id, md, read_mesh_file(scene_dir / md.file, md), md.shading == Shading::emission || tone,
                                   m.render.style));
    pov << "#include \"" << inc << "\"\nobject { FS_" << id << "_Mesh }\n";
  }
  for (const auto& gd : m.glyphs) {
    const std::string id = povray_identifier(gd.name);
    const std::string inc = "glyphs_" + id + ".inc";
    write_file_atomic(dir / inc, glyphs_include(id, gd, read_mesh_file(scene_dir / gd.shape.file, gd.shape),
                                                read_glyphs_file(scene_dir / gd.file, gd.instances),
                                                gd.shading == Shading::emission || tone));
    pov << "#include \"" << inc << "\"\n";
  }
  if (!m.overlays.empty()) {
    // Overlays lie on a plane just in front of the camera (the shared camera, which
    // FS_Camera and FS_OrthoCamera reproduce), covering their rect of the picture.
    const Camera camera(c, m.render.width, m.render.height);
    const double depth = 1e-3 * distance(c.look_at, c.position), W = m.render.width, H = m.render.height;
    for (const auto& o : m.overlays) {
      const Point3 bottom_left = camera.image_plane_point(o.rect[0] * W, o.rect[3] * H, depth);
      const Vec3 across = camera.image_plane_point(o.rect[2] * W, o.rect[3] * H, depth) - bottom_left;
      const Vec3 upward = camera.image_plane_point(o.rect[0] * W, o.rect[1] * H, depth) - bottom_left;
      pov << "FS_Overlay(\"../" << o.file << "\", " << pov_vec(across) << ", " << pov_vec(upward) << ", "
          << pov_vec(camera.forward() * (1e-3 * depth)) << ", " << pov_vec(bottom_left) << ")\n";
    }
  }

  write_file_atomic(dir / "flowscene.inc", povray_template_text);
  write_file_atomic(dir / "scene.pov", pov.str());
  return dir / "scene.pov";
}

}  // namespace flowscene
