#include "field/builtin_fields.h"

#include "io/reader_support.h"
#include "util/errors.h"
#include "util/parse_number.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <numbers>

namespace flowscene {

std::array<float, 3> tornado_velocity(float x, float y, float z, float t) {
  // Crawfis's tornado, as given in the foundation issue; float arithmetic throughout
  // so that grid nodes reproduce the published formula to 1e-6.
  float xc = 0.5f + 0.1f * std::sin(0.04f * t + 10.0f * z);
  float yc = 0.5f + 0.1f * std::cos(0.03f * t + 3.0f * z);
  float r = 0.1f + 0.4f * z * z + 0.1f * z * std::sin(8.0f * z);
  float r2 = 0.2f + 0.1f * z;
  float dx = x - xc, dy = y - yc;
  float d = std::sqrt(dx * dx + dy * dy);
  float s = std::fabs(r - d);
  s = (s > r2) ? 0.8f - s : 1.0f;
  float z0 = std::max(0.0f, 0.1f * (0.1f - d * z));
  float e = std::sqrt(d * d + z0 * z0);
  s = (r + r2 - e) * s / (e + 1e-11f) / (1.0f + z);
  return {s * dy + 0.1f * dx, -s * dx + 0.1f * dy, s * z0};
}

Vec3 rotation_velocity(Point3 p) { return {-(p.y - 0.5), p.x - 0.5, 0.0}; }

Vec3 abc_velocity(Point3 p) {
  const double A = std::sqrt(3.0), B = std::sqrt(2.0), C = 1.0;
  return {A * std::sin(p.z) + C * std::cos(p.y), B * std::sin(p.x) + A * std::cos(p.z),
          C * std::sin(p.y) + B * std::cos(p.x)};
}

const std::vector<BuiltinInfo>& builtin_fields() {
  static const std::vector<BuiltinInfo> list = {
      {"tornado", "Crawfis's tornado on [0,1]^3", {"res", "time"}},
      {"rotation", "rigid rotation about z through (0.5,0.5), on [0,1]^3", {"res"}},
      {"abc", "Arnold-Beltrami-Childress flow (A=sqrt3, B=sqrt2, C=1) on [0,2pi]^3", {"res"}},
  };
  return list;
}

namespace {

const BuiltinInfo* find_builtin(const std::string& name) {
  for (const auto& b : builtin_fields())
    if (b.name == name) return &b;
  return nullptr;
}

std::string builtin_names() {
  std::string s;
  for (const auto& b : builtin_fields()) s += (s.empty() ? "" : ", ") + b.name;
  return s;
}

}  // namespace

BuiltinRequest check_builtin_field(const std::string& name, const std::map<std::string, std::string>& options) {
  const BuiltinInfo* info = find_builtin(name);
  if (!info) throw UsageError("unknown built-in field 'builtin:" + name + "' (known: " + builtin_names() + ")");
  for (const auto& [key, value] : options) {
    bool known = false;
    for (const auto& o : info->options) known = known || o == key;
    if (!known) throw UsageError("builtin:" + name + ": unknown option '" + key + "'");
  }
  auto option = [&](const char* key, double fallback) {
    auto it = options.find(key);
    return it == options.end() ? fallback : parse_double(it->second, std::string("builtin:") + name + " option " + key);
  };
  double res_d = option("res", 64);
  if (res_d != std::floor(res_d) || res_d < 2 || res_d > 1024)
    throw UsageError("builtin:" + name + ": res must be an integer in [2, 1024], got " + options.at("res"));  // (as written)
  const int res = int(res_d);
  // The grid's float vectors, before any is allocated.
  if (const std::string shortfall = io::memory_shortfall(12.0 * res_d * res_d * res_d); !shortfall.empty())
    throw UsageError("builtin:" + name + ": res=" + std::to_string(res) + " needs " + shortfall);
  return {res, float(option("time", 0))};
}

UniformGrid make_builtin_field(const std::string& name, const std::map<std::string, std::string>& options) {
  const auto [res, time] = check_builtin_field(name, options);
  const double extent = name == "abc" ? 2.0 * std::numbers::pi : 1.0;
  const double h = extent / (res - 1);
  UniformGrid grid({res, res, res}, {0, 0, 0}, {h, h, h});
  const bool tornado = name == "tornado", rotation = name == "rotation";
  // Nodes are independent: slices in parallel (the 256^3 tornado took 0.6-1.0 s
  // on one core), each node written by one task, so any thread count gives the
  // same grid.
  tbb::parallel_for(0, res, [&](int k) {
    for (int j = 0; j < res; ++j)
      for (int i = 0; i < res; ++i) {
        if (tornado) {
          // x = i/(res-1) in float, as the formula's reference evaluation does.
          float x = float(i) / float(res - 1), y = float(j) / float(res - 1), z = float(k) / float(res - 1);
          grid.set_node(i, j, k, tornado_velocity(x, y, z, time));
        } else {
          Point3 p = grid.node_position(i, j, k);
          Vec3 v = rotation ? rotation_velocity(p) : abc_velocity(p);
          grid.set_node(i, j, k, {float(v.x), float(v.y), float(v.z)});
        }
      }
  });
  return grid;
}

}  // namespace flowscene
