#pragma once
/// \file occlusion_geometry.h
/// The image-space geometry of the occlusion constraint (paper Section III-A): the occluder's projected
/// convex hull, depth clipping of its edges, and criterion (7) on a segment with its derivatives.

#include "core/camera_intrinsics.h"
#include "core/observation.h"
#include "robots/dual_arm_model.h"
#include "servo/feature_motion.h"

#include <algorithm>
#include <array>

namespace clearview {

struct SpaceMotion;  // servo/image_point.h

/// The parameter s in [lo, hi] of the point a + s (b - a) nearest to p (lo for a degenerate segment).
inline double nearestOnSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                               double lo = 0.0, double hi = 1.0) {
  const Eigen::Vector2d e = b - a;
  const double len2 = e.squaredNorm();
  return len2 > 0 ? std::clamp((p - a).dot(e) / len2, lo, hi) : lo;
}

/// The distance from p to the part [lo, hi] of the segment a-b.
inline double distanceToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                double lo = 0.0, double hi = 1.0) {
  return (a + nearestOnSegment(p, a, b, lo, hi) * (b - a) - p).norm();
}

/// The coefficients of eqs. (8)-(9): \f$ |p_t - p_s|^2 = \alpha s^2 + \beta s + \gamma \f$ and
/// \f$ -t_b (p_t - p_s)^T(\dot p_s - \dot p_t) = \alpha' s^2 + \beta' s + \gamma' \f$.
struct ParabolaCoefficients {
  double alpha = 0, beta = 0, gamma = 0;
  double alpha_v = 0, beta_v = 0, gamma_v = 0;  ///< the primed coefficients
  double value(double s) const { return (alpha + alpha_v) * s * s + (beta + beta_v) * s + (gamma + gamma_v); }
};

ParabolaCoefficients parabolaCoefficients(const Eigen::Vector2d& pa, const Eigen::Vector2d& pb,
                                          const Eigen::Vector2d& pt, const Eigen::Vector2d& va,
                                          const Eigen::Vector2d& vb, const Eigen::Vector2d& vt, double t_b);

/// \f$ \bar s \f$: the minimiser of eq. (10) over [lo, hi] ⊂ [0, 1]. If \f$ \alpha+\alpha' > 0 \f$ the
/// parabola is convex and \f$ \bar s \f$ is its vertex clamped to the interval; otherwise (concave or
/// linear, \f$ \alpha+\alpha' \le 0 \f$) the minimum is at an end, the smaller of the two.
double parabolaMinimiser(const ParabolaCoefficients& c, double lo, double hi);

/// Depth rule: the part of image segment (p_a, p_b), parametrised by s in [0, 1], whose 3D counterpart on
/// (P_a, P_b) (camera frame) is closer to the camera than depth z. Returns false when no part is; otherwise
/// sets [lo, hi]. The 3D point at parameter sigma, where the depth equals z, is projected to find its image
/// parameter s (perspective preserves lines, not ratios).
bool clipByDepth(const Eigen::Vector3d& Pa, const Eigen::Vector3d& Pb, double z, double& lo, double& hi);

/// The part of the robust criterion that depends on n = |d| alone, and its derivative in n.
struct DistanceTerm {
  double value = 0.0, slope = 0.0;
};

/// Criterion (7) on a segment, in the robust form of eq. (17) (nominal when both bounds are 0), with
/// d(s) = p_s - p_t:
/// \f[ F_r(s) = \phi(|d|) + t_b d^T\dot d - t_b\rho_p|\dot d|, \quad
///     \phi(n) = (n - \rho_p)^2 - t_b\rho_v(n + \rho_p) \ (n \ge n^*), \quad
///     \phi(n^*) - (n^* - n)^2 \ (n < n^*), \quad n^* = \rho_p + t_b\rho_v/2 \f]
/// a lower bound of \f$ |d+\Delta_p|^2 + t_b (d+\Delta_p)^T(\dot d+\Delta_{\dot p}) \f$ over every
/// \f$ |\Delta_p| \le \rho_p, |\Delta_{\dot p}| \le \rho_v \f$ that rises with |d| everywhere
/// (docs/occlusion-constraint.md derives it).
struct SegmentCriterion {
  const PointMotion* a = nullptr;
  const PointMotion* b = nullptr;
  const PointMotion* t = nullptr;  ///< the protected point
  double t_b = 0.3;                ///< braking time, s
  double rho_p = 0.0;              ///< position uncertainty bound, px
  double rho_v = 0.0;              ///< velocity uncertainty bound, px/s

