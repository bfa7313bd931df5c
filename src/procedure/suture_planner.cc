#include "octsuture/procedure/suture_planner.h"

#include <cmath>
#include <iomanip>
#include <sstream>

namespace octsuture {

const char* SuturePointName(int i) {
  static const char* names[4] = {"right_bite", "right_exit", "left_bite", "left_exit"};
  return i >= 0 && i < 4 ? names[i] : "?";
}

namespace {

std::string Mm(double m) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(3) << m * 1e3 << " mm";
  return o.str();
}

// The point of the levelled layer at distance rho from p, walking from
// sample i0 in direction dir; false when the wall ends (at sample i_end) first.
bool WallPointAt(const WoundAnalysis& w, int i0, int i_end, int dir, const Eigen::Vector2d& p, double rho,
                 Eigen::Vector2d* out) {
  auto at = [&](int i) { return Eigen::Vector2d(w.x0_m + i * w.step_m, w.height_m[i]); };
  Eigen::Vector2d prev = at(i0);
  for (int i = i0 + dir; dir > 0 ? i <= i_end : i >= i_end; i += dir) {
    const Eigen::Vector2d q = at(i);
    const double d = (q - p).norm();
    if (d >= rho) {
      // the point on the segment prev–q at distance rho from p
      const Eigen::Vector2d u = q - prev;
      const double a = u.squaredNorm(), b = 2.0 * u.dot(prev - p), c = (prev - p).squaredNorm() - rho * rho;
      const double disc = std::max(0.0, b * b - 4.0 * a * c);
      const double t = a > 0.0 ? std::clamp((-b + std::sqrt(disc)) / (2.0 * a), 0.0, 1.0) : 0.0;
      *out = prev + t * u;
      return true;
    }
    prev = q;
  }
  return false;
}

// 5. One track: along the tip's circle from the right bite to the left exit
// the needle is in the tissue, then in the wound's air from the right exit
// to the left bite, then in the tissue again — four crossings and no more.
// Across the wound's floor (the middle three fifths of the way from the left
// bite to the right exit) the circle stays cavity_clearance_m above the layer
// (the floor gives under the needle's body).  False, with the reason in p->message and p->arc_meets_tissue
// set, when it does not.
bool OneTrack(const WoundAnalysis& w, const SuturePlanOptions& o, SuturePlan* p) {
  const Eigen::Vector2d C = p->centre_L;
  const double r = p->radius_m;
  const double clear = o.cavity_clearance_m;
  auto height = [&](double x) {
    const double h = w.HeightAt(x);
    return std::isfinite(h) ? h : 0.0;  // beyond the B-scan the unwounded surface continues level
  };
  auto angle_of = [&](const Eigen::Vector2d& q) {
    double a = std::atan2(q.y() - C.y(), q.x() - C.x());
    while (a > p->bite_angle_rad) a -= 2.0 * M_PI;
    while (a < p->exit_angle_rad) a += 2.0 * M_PI;
    return a;
  };
  const double a_exit_r = angle_of(p->points_L[kRightExit]), a_bite_l = angle_of(p->points_L[kLeftBite]);
  const double da = 0.5 * w.step_m / r, edge = 1.5 * da;  // half a sample along the arc
  double closest = INFINITY;
  Eigen::Vector2d closest_at = Eigen::Vector2d::Zero();
  for (double a = p->bite_angle_rad - edge; a > p->exit_angle_rad + edge; a -= da) {
    const Eigen::Vector2d q = C + r * Eigen::Vector2d(std::cos(a), std::sin(a));
    const bool in_tissue = q.y() < height(q.x());
    const bool in_wound = a < a_exit_r - edge && a > a_bite_l + edge;
    const bool between_segments = std::abs(a - a_exit_r) <= edge || std::abs(a - a_bite_l) <= edge;
    if (between_segments) continue;
    if (!in_wound && !in_tissue) {
      std::ostringstream m;
      m << "at " << std::lround(100.0 * p->depth_fraction) << " % depth the path leaves the tissue between the "
        << (a > a_exit_r ? "right bite and the right exit" : "left bite and the left exit") << " (at x = "
        << Mm(q.x()) << "): the needle would cross the surface more than four times";
      p->message = m.str();
      p->arc_meets_tissue = true;
      return false;
    }
    if (!in_wound) continue;
    if (in_tissue) {
      closest = 0.0;
      closest_at = q;
      break;
    }
    // the floor: the middle three fifths of the way across (nearer the
    // walls the arc rises away from the floor, and a steep wall's layer
    // jumps between samples)
    const double x_l = p->points_L[kLeftBite].x(), x_r = p->points_L[kRightExit].x(), span = x_r - x_l;
    if (q.x() < x_l + 0.2 * span || q.x() > x_r - 0.2 * span) continue;
    if (const double gap = q.y() - height(q.x()); gap < closest) closest = gap, closest_at = q;
  }
  if (closest < clear) {
    std::ostringstream m;
    m << "at " << std::lround(100.0 * p->depth_fraction) << " % depth the path across the wound "
      << (closest == 0.0 ? "cuts into" : "passes " + Mm(closest) + " above") << " the wound's floor (at x = "
      << Mm(closest_at.x()) << "; the needle needs " << Mm(clear) << "): it would cut the wound again";
    p->message = m.str();
    p->arc_meets_tissue = true;
    return false;
  }
  return true;
}

}  // namespace

