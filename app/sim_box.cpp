#include "app/scenario.h"

#include <algorithm>
#include <cmath>

namespace clearview::app {

CaoModel SimBox::scaledModel() const {
  CaoModel m = *model;
  for (Eigen::Vector3d& p : m.points)
    p = size.cwiseProduct(p);
  for (Eigen::Vector3d& n : m.normals)
    n = n.cwiseQuotient(size).normalized();
  return m;
}

Eigen::Vector3d SimBox::centreAt(double t) const {
  const double moving = std::clamp(t, move_start, move_stop) - move_start;
  return position + velocity * std::max(0.0, moving);
}

Eigen::Vector3d SimBox::velocityAt(double t) const {
  return t >= move_start && t < move_stop ? velocity : Eigen::Vector3d::Zero();
}

std::vector<Eigen::Vector3d> SimBox::verticesAt(double t) const {
  std::vector<Eigen::Vector3d> out;
  verticesAt(t, out);
  return out;
}

void SimBox::verticesAt(double t, std::vector<Eigen::Vector3d>& out) const {
  out.clear();
  for (const auto& v : model->points)
    out.push_back(toBase(v, t));
}

int SimBox::topFace() const {
  int best = 0;
  for (size_t f = 1; f < model->faces.size(); ++f)
    if (model->normals[f].z() > model->normals[best].z()) best = static_cast<int>(f);
  return best;
}

std::vector<Eigen::Vector3d> SimBox::topFaceAt(double t) const {
  std::vector<Eigen::Vector3d> out;
  topFaceAt(t, out);
  return out;
}

void SimBox::topFaceAt(double t, std::vector<Eigen::Vector3d>& out) const {
  out.clear();
  for (int i : model->faces[topFace()])
    out.push_back(toBase(model->points[i], t));
}

Eigen::Vector3d SimBox::topCentreAt(double t) const {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  const std::vector<int>& face = model->faces[topFace()];
  for (int i : face)
    c += toBase(model->points[i], t) / static_cast<double>(face.size());
  return c;
}

bool SimBox::clip(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t, double clearance, double& s0,
                  double& s1) const {
  // Cyrus-Beck: keep the part of a + s (b - a), s in [0, 1], inside every face plane (moved outwards by
  // `clearance`). A scaled model's plane normals transform with the inverse scale.
  const Eigen::Vector3d d = b - a;
  s0 = 0.0;
  s1 = 1.0;
  for (size_t f = 0; f < model->faces.size(); ++f) {
    const Eigen::Vector3d n = model->normals[f].cwiseQuotient(size);
    const Eigen::Vector3d p = toBase(model->points[model->faces[f][0]], t);
    const double num = n.dot(a - p) - clearance * n.norm(), den = n.dot(d);  // inside: num + s den <= 0
    if (std::abs(den) < 1e-15) {
      if (num > 0) return false;
      continue;
    }
    const double s = -num / den;
    if (den > 0)
      s1 = std::min(s1, s);
    else
      s0 = std::max(s0, s);
    if (s0 > s1) return false;
  }
  return true;
}

bool SimBox::blocks(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t) const {
  double s0, s1;
  return clip(a, b, t, 0.0, s0, s1) && s0 < 1.0 - 1e-9;
}

bool SimBox::passesWithin(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t,
                          double clearance) const {
  double s0, s1;
  return clip(a, b, t, clearance, s0, s1);
}

bool SimBox::overlaps(const SimBox& other, double t, double clearance) const {
  // Separating axes of two convex solids, enough for the boxes of the scenarios: every face normal of either.
  return overlap(*this, verticesAt(t), other, other.verticesAt(t), clearance);
}

bool SimBox::overlap(const SimBox& a, const std::vector<Eigen::Vector3d>& a_vertices, const SimBox& b,
                     const std::vector<Eigen::Vector3d>& b_vertices, double clearance) {
  auto separated = [&](const SimBox& owner, const std::vector<Eigen::Vector3d>& own,
                       const std::vector<Eigen::Vector3d>& others) {
    for (size_t f = 0; f < owner.model->faces.size(); ++f) {
      const Eigen::Vector3d n = owner.model->normals[f].cwiseQuotient(owner.size).normalized();
      double own_max = -INFINITY, other_min = INFINITY;
      for (const auto& v : own)
        own_max = std::max(own_max, n.dot(v));
      for (const auto& v : others)
        other_min = std::min(other_min, n.dot(v));
      if (other_min > own_max + clearance) return true;
    }
    return false;
  };
  return !separated(a, a_vertices, b_vertices) && !separated(b, b_vertices, a_vertices);
}

}  // namespace clearview::app