  Eigen::Vector2d d(double s) const { return (a->value - t->value) + s * (b->value - a->value); }
  Eigen::Vector2d dRate(double s) const { return (a->rate - t->rate) + s * (b->rate - a->rate); }
  double value(double s) const;
  /// phi(n) and phi'(n) (see above).
  DistanceTerm distanceTerm(double n) const;
  /// n*, where the distance term is least as derived and below which it is mirrored.
  double knee() const { return rho_p + 0.5 * t_b * rho_v; }
  /// The minimiser of value() over [lo, hi]: the parabola rule when nominal, a grid plus golden-section
  /// search when robust (F_r is no parabola).
  double minimiser(double lo, double hi) const;
  /// The acceleration-level row at fixed s (Grönwall, rate delta): \f$ E\ddot q \ge g \f$ means
  /// \f$ \dot F_r + \delta F_r \ge 0 \f$; also returns F_r(s). At a minimiser the envelope theorem makes the
  /// fixed-s derivative the derivative of the minimum.
  double row(double s, double delta, Eigen::Matrix<double, 1, kDof>& E, double& g) const;
};

/// The near plane of the occluders' projections (m): vertices nearer than it are replaced by the crossings
/// of their edges with it.
inline constexpr double kOccluderNearPlane = 0.05;

/// The occluder as seen by the camera: the image points of its vertices (and of the near-plane crossings of
/// vertex-to-vertex segments, when part of it is behind the camera), their convex hull, area and centroid.
class OccluderProjection {
 public:
  struct Point {
    Eigen::Vector3d cP;  ///< in the camera frame
    PointMotion motion;  ///< image point and kinematics
    ScalarMotion depth;  ///< cP.z with its kinematics (constant for a near-plane crossing)
  };

  /// Recomputes from the occluder's vertices in the base frame and its known linear velocity and
  /// acceleration (zero when unknown). Vertices closer than z_near (m) are not projected; where a segment
  /// from a vertex in front to one behind crosses z_near, the crossing moves as nearPlaneCrossingMotion()
  /// says.
  void update(const DualArmModel& model, const CameraIntrinsics& camera, const Eigen::Vector3d* b_vertices,
              int count, const Eigen::Vector3d& b_velocity = Eigen::Vector3d::Zero(),
              const Eigen::Vector3d& b_acceleration = Eigen::Vector3d::Zero(),
              double z_near = kOccluderNearPlane);

  /// The same with the points' pixels only, their motions left zero: for a referee that asks where the
  /// hull is and what it hides (the run's ground truth), not how it moves.
  void updatePositions(const DualArmModel& model, const CameraIntrinsics& camera,
                       const Eigen::Vector3d* b_vertices, int count, double z_near = kOccluderNearPlane);

  /// The same from measured image points (px) with their depths (m): what tracking delivers. Points with
  /// depth below z_near are left out.
  void updateFromImage(const DualArmModel& model, const CameraIntrinsics& camera, const Eigen::Vector2d* uv,
                       const double* depth, int count,
                       const Eigen::Vector3d& b_velocity = Eigen::Vector3d::Zero(),
                       const Eigen::Vector3d& b_acceleration = Eigen::Vector3d::Zero(),
                       double z_near = kOccluderNearPlane);

  /// The same from camera-frame points with their image motions and their depths' motions already known
  /// (a tool-arm link's box: servo/link_occluders.h; both read only for vertices in front of z_near). Where
  /// part of it is behind z_near, each near-plane crossing moves as nearPlaneCrossingMotion() says, from the
  /// ends' motions in space (`space`, one per vertex; may be null only when every vertex is in front of
  /// z_near, else std::logic_error).
  void updateFromMotions(const CameraIntrinsics& camera, const Eigen::Vector3d* cP,
                         const PointMotion* motions, const ScalarMotion* depths, const SpaceMotion* space,
                         int count, double z_near = kOccluderNearPlane);

