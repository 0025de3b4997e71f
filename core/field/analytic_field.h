// A field given by a formula, evaluated in double with no grid: for measuring
// integrators against exact answers (flowscene accuracy, tests).
#pragma once

#include "field/field.h"

#include <functional>
#include <string>

namespace flowscene {

class AnalyticField final : public Field {
 public:
  // f: the vector at a point; box: the domain; cell: the length used for steps in
  // cell units (world units).
  AnalyticField(std::function<Vec3(Point3)> f, Bounds3 box, double cell, std::string name = "analytic")
      : f_(std::move(f)), box_(box), cell_(cell), name_(std::move(name)) {}

  Sample sample(Point3 p) const override {
    if (!box_.contains(p)) return {{}, SampleStatus::outside};
    Vec3 v = f_(p);
    return {v, is_finite(v) ? SampleStatus::ok : SampleStatus::invalid};
  }
  Bounds3 bounds() const override { return box_; }
  double cell_size(Point3) const override { return cell_; }
  GridKind kind() const override { return GridKind::analytic; }
  std::string describe() const override { return name_ + " (analytic)"; }

 private:
  std::function<Vec3(Point3)> f_;
  Bounds3 box_;
  double cell_;
  std::string name_;
};

}  // namespace flowscene