namespace {

void PlaceInO(const WoundAnalysis& w, const NeedleGeometry& g, const SuturePlanOptions& o, SuturePlan* p);

SuturePlan PlanAtDepth(const WoundAnalysis& w, const NeedleGeometry& g, const SuturePlanOptions& o, double fraction) {
  SuturePlan p;
  // the path is the tip's: the taper point's apex turns on a circle a little
  // outside the body's (the cone is tangent to it), and the track it cuts is
  // what the suture follows
  p.radius_m = std::hypot(g.radius_m(), g.tip_length_m);
  const double r = p.radius_m;
  if (!w.ok) {
    p.message = "no wound to plan for: " + w.message;
    return p;
  }
  const int n = static_cast<int>(w.height_m.size());
  auto index_of = [&](double x) { return std::clamp(static_cast<int>(std::lround((x - w.x0_m) / w.step_m)), 0, n - 1); };
  // the walls, to a little past the rims (a vertical wall's top sample may lie either side of its rim)
  const int past = static_cast<int>(std::ceil(0.1e-3 / w.step_m));
  const int i_start = std::max(0, index_of(w.start.p_L.x()) - past), i_end = std::min(n - 1, index_of(w.end.p_L.x()) + past);
  // P_d: the middle of the floor, the samples next to the deepest that lie
  // within floor_tolerance_m of its depth (three samples above it end the floor)
  const int i_deepest = index_of(w.deepest.p_L.x());
  int i_deep = i_deepest;
  {
    const double below = w.deepest.p_L.y() + o.floor_tolerance_m;
    auto floor_end = [&](int dir) {
      int last = i_deep, above = 0;
      for (int i = i_deep + dir; i >= i_start && i <= i_end && above < 3; i += dir) {
        if (w.height_m[i] <= below) last = i, above = 0;
        else ++above;
      }
      return last;
    };
    const int lo = floor_end(-1), hi = floor_end(+1);
    if (hi - lo >= 2) i_deep = (lo + hi) / 2;
  }
  p.deepest_L = i_deep == i_deepest ? w.deepest.p_L
                                                       : Eigen::Vector2d(w.x0_m + i_deep * w.step_m, w.height_m[i_deep]);
  p.wound_depth_m = w.depth_m;
  p.depth_fraction = fraction;
  p.suture_depth_m = fraction * p.wound_depth_m;
  // 2. ρ: the mean depth of the two wall points at distance ρ is the suturing depth
  Eigen::Vector2d bl, er;
  auto mean_depth = [&](double rho, Eigen::Vector2d* left, Eigen::Vector2d* right) {
    if (!WallPointAt(w, i_deep, i_start, -1, p.deepest_L, rho, left)) return -1.0;
    if (!WallPointAt(w, i_deep, i_end, +1, p.deepest_L, rho, right)) return -1.0;
    return -0.5 * (left->y() + right->y());
  };
  double lo = 0.0, hi = 0.0;
  for (double rho = 10e-6;; rho += 10e-6) {
    const double d = mean_depth(rho, &bl, &er);
    if (d < 0.0) {
      p.message = "the wound's walls do not rise to " + Mm(p.suture_depth_m) + " below the surface";
      return p;
    }
    if (d <= p.suture_depth_m) {
      hi = rho;
      break;
    }
    lo = rho;
  }
  for (int it = 0; it < 80; ++it) {
    const double mid = 0.5 * (lo + hi);
    (mean_depth(mid, &bl, &er) > p.suture_depth_m ? lo : hi) = mid;
  }
  p.rho_m = 0.5 * (lo + hi);
  mean_depth(p.rho_m, &bl, &er);
  // 3. the two centres through E_r and B_l; the one below the chord is in the tissue
  const Eigen::Vector2d chord = bl - er, mid = 0.5 * (bl + er);
  const double c = chord.norm();
  if (c > 2.0 * r) {
    p.message = "the wound is too wide for the needle: the right exit and the left bite are " + Mm(c) +
                " apart at the suturing depth, more than the needle's diameter " + Mm(2.0 * r);
    return p;
  }
  Eigen::Vector2d nrm(-chord.y(), chord.x());
  nrm.normalize();
  if (nrm.y() < 0.0) nrm = -nrm;
  const double h = std::sqrt(std::max(0.0, r * r - 0.25 * c * c));
  p.centre_L = mid + h * nrm;
  p.rejected_centre_L = mid - h * nrm;
  const Eigen::Vector2d C = p.centre_L;
  // 4. where the circle leaves the top layer beyond each rim
  auto arc_y = [&](double x) { return C.y() - std::sqrt(std::max(0.0, r * r - (x - C.x()) * (x - C.x()))); };
  auto crossing = [&](const Eigen::Vector2d& from, int dir, Eigen::Vector2d* out) {
    int i = index_of(from.x());
    double prev = w.height_m[i] - arc_y(w.x0_m + i * w.step_m);
    for (i += dir; i >= 0 && i < n; i += dir) {
      const double x = w.x0_m + i * w.step_m;
      if (std::abs(x - C.x()) >= r) return false;
      const double gap = w.height_m[i] - arc_y(x);  // > 0: the arc is under the surface
      if (prev > 0.0 && gap <= 0.0) {
        const double t = prev / (prev - gap);
        const double xc = x - dir * w.step_m + dir * t * w.step_m;
        *out = Eigen::Vector2d(xc, arc_y(xc));
        return true;
      }
      prev = gap;
    }
    // past the end of the B-scan: the unwounded surface continues level
    if (prev > 0.0 && std::abs(C.y()) < r) {
      const double xc = C.x() + dir * std::sqrt(r * r - C.y() * C.y());
      *out = Eigen::Vector2d(xc, 0.0);
      p.extrapolated = true;
      return true;
    }
    return false;
  };
  Eigen::Vector2d rb, le;
  if (C.y() <= 0.0 || !crossing(er, +1, &rb) || !crossing(bl, -1, &le)) {
    p.message = "the wound is too deep for the needle: its circle through the exit and bite points (centre " +
                Mm(C.y()) + " above the surface) does not come out through the surface on both sides within the B-scan";
    return p;
  }
  p.points_L = {rb, er, bl, le};
  {
    const double margin = o.rim_margin_widths * g.width_m;
    const double right = rb.x() - w.end.p_L.x(), left = w.start.p_L.x() - le.x();
    if (right < margin || left < margin) {
      const bool r_side = right < margin;
      p.near_rim = true;
      p.message = "at " + std::to_string(static_cast<int>(std::lround(100.0 * fraction))) + " % depth the " +
                  (r_side ? "right bite" : "left exit") + " is " + Mm(r_side ? right : left) + " outside its rim (" +
                  Mm(margin) + " needed: the hole would break into the wound's edge)";
      return p;
    }
  }
  p.bite_angle_rad = std::atan2(rb.y() - C.y(), rb.x() - C.x());
  p.exit_angle_rad = std::atan2(le.y() - C.y(), le.x() - C.x());
  if (p.exit_angle_rad > p.bite_angle_rad) p.exit_angle_rad -= 2.0 * M_PI;
  const double sweep = p.bite_angle_rad - p.exit_angle_rad;
  if (sweep * r + o.exit_margin_m > o.grasp_arc_position_m + o.regrasp_arc_m) {
    p.too_long = true;
    p.message = "the path is too long for the needle: " + Mm(sweep * r) + " of arc from the right bite to the left exit, " +
                "and the tip must be " + Mm(o.exit_margin_m) + " past the exit before the grasp at " +
                Mm(o.grasp_arc_position_m) +
                (o.regrasp_arc_m > 0.0 ? " (" + Mm(o.grasp_arc_position_m + o.regrasp_arc_m) + " after a regrasp)" : "") +
                " reaches the bite";
    return p;
  }
  if (!OneTrack(w, o, &p)) return p;
  PlaceInO(w, g, o, &p);
  p.ok = true;
  return p;
}

std::string Turned(double tilt) {
  std::ostringstream m;
  m << std::showpos << std::fixed << std::setprecision(1) << tilt * 180.0 / M_PI;
  return " (the plane turned " + m.str() + "° about the outer holes)";
}

// the plan's points, axis and arcs in O, through its tilt
void PlaceInO(const WoundAnalysis& w, const NeedleGeometry& g, const SuturePlanOptions& o, SuturePlan* pp) {
  SuturePlan& p = *pp;
  const Eigen::Vector2d C = p.centre_L;
  const double r = p.radius_m;
  for (int i = 0; i < 4; ++i) p.points_O[i] = p.LtoO(w, p.points_L[i]);
  p.centre_O = p.LtoO(w, C);
  const Eigen::Vector3d o0 = p.LtoO(w, Eigen::Vector2d::Zero());
  const Eigen::Vector3d ex = p.LtoO(w, Eigen::Vector2d::UnitX()) - o0, ey = p.LtoO(w, Eigen::Vector2d::UnitY()) - o0;
  p.axis_O = -ex.cross(ey).normalized();  // clockwise in L
  const int m = std::max(2, o.arc_samples);
  const double a0 = p.bite_angle_rad + 0.25, a1 = p.exit_angle_rad - 0.25;
  const double r_body = g.radius_m();
  p.inside_O.clear(), p.outside_O.clear(), p.tip_O.clear();
  for (int k = 0; k < m; ++k) {
    const double a = a0 + (a1 - a0) * k / (m - 1);
    const Eigen::Vector2d u(std::cos(a), std::sin(a));
    p.inside_O.push_back(p.LtoO(w, C + (r_body - 0.5 * g.width_m) * u));
    p.outside_O.push_back(p.LtoO(w, C + (r_body + 0.5 * g.width_m) * u));
    p.tip_O.push_back(p.LtoO(w, C + r * u));
  }
}

// the plan (made in the B-scan's plane) with its plane turned by `tilt`
// about the line from the right bite to the left exit
SuturePlan Tilted(const SuturePlan& flat, const WoundAnalysis& w, const NeedleGeometry& g, const SuturePlanOptions& o,
                  double tilt) {
  SuturePlan p = flat;
  const Eigen::Vector3d a = w.LtoO(p.points_L[kRightBite]), b = w.LtoO(p.points_L[kLeftExit]);
  p.plane_tilt_rad = tilt;
  p.tilt_O = Eigen::Isometry3d::Identity();
  p.tilt_O.linear() = Eigen::AngleAxisd(tilt, (b - a).normalized()).toRotationMatrix();
  p.tilt_O.translation() = a - p.tilt_O.linear() * a;
  PlaceInO(w, g, o, &p);
  return p;
}

}  // namespace