  int hullSize() const { return hull_size_; }
  const Point& hullPoint(int i) const { return points_[hull_[i]]; }
  /// Every projected point (the hull's and the others), in input order.
  int pointCount() const { return count_; }
  const Point& point(int i) const { return points_[i]; }
  /// Which projected point hull vertex i is: the index of the input vertex (among those in front of the near
  /// plane, in input order), stable from tick to tick while the hull's starting vertex may change.
  int hullIndex(int i) const { return hull_[i]; }
  /// Smallest and largest depth of the vertices in front of the camera.
  double minDepth() const { return min_depth_; }
  /// Some of it lies within the default near plane (kOccluderNearPlane, the one the controller projects
  /// with): its outline there is the plane's crossings, whose motion is approximate (a crossing's depth is
  /// z_near up to rounding).
  bool cutByNearPlane() const { return min_depth_ <= kOccluderNearPlane * (1 + 1e-9); }
  double maxDepth() const { return max_depth_; }
  /// Is p inside the hull or on its boundary (within 1e-6 px)? Also gives the signed distance to the
  /// boundary (negative inside, px).
  bool contains(const Eigen::Vector2d& p, double* signed_distance = nullptr) const;
  /// Depth (m) at which the ray from the camera through normalised image point xy = (x/z, y/z) first meets
  /// the convex solid spanned by the points, +inf when it misses. Ray cast without faces: every triangle of
  /// three points lies inside the convex solid, and its front surface is made of such triangles, so the
  /// nearest ray-triangle hit over all triangles is the entry point (O(n^3): 560 triangles for 16 points).
  double frontDepth(const Eigen::Vector2d& xy) const;
  /// Is the point (camera frame) hidden: does the solid lie on the segment from the camera to it? `slack`
  /// (m) keeps a point on the front surface visible.
  bool hides(const Eigen::Vector3d& cP, double slack = 1e-4) const {
    return cP.z() > min_depth_ && frontDepth(cP.head<2>() / cP.z()) < cP.z() - slack;
  }
  /// The distance (px) from p to the hull's bounding box, 0 inside it: a lower bound of its distance to the
  /// hull (pathClearance() skips the samples farther than the clearance it has).
  double boxDistance(const Eigen::Vector2d& p) const {
    return (p - p.cwiseMax(box_min_).cwiseMin(box_max_)).norm();
  }
  /// Area and centroid of the hull (image moments) with their kinematics, computed on the first request
  /// after an update: only the occluder S_O regulates needs them whole (docs/decisions.md, "The hull's
  /// moments on first request").
  const ScalarMotion& area() const {
    if (!moments_ready_) computeMoments();
    return area_;
  }
  const PointMotion& centroid() const {
    if (!moments_ready_) computeMoments();
    return centroid_;
  }

 private:
  void begin();
  void add(const DualArmModel& model, const CameraIntrinsics& camera, const Eigen::Vector3d& cP,
           const Eigen::Vector3d& b_velocity, const Eigen::Vector3d& b_acceleration);
  void finish();
  void addWithMotion(const Eigen::Vector3d& cP, const PointMotion& motion, const ScalarMotion& depth);
  /// A near-plane crossing (its depth is z_near for good).
  void addCrossing(const Eigen::Vector3d& cP, const PointMotion& motion);
  void computeMoments() const;
  /// The vertices in the camera frame (refusing more than kMaxOccluderVertices).
  static void toCamera(const DualArmModel& model, const Eigen::Vector3d* b_vertices, int count,
                       std::array<Eigen::Vector3d, kMaxOccluderVertices>& cV);
  /// Calls visit(P, i, -1) for every vertex i in front of z_near and visit(P, i, j) for every crossing of
  /// the near plane by the segment from such a vertex i to a vertex j behind it (P camera frame).
  template <class Visit>
  static void forEachVisiblePoint(const Eigen::Vector3d* cV, int count, double z_near, Visit visit);

