#include "servo/convex_hull.h"

#include <algorithm>

namespace clearview {
namespace {

double turn(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

}  // namespace

int convexHull(const Eigen::Vector2d* p, int n, int* hull, int* order) {
  if (n <= 0) return 0;
  for (int i = 0; i < n; ++i)
    order[i] = i;
  std::sort(order, order + n, [&](int a, int b) {
    return p[a].x() < p[b].x() || (p[a].x() == p[b].x() && p[a].y() < p[b].y());
  });
  // Drop exact duplicates so that coincident vertices do not produce zero-length edges.
  int m = 0;
  for (int i = 0; i < n; ++i)
    if (m == 0 || p[order[i]] != p[order[m - 1]]) order[m++] = order[i];
  if (m < 3) {
    for (int i = 0; i < m; ++i)
      hull[i] = order[i];
    return m;
  }
  int k = 0;
  for (int i = 0; i < m; ++i) {  // lower chain
    while (k >= 2 && turn(p[hull[k - 2]], p[hull[k - 1]], p[order[i]]) <= 0)
      --k;
    hull[k++] = order[i];
  }
  for (int i = m - 2, lower = k + 1; i >= 0; --i) {  // upper chain
    while (k >= lower && turn(p[hull[k - 2]], p[hull[k - 1]], p[order[i]]) <= 0)
      --k;
    hull[k++] = order[i];
  }
  return k - 1;  // the last point repeats the first
}

}  // namespace clearview
