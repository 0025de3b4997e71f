#include "shape/ribbon.h"

#include "field/derived_quantities.h"
#include "shape/thick_line.h"

#include <tbb/parallel_for.h>

#include <cmath>

namespace flowscene {

Ribbons make_stream_ribbons(const Field& field, const CurveSet& curves, const std::vector<Rgb>& colors,
                            const RibbonParams& params) {
  Ribbons out;
  out.angle.assign(curves.points(), 0.0);
  // The twist rate (omega . t) / (2 |v|) at each point, 0 where it cannot be had.
  std::vector<double> rate(curves.points(), 0.0);
  std::vector<CurveFrames> frames(curves.curves());
  tbb::parallel_for(std::size_t(0), curves.curves(), [&](std::size_t c) {
    if (curves.end(c) - curves.begin(c) < 2) return;
    frames[c] = rotation_minimizing_frames(curves, c);
    if (!params.twist) return;
    for (std::size_t k = curves.begin(c); k < curves.end(c); ++k) {
      const Sample s = field.sample(curves.positions[k]);
      const auto J = velocity_gradient(field, curves.positions[k]);
      const double speed = s.status == SampleStatus::ok ? length(s.v) : 0.0;
      if (!J || !(speed > 0)) continue;
      const double r = dot(vorticity(*J), frames[c].tangent[k - curves.begin(c)]) / (2 * speed);
      if (std::isfinite(r)) rate[k] = r;
    }
  });
  // Vertices 2k and 2k + 1 are point k's two edges; the mesh is assembled in curve
  // order, so it does not depend on the threads.
  TriangleMesh& mesh = out.mesh;
  mesh.face_colors = false;
  const double half = 0.5 * params.width;
  for (std::size_t c = 0; c < curves.curves(); ++c) {
    const std::size_t b = curves.begin(c), e = curves.end(c);
    if (e - b < 2) continue;
    double theta = 0;
    for (std::size_t k = b; k < e; ++k) {
      if (k > b) {
        const double ds = std::fabs(curves.arc_length[k] - curves.arc_length[k - 1]);
        theta += 0.5 * (rate[k - 1] + rate[k]) * ds;
      }
      out.angle[k] = theta;
      const std::size_t f = k - b;
      const Vec3 across = frames[c].u[f] * std::cos(theta) + frames[c].v[f] * std::sin(theta);
      const auto first = std::uint32_t(mesh.positions.size());
      mesh.positions.push_back(curves.positions[k] - across * half);
      mesh.positions.push_back(curves.positions[k] + across * half);
      mesh.colors.push_back(colors[k]);
      mesh.colors.push_back(colors[k]);
      if (k > b) {
        mesh.triangles.push_back({first - 2, first - 1, first});
        mesh.triangles.push_back({first - 1, first + 1, first});
      }
    }
  }
  return out;
}

}  // namespace flowscene