  std::array<Point, kMaxProjectedOccluderPoints> points_;  // (the largest member: ~36 kB)
  std::array<Eigen::Vector2d, kMaxProjectedOccluderPoints> pixels_;
  std::array<int, kMaxProjectedOccluderPoints + 1> hull_{};
  std::array<int, kMaxProjectedOccluderPoints> scratch_{};
  int count_ = 0, hull_size_ = 0;
  double min_depth_ = 0, max_depth_ = 0;
  Eigen::Vector2d box_min_ = Eigen::Vector2d::Zero(), box_max_ = Eigen::Vector2d::Zero();
  // The moments' cache (area(), centroid()): filled on demand, emptied by every update.
  mutable std::array<PointMotion, kMaxProjectedOccluderPoints> hull_motions_;
  mutable ScalarMotion area_;
  mutable PointMotion centroid_;
  mutable bool moments_ready_ = false;
};

/// The image point where the segment from a (in front of z_near) to b (behind it) crosses the plane at depth
/// z_near (camera frame), with its exact kinematics: the crossing slides along the segment as the ends move
/// (its depth stays z_near), so it moves neither as a or b does nor as the segment's material point there.
/// `ma`, `mb`: the ends' motions in the camera frame (cameraFrameMotion()).
PointMotion nearPlaneCrossingMotion(const CameraIntrinsics& camera, const Eigen::Vector3d& a,
                                    const SpaceMotion& ma, const Eigen::Vector3d& b, const SpaceMotion& mb,
                                    double z_near);

/// Is p inside the counter-clockwise convex polygon (or on its boundary, within 1e-6 px)? Also gives the
/// signed distance to the boundary (negative inside, px; +inf for fewer than 3 vertices).
bool polygonContains(const PointMotion* const* vertices, int count, const Eigen::Vector2d& p,
                     double* signed_distance = nullptr);

/// The image motion of the point where segment a -> b (a nearer than the plane, b farther) reaches the
/// plane at depth z, from the ends' image motions and depths and the plane's depth, all moving: the
/// crossing slides along the segment as they change (when the camera is a few centimetres from a link,
/// faster than the ends move; a crossing held at a fixed parameter let a wrist's cut run over the TCP past
/// its rows). Exact: the crossing's image point is p_a + s (p_b - p_a) with
/// s = b_z (z - a_z) / (z (b_z - a_z)).
PointMotion cutCrossingMotion(const PointMotion& a, const ScalarMotion& a_depth, const PointMotion& b,
                              const ScalarMotion& b_depth, const ScalarMotion& z);

/// The part of an occluder's solid closer to the camera than a depth z, projected: the convex hull of the
/// vertices closer than z and of the points where the segments from those to the farther ones reach depth z
/// (every edge of the solid is such a segment, and every such segment lies inside the convex solid, so the
/// hull is the exact outline of the cut solid). A point at depth z is hidden exactly when it lies inside
/// this outline. The paper's depth rule clips only the occluder's own outline: when the camera comes close
/// and a point lies within the occluder's depth range, the cut's face at depth z bounds the hidden region
/// where no clipped outline edge is, and a point could be carried into it past every row (measured on the
/// cluttered-table family). With `exact_motion` each crossing point moves as the crossing does
/// (cutCrossingMotion: along its segment as the ends' depths and the plane's depth z, the protected
/// point's, change); without, as the point of its image segment at a fixed parameter (the depth rule's own
/// approximation, the default: docs/occlusion-constraint.md). No allocation.
class OccluderCut {
 public:
  /// Builds the cut of `occluder` at depth z (with its kinematics); false (and empty) when the occluder has
  /// more projected points than kMaxOccluderVertices (part of it behind the near plane), or none is closer
  /// than z.
  bool build(const OccluderProjection& occluder, const ScalarMotion& z, bool exact_motion);
  int hullSize() const { return hull_size_; }
  const PointMotion& hullMotion(int i) const { return motions_[hull_[i]]; }

 private:
  static constexpr int kMaxPoints = maxProjectedPoints(kMaxOccluderVertices);
  std::array<PointMotion, kMaxPoints> motions_;
  std::array<Eigen::Vector2d, kMaxPoints> pixels_;
  std::array<int, kMaxPoints + 1> hull_{};
  std::array<int, kMaxPoints> scratch_{};
  int hull_size_ = 0;
};

}  // namespace clearview