SuturePlan PlanSuture(const WoundAnalysis& w, const NeedleGeometry& g, const SuturePlanOptions& o,
                      const PlanCheck& check, std::vector<std::string>* attempts) {
  auto note = [&](const std::string& m) {
    if (attempts) attempts->push_back(m);
  };
  SuturePlan p;
  p.message = "no depth tried";
  // deepest first; shallower in steps down to the smallest depth standard
  // practice accepts
  for (double f = o.depth_fraction; f >= o.min_depth_fraction - 1e-9; f -= o.depth_step) {
    const std::string at = "at " + std::to_string(static_cast<int>(std::lround(100.0 * f))) + " % depth: ";
    p = PlanAtDepth(w, g, o, f);
    if (!p.ok) {
      note("plan " + at + p.message);
      if (p.ShallowerMayPlan()) continue;
      break;
    }
    if (!check) {
      note(at + "planned");
      return p;
    }
    // in the B-scan's plane, then turned either way about the outer holes
    std::vector<double> tilts = {0.0};
    if (o.plane_tilt_rad > 0.0) tilts.insert(tilts.end(), {o.plane_tilt_rad, -o.plane_tilt_rad});
    const SuturePlan flat = p;
    bool shallower_may = false;
    for (double tilt : tilts) {
      p = tilt == 0.0 ? flat : Tilted(flat, w, g, o, tilt);
      std::string why;
      bool may = false;
      const std::string turned = tilt == 0.0 ? "" : Turned(tilt);
      if (check(p, &why, &may)) {
        note(at + "planned" + turned);
        return p;
      }
      note(why + turned);
      p.ok = false;
      p.message = why + turned;
      shallower_may = shallower_may || may;
    }
    if (!shallower_may) break;
  }
  return p;
}

}  // namespace octsuture
