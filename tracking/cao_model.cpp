#include "tracking/cao_model.h"

#include "core/number_parsing.h"

#include <Eigen/Geometry>

#include <fstream>
#include <sstream>

namespace clearview {
namespace {

/// Reads the .cao file's numbers line by line, skipping comments, keeping line numbers for errors.
class CaoReader {
 public:
  explicit CaoReader(const std::string& file) : file_(file), in_(file) {
    if (!in_) throw CaoModelError(file + ": cannot open the .cao model");
  }
  /// The next non-empty, non-comment line, split into tokens.
  std::vector<std::string> next(const char* expecting) {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_;
      const size_t hash = line.find('#');
      if (hash != std::string::npos) line.erase(hash);
      std::istringstream s(line);
      std::vector<std::string> tokens;
      std::string t;
      while (s >> t)
        tokens.push_back(t);
      if (!tokens.empty()) return tokens;
    }
    fail(std::string("unexpected end of file, expecting ") + expecting);
  }
  long integer(const std::string& token, const char* what) {
    long v = -1;
    if (!parseCount(token, v)) fail(std::string(what) + ": '" + token + "' is not a count or index");
    return v;
  }
  double number(const std::string& token) {
    double v = 0;
    if (!parseFiniteNumber(token, v)) fail("'" + token + "' is not a number");
    return v;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw CaoModelError(file_ + ":" + std::to_string(line_) + ": " + what);
  }

 private:
  std::string file_;
  std::ifstream in_;
  int line_ = 0;
};

}  // namespace

/// Points and faces a model may have: far more than a convex obstacle needs, and a bound on what a
/// corrupt count makes the reader allocate.
constexpr long kMaxCaoCount = 100000;

CaoModel loadCaoModel(const std::string& file) {
  CaoReader r(file);
  CaoModel m;
  m.file = file;
  auto header = r.next("the V1 header");
  if (header[0] != "V1") r.fail("expected the header V1, got '" + header[0] + "'");
  const long npoints = r.integer(r.next("the number of 3D points")[0], "number of 3D points");
  if (npoints < 4) r.fail("a solid needs at least 4 points, got " + std::to_string(npoints));
  if (npoints > kMaxCaoCount)
    r.fail("more than " + std::to_string(kMaxCaoCount) + " points: " + std::to_string(npoints));
  for (long i = 0; i < npoints; ++i) {
    const auto t = r.next("a 3D point");
    if (t.size() != 3) r.fail("a 3D point needs 3 coordinates (x y z), got " + std::to_string(t.size()));
    m.points.emplace_back(r.number(t[0]), r.number(t[1]), r.number(t[2]));
  }
  if (r.integer(r.next("the number of 3D lines")[0], "number of 3D lines") != 0)
    r.fail("3D lines are not supported (give faces from 3D points)");
  if (r.integer(r.next("the number of faces from 3D lines")[0], "number of faces from lines") != 0)
    r.fail("faces from 3D lines are not supported (give faces from 3D points)");
  const long nfaces = r.integer(r.next("the number of faces from 3D points")[0], "number of faces");
  if (nfaces < 4) r.fail("a solid needs at least 4 faces, got " + std::to_string(nfaces));
  if (nfaces > kMaxCaoCount)
    r.fail("more than " + std::to_string(kMaxCaoCount) + " faces: " + std::to_string(nfaces));
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : m.points)
    centre += p / static_cast<double>(m.points.size());
  for (long f = 0; f < nfaces; ++f) {
    const auto t = r.next("a face");
    const long n = r.integer(t[0], "face vertex count");
    if (n < 3 || static_cast<size_t>(n) != t.size() - 1)
      r.fail("a face is 'n i1 ... in' with n >= 3 indices, got '" + std::to_string(t.size() - 1) +
             "' after n = " + std::to_string(n));
    std::vector<int> face;
    for (long k = 1; k <= n; ++k) {
      const long idx = r.integer(t[k], "point index");
      if (idx >= npoints)
        r.fail("point index " + std::to_string(idx) + " beyond the " + std::to_string(npoints) + " points");
      face.push_back(static_cast<int>(idx));
    }
    const Eigen::Vector3d& a = m.points[face[0]];
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();
    for (size_t k = 1; k + 1 < face.size(); ++k)
      normal += (m.points[face[k]] - a).cross(m.points[face[k + 1]] - a);
    if (normal.norm() < 1e-12) r.fail("degenerate face (zero area)");
    normal.normalize();
    if (normal.dot(a - centre) < 0) normal = -normal;  // outward, whatever the winding
    for (int idx : face)
      if (std::abs(normal.dot(m.points[idx] - a)) > 1e-6) r.fail("face is not planar");
    m.faces.push_back(face);
    m.normals.push_back(normal);
  }
  // Convex: every point on the inner side of every face plane.
  for (size_t f = 0; f < m.faces.size(); ++f)
    for (const auto& p : m.points)
      if (m.normals[f].dot(p - m.points[m.faces[f][0]]) > 1e-6)
        throw CaoModelError(file + ": the model is not convex (a point lies outside face " +
                            std::to_string(f + 1) + ")");
  // A solid: a volume (divergence theorem over the faces, fan triangles from each face's first vertex) that
  // is not negligible against its extent (a flat model would "occlude" through its zero thickness).
  double volume = 0;
  Eigen::Vector3d lo = m.points[0], hi = m.points[0];
  for (const auto& p : m.points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  for (size_t f = 0; f < m.faces.size(); ++f) {
    const auto& face = m.faces[f];
    for (size_t k = 1; k + 1 < face.size(); ++k)
      volume += (m.points[face[0]] - centre)
                    .dot((m.points[face[k]] - centre).cross(m.points[face[k + 1]] - centre)) /
                6.0;
  }
  const double extent = (hi - lo).norm();
  if (!(std::abs(volume) > 1e-6 * extent * extent * extent))
    throw CaoModelError(file + ": the model has no volume (" + std::to_string(std::abs(volume)) +
                        " for an extent of " + std::to_string(extent) + "): not a solid");
  for (int k = 0; k < 2; ++k) {
    const long extra =
        r.integer(r.next(k == 0 ? "the number of cylinders" : "the number of circles")[0], "count");
    if (extra != 0) r.fail(k == 0 ? "cylinders are not supported" : "circles are not supported");
  }
  return m;
}

}  // namespace clearview

namespace clearview {

void writeCaoModel(const CaoModel& m, const std::string& file) {
  std::ofstream out(file);
  if (!out) throw CaoModelError(file + ": cannot write the .cao model");
  out.precision(17);
  out << "V1\n# written by clearview from " << m.file << "\n" << m.points.size() << "\n";
  for (const Eigen::Vector3d& p : m.points)
    out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  out << "0\n0\n" << m.faces.size() << '\n';
  for (const auto& f : m.faces) {
    out << f.size();
    for (int i : f)
      out << ' ' << i;
    out << '\n';
  }
  out << "0\n0\n";
  if (!out) throw CaoModelError(file + ": cannot write the .cao model");
}

}  // namespace clearview
