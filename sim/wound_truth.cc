#include "sim/wound_truth.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace octsuture::sim {

double TrueWoundProfile::DeepestDistance(const Eigen::Vector3d& p_O, double tol_m) const {
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < surface_O.size(); ++i)
    if (wound_depth_m[i] >= depth_m - tol_m) best = std::min(best, (surface_O[i] - p_O).norm());
  return best;
}

TrueWoundProfile TrueWoundAlongBscan(const Tissue& tissue, const Pose& X_WO, const ScanPattern& b, double undercut_m,
                                     double sample_m) {
  TrueWoundProfile res;
  const WoundShape& wound = tissue.wound();
  const Pose X_TO = tissue.X_WT().inverse() * X_WO;
  const Eigen::Vector2d dir(std::cos(b.angle_rad), std::sin(b.angle_rad));
  const Eigen::Vector2d l0 = b.Lateral(0, 0);  // the first A-scan
  const int n = static_cast<int>(std::floor(b.length_m / sample_m)) + 1;
  // above the surface (air) where f > 0
  auto f = [&](const Eigen::Vector3d& p_O) {
    const Eigen::Vector3d p = X_TO * p_O;
    return p.y() - wound.TopHeight(p.x(), p.z());
  };
  const double y_max = 20e-3, step = 5e-6;
  double y_prev = 0.0;
  std::vector<double> u_rim;  // |x_T − centre| − half width at each sample (< 0 inside the wound)
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d l = l0 + (i * sample_m) * dir;
    auto at = [&](double y) { return Eigen::Vector3d(l.x(), y, l.y()); };
    double y = std::max(0.0, y_prev - 50e-6);
    while (y > 0.0 && f(at(y)) <= 0.0) y = std::max(0.0, y - 50e-6);
    if (f(at(y)) <= 0.0) {
      res.message = "the B-scan's beams start inside the tissue";
      return res;
    }
    while (y < y_max && f(at(y + step)) > 0.0) y += step;
    if (y >= y_max) {
      res.message = "a beam of the B-scan misses the tissue";
      return res;
    }
    double lo = y, hi = y + step;
    for (int k = 0; k < 40; ++k) {
      const double mid = 0.5 * (lo + hi);
      (f(at(mid)) > 0.0 ? lo : hi) = mid;
    }
    y_prev = 0.5 * (lo + hi);
    const Eigen::Vector3d p_O = at(y_prev);
    const Eigen::Vector3d p_T = X_TO * p_O;
    res.surface_O.push_back(p_O);
    res.wound_depth_m.push_back(wound.WoundDepth(p_T.x(), p_T.z()));
    // the rims are judged where the beam crosses the unwounded level y_T = 0
    // (an undercut's lip stands there, over the deeper rest surface)
    const Eigen::Vector3d a_T = X_TO * at(0.0), d_T = X_TO.linear() * Eigen::Vector3d::UnitY();
    const Eigen::Vector3d q_T = a_T + (-a_T.y() / d_T.y()) * d_T;
    u_rim.push_back(std::abs(q_T.x() - wound.CentreX(q_T.z())) - wound.HalfWidth(q_T.z()));
  }
  // the rims: the first and last sample at least undercut_m inside the rest rims
  int is = -1, ie = -1;
  for (int i = 0; i < n; ++i)
    if (u_rim[i] < -undercut_m) {
      is = i;
      break;
    }
  for (int i = n - 1; i >= 0; --i)
    if (u_rim[i] < -undercut_m) {
      ie = i;
      break;
    }
  if (is <= 0 || ie >= n - 1 || ie <= is) {
    res.message = "the B-scan does not cross the whole wound (a rim lies outside it)";
    return res;
  }
  // a rim stands on the unwounded level: the beam there meets the plane of the
  // surface height just outside the rest rim (an undercut's lip moved there)
  auto rim_point = [&](int i_in, int i_out) {
    const double t = (-undercut_m - u_rim[i_out]) / (u_rim[i_in] - u_rim[i_out]);
    const Eigen::Vector2d l = l0 + ((i_out + t * (i_in - i_out)) * sample_m) * dir;
    // the unwounded level there: the roughness (an undercut lip keeps its own, 3 µm RMS)
    const Eigen::Vector3d q_T = X_TO * res.surface_O[i_out];
    const double h = wound.TopHeight(q_T.x(), q_T.z()) + wound.WoundDepth(q_T.x(), q_T.z());
    // y_T(p) = h along the beam: linear in y_O
    const Eigen::Vector3d a = X_TO * Eigen::Vector3d(l.x(), 0.0, l.y());
    const Eigen::Vector3d d = X_TO.linear() * Eigen::Vector3d::UnitY();
    const double y = (h - a.y()) / d.y();
    return Eigen::Vector3d(l.x(), y, l.y());
  };
  res.start_O = rim_point(is, is - 1);
  res.end_O = rim_point(ie, ie + 1);
  int id = is;
  for (int i = is; i <= ie; ++i)
    if (res.wound_depth_m[i] > res.wound_depth_m[id]) id = i;
  res.deepest_O = res.surface_O[id];
  res.depth_m = res.wound_depth_m[id];
  res.ok = true;
  return res;
}

void TraceRims(TrueWoundProfile& t, SimOctScanner& scanner, const ScanPattern& b, double step, double drop) {
  if (!t.ok) return;
  const Eigen::Vector2d dir(std::cos(b.angle_rad), std::sin(b.angle_rad));
  auto surface_y = [&](const Eigen::Vector2d& l) {
    const BeamEvents ev = scanner.Trace(l);
    return ev.surface_delay_m;  // in air above the tissue: the geometric y_O
  };
  auto refine = [&](Eigen::Vector3d& rim, double inward) {
    const Eigen::Vector2d r(rim.x(), rim.z());
    const Eigen::Vector2d out = r - inward * 0.3e-3 * dir;
    const double level = surface_y(out);
    double y_prev = level;
    for (double s = 0.0; s < 0.6e-3; s += step) {
      const Eigen::Vector2d l = out + inward * s * dir;
      const double y = surface_y(l);
      if (y > y_prev + drop || y < 0.0) {
        const Eigen::Vector2d m = l - inward * 0.5 * step * dir;
        rim = Eigen::Vector3d(m.x(), y_prev, m.y());
        return;
      }
      y_prev = y;
    }
  };
  refine(t.start_O, +1.0);
  refine(t.end_O, -1.0);
}

void ApplyUndercut(Tissue& tissue, double lip_m, double depth_m) {
  const HexGrid& g = tissue.grid();
  const WoundShape& wound = tissue.wound();
  Eigen::VectorXd u = tissue.displacement();
  for (int k = 0; k < g.nz; ++k)
    for (int i = 0; i < g.nx; ++i) {
      const Eigen::Vector3d& X = g.X_T[g.Node(i, k, g.ny - 1)];
      const double c = wound.CentreX(X.z()), hw = wound.HalfWidth(X.z());
      const double dist = std::abs(X.x() - c);
      const double fade = dist <= hw ? 1.0 : std::max(0.0, 1.0 - (dist - hw) / 1e-3);
      const double d = wound.WoundDepth(X.x(), X.z());
      const double shift = (X.x() > c ? -1.0 : 1.0) * lip_m * std::max(0.0, 1.0 - d / depth_m) * fade;
      for (int j = 0; j < g.ny; ++j) u[3 * g.Node(i, k, j)] += shift;
    }
  tissue.SetDisplacement(u);
}

}  // namespace octsuture::sim
