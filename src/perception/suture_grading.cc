#include "octsuture/perception/suture_grading.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>

namespace octsuture {
namespace {

// the median (the upper one of an even count)
double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// the centre of a circle of radius r through 2-D points, starting from c0:
// Gauss–Newton on the distances, then twice more without the points farther
// off than three times the RMS (at least trim_floor)
bool FitCentre(std::vector<Eigen::Vector2d> p, double r, const Eigen::Vector2d& c0, double trim_floor,
               Eigen::Vector3d* c, double* rms, int* used) {
  Eigen::Vector2d x = c0;
  for (int round = 0; round < 3; ++round) {
    if (p.size() < 5) return false;
    for (int it = 0; it < 30; ++it) {
      Eigen::Matrix2d JtJ = Eigen::Matrix2d::Zero();
      Eigen::Vector2d Jtr = Eigen::Vector2d::Zero();
      for (const auto& q : p) {
        const Eigen::Vector2d d = q - x;
        const double n = std::max(d.norm(), 1e-12);
        const Eigen::Vector2d J = -d / n;
        JtJ += J * J.transpose();
        Jtr += J * (n - r);
      }
      const Eigen::Vector2d dx = JtJ.ldlt().solve(-Jtr);
      x += dx;
      if (dx.norm() < 1e-12) break;
    }
    double ss = 0.0;
    for (const auto& q : p) ss += std::pow((q - x).norm() - r, 2);
    *rms = std::sqrt(ss / static_cast<double>(p.size()));
    const double cut = std::max(trim_floor, 3.0 * *rms);
    std::vector<Eigen::Vector2d> keep;
    for (const auto& q : p)
      if (std::abs((q - x).norm() - r) <= cut) keep.push_back(q);
    *used = static_cast<int>(keep.size());
    if (keep.size() == p.size()) break;
    p = std::move(keep);
  }
  *c = Eigen::Vector3d(x.x(), x.y(), r);
  return std::isfinite(x.x()) && std::isfinite(x.y());
}

// a polynomial y = Σ c_k x^k of the given degree through (x, y): a robust
// start (for a constant the median; for a line Theil–Sen's, the median of
// the pairwise slopes; else least squares), then least squares on the points within three robust
// standard deviations of it (1.4826 × the median absolute residual over all
// points; at least trim_floor), repeated until the set holds; false with
// fewer than degree + 3 points
bool FitPolynomial(const std::vector<double>& x, const std::vector<double>& y, int degree, double trim_floor,
                   Eigen::VectorXd* c) {
  const size_t n = x.size();
  if (n < static_cast<size_t>(degree) + 3) return false;
  auto eval = [&](double t) {
    double v = 0.0, p = 1.0;
    for (int k = 0; k <= degree; ++k) v += (*c)[k] * p, p *= t;
    return v;
  };
  auto least_squares = [&](const std::vector<char>& keep) {
    const int m = static_cast<int>(std::count(keep.begin(), keep.end(), 1));
    if (m < degree + 3) return false;
    Eigen::MatrixXd M(m, degree + 1);
    Eigen::VectorXd r(m);
    for (size_t i = 0, j = 0; i < n; ++i) {
      if (!keep[i]) continue;
      double p = 1.0;
      for (int k = 0; k <= degree; ++k) M(j, k) = p, p *= x[i];
      r[j++] = y[i];
    }
    *c = M.colPivHouseholderQr().solve(r);
    return true;
  };
  std::vector<char> keep(n, 1);
  if (degree == 0) {
    *c = Eigen::VectorXd::Constant(1, Median(y));
  } else if (degree == 1) {
    std::vector<double> slopes, icpt;
    for (size_t i = 0; i < n; ++i)
      for (size_t j = i + 1; j < n; ++j)
        if (x[j] != x[i]) slopes.push_back((y[j] - y[i]) / (x[j] - x[i]));
    if (slopes.empty()) return false;
    const double b = Median(slopes);
    for (size_t i = 0; i < n; ++i) icpt.push_back(y[i] - b * x[i]);
    *c = Eigen::Vector2d(Median(icpt), b);
  } else if (!least_squares(keep)) {
    return false;
  }
  for (int round = 0; round < 6; ++round) {
    std::vector<double> res(n);
    for (size_t i = 0; i < n; ++i) res[i] = std::abs(y[i] - eval(x[i]));
    const double cut = std::max(trim_floor, 3.0 * 1.4826 * Median(res));
    std::vector<char> next(n);
    for (size_t i = 0; i < n; ++i) next[i] = res[i] <= cut;
    if (round > 0 && next == keep) break;
    keep = std::move(next);
    if (!least_squares(keep)) return false;
  }
  return c->allFinite();
}

}  // namespace

ScanPattern GradingPattern(const SuturePlan& plan, const WoundAnalysis& wound, const Scenario::Oct& oct,
                           const SutureGradingOptions& o) {
  if (!plan.ok) throw std::invalid_argument("grading: no plan");
  if (std::abs(wound.along_O.x()) < 1.0 - 1e-9)
    throw std::invalid_argument("grading: the plan's B-scan must run along x_O (the region's A-scan direction)");
  double x0 = plan.points_O[0].x(), x1 = x0;
  for (const auto& p : plan.points_O) x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x());
  x0 -= 1.0e-3;
  x1 += 1.0e-3;
  const double step = oct.field_of_view_m.x() / oct.samples.x();
  const int ascans = std::max(8, static_cast<int>(std::lround((x1 - x0) / step)));
  // ± the half width about the plan's plane, over the C-scan places its
  // points and tip arc take (one place where the plane is the B-scan's; a
  // range where it is turned about the outer holes)
  double z0 = plan.points_O[0].z(), z1 = z0;
  for (const auto& p : plan.points_O) z0 = std::min(z0, p.z()), z1 = std::max(z1, p.z());
  for (const auto& p : plan.tip_O)
    if (p.x() >= x0 && p.x() <= x1) z0 = std::min(z0, p.z()), z1 = std::max(z1, p.z());
  z0 -= o.region_half_width_m;
  z1 += o.region_half_width_m;
  const int bscans = std::max(3, static_cast<int>(std::lround((z1 - z0) / o.bscan_step_m)));
  return ScanPattern::Region(x0, x0 + ascans * step, z0, z1, ascans, bscans);
}

std::array<Eigen::Vector3d, 4> PointErrors(const std::array<Eigen::Vector3d, 4>& found, const SuturePlan& plan) {
  std::array<Eigen::Vector3d, 4> e;
  for (int i = 0; i < 4; ++i) e[i] = found[i] - plan.points_O[i];
  return e;
}

SutureGrade GradeSuture(const Volume8& v, const SuturePlan& plan, const SutureGradingOptions& o) {
  SutureGrade g;
  if (!plan.ok) {
    g.message = "no plan to grade against";
    return g;
  }
  const int A = v.ascans, B = v.bscans, D = v.depth;
  const double dz = v.depth_pixel_m;
  // 1. the top layer of every B-scan
  std::vector<std::vector<double>> layer(B);
  for (int b = 0; b < B; ++b) {
    const LayerResult L = FindTopLayer(v.voxels.data() + static_cast<size_t>(b) * A * D, D, A, dz,
                                       v.pattern.LateralStep_m(), o.layer);
    layer[b] = L.layer_px;
    if (L.layer_px.empty()) layer[b].assign(A, kNaN);
  }
  // the tissue's surface: per A-scan column a robust line y(z) through the
  // layers of all B-scans, which leaves out those the suture pulls up (where
  // it lies on the surface or just under it); tissue[b][a] in depth pixels
  std::vector<std::vector<double>> tissue(B, std::vector<double>(A, kNaN));
  std::vector<Eigen::Vector2d> tissue_line(A, Eigen::Vector2d(kNaN, kNaN));  // per column: y (m) at z_mid, dy/dz
  const double z_mid = v.PointO(0, 0, (B - 1) / 2).z();
  {
    std::vector<double> zq, yq;
    for (int a = 0; a < A; ++a) {
      zq.clear();
      yq.clear();
      for (int b = 0; b < B; ++b)
        if (std::isfinite(layer[b][a])) zq.push_back(v.PointO(0, a, b).z() - z_mid), yq.push_back(layer[b][a] * dz);
      Eigen::VectorXd c;
      if (!FitPolynomial(zq, yq, 1, o.surface_trim_m, &c)) continue;
      tissue_line[a] = c;
      for (int b = 0; b < B; ++b) tissue[b][a] = (c[0] + c[1] * (v.PointO(0, a, b).z() - z_mid)) / dz;
    }
  }
  auto surface_y = [&](int a, int b) { return tissue[b][a] * dz; };
  // where the layer stands above the tissue's surface the suture lies on it:
  // the image below is the thread's, not the tissue's
  auto covered = [&](int a, int b) { return (tissue[b][a] - layer[b][a]) * dz > o.surface_trim_m; };
  // Steps 2–4 run twice: first the thread is looked for about the planned
  // circle, then about each side's circle fitted to what that found. A
  // relaxed track near its ends can lie farther from the plan than the
  // search band; it lies near its own circle.
  // 2. the thread in each A-scan: the brightest return within search_band_m
  // of the guide circle (mapped into the image: depth below the surface
  // × n), below the surface's own return, standing out of the tissue around it
  const double n_g = o.group_index;
  const int band = std::max(2, static_cast<int>(std::lround(o.search_band_m * n_g / dz)));
  const int ctx = std::max(4, static_cast<int>(std::lround(o.context_m / dz)));
  const int air = static_cast<int>(std::lround(2.0 * o.suture_radius_m / dz));  // a thread's width, in pixels
  struct Hit {
    double y_top = 0.0;  // image depth of the thread's upper surface (pixels)
    double weight = 0.0;
    int b = 0;
    bool exposed = false;  // the thread's top stands out of the surface: the layer there is the thread's
    double standing_limit = 0.0;  // exposed: standing less than this, the thread's axis is under the surface
  };
  // the two sides divide at the circle's centre, or, where that stands
  // beyond a planned wall point (over a wall: a tilted surface, an uneven
  // wound), in the middle of the wound's gap between them, where the thread
  // runs in air: the thread under that wall belongs to the side it leaves from
  const double x_er = plan.points_O[kRightExit].x(), x_bl = plan.points_O[kLeftBite].x();
  const double x_split = plan.centre_O.x() > std::min(x_er, x_bl) && plan.centre_O.x() < std::max(x_er, x_bl)
                             ? plan.centre_O.x()
                             : 0.5 * (x_er + x_bl);
  // the guide circle per side, (x, y, r) in O: right (x > x_split) first
  std::array<Eigen::Vector3d, 2> guide;
  guide.fill(Eigen::Vector3d(plan.centre_O.x(), plan.centre_O.y(), plan.radius_m));
  std::array<std::vector<Eigen::Vector3d>, 2> side_xyz;
  // per thread point of side_xyz: the thread's upper surface the beam met, and the beam
  std::array<std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>, 2> side_seen;
  std::vector<double> col_z(A, kNaN);
  for (int search = 0; search < 2; ++search) {
    std::vector<std::vector<Hit>> hits(A);
    std::vector<int> window;
    for (int b = 0; b < B; ++b)
      for (int a = 0; a < A; ++a) {
        if (!std::isfinite(tissue[b][a]) || !std::isfinite(layer[b][a])) continue;
        const Eigen::Vector3d p = v.PointO(0, a, b);
        const Eigen::Vector3d& gc = guide[p.x() > x_split ? 0 : 1];
        const double dx = p.x() - gc.x();
        if (std::abs(dx) >= gc[2]) continue;
        const double h = std::sqrt(gc[2] * gc[2] - dx * dx);
        const double y_arc = gc.y() + h;  // the lower arc (y down)
        // sin θ, θ the angle between the beam and the guide circle's tangent
        const double sin_theta = std::max(o.min_sin_beam_thread, h / gc[2]);
        const double y_s = tissue[b][a] * dz;
        if (covered(a, b)) {
          // Where the thread runs just under the surface (near a crossing,
          // more so where it meets the surface at a shallow angle) its upper
          // side stands out of it: the layer there is the thread's top, in
          // air. Taken near the guide circle; step 3 keeps the column only
          // where its highest top stands less than r / sin θ out (θ between
          // the beam and the guide circle's tangent): the thread's axis is
          // then under the surface.
          // Its top is the first bright return from above: where the thread
          // leaves the tissue steeply, the layer found may pass under it.
          // Not where the guide circle stands more than exposed_above_guide_m
          // out of the surface: the thread is out of its hole there, and what
          // stands over the surface is the thread in air, or, where it rises
          // past the zero delay, its mirror image folded back down (at a
          // steep exit the standing limit r / sin θ is large enough to take
          // either for a thread under the surface).
          if (std::abs(y_arc - y_s) <= o.search_band_m && y_arc >= y_s - o.exposed_above_guide_m) {
            const std::uint8_t* col = v.voxels.data() + (static_cast<size_t>(b) * A + a) * D;
            const int l = static_cast<int>(std::lround(layer[b][a]));
            const int d_first = std::max(1, l - static_cast<int>(std::lround((o.search_band_m + 2.0 * o.suture_radius_m) / dz)));
            int top = d_first;
            while (top < std::min(l, D - 1) && col[top - 1] + col[top] + col[top + 1] < 3 * o.min_brightness) ++top;
            // none over the surface: nothing to read; a top seen in air has
            // air over it (a thread's width of dark pixels, inside the image),
            // else it may lie above what is looked at
            if (top >= std::min(l, D - 1) || top - air < 0 ||
                !std::all_of(col + top - air, col + top - 1, [&](std::uint8_t c) { return c < o.min_brightness; }))
              continue;
            hits[a].push_back({static_cast<double>(top), (tissue[b][a] - top) * dz, b, true, o.suture_radius_m / sin_theta});
          }
          continue;
        }
        if (y_arc < y_s + o.min_depth_below_surface_m) continue;  // the arc is in air here (the gap) or at the surface
        // the beam meets the thread's upper surface r / sin θ above its axis
        const double y_top = std::max(y_s, y_arc - o.suture_radius_m / sin_theta);
        const int centre = static_cast<int>(std::lround((y_s + n_g * (y_top - y_s)) / dz));
        const int below = static_cast<int>(std::ceil(tissue[b][a] + o.min_depth_below_surface_m * n_g / dz));
        const int d0 = std::max({1, below, centre - band}), d1 = std::min(D - 2, centre + band);
        if (d1 <= d0) continue;
        const std::uint8_t* col = v.voxels.data() + (static_cast<size_t>(b) * A + a) * D;
        // the thread's return spans a few pixels, a speckle grain one or two:
        // the brightest mean of three
        int best = -1, best_sum = 0;
        for (int d = d0; d <= d1; ++d) {
          const int sum = col[d - 1] + col[d] + col[d + 1];
          if (sum > best_sum) best_sum = sum, best = d;
        }
        if (best < 0) continue;
        const double peak = best_sum / 3.0;
        // the tissue around it: the median over ±ctx, the thread's own pixels excluded
        window.clear();
        for (int d = std::max(0, best - ctx); d <= std::min(D - 1, best + ctx); ++d)
          if (std::abs(d - best) > 3) window.push_back(col[d]);
        if (window.size() < 4) continue;
        std::nth_element(window.begin(), window.begin() + window.size() / 2, window.end());
        const double median = window[window.size() / 2];
        if (peak < o.min_brightness || peak < median + o.min_contrast) continue;
        hits[a].push_back({static_cast<double>(best), peak - median, b});
      }
    // 3. per column: the shallowest top (the B-scan through the thread's
    // middle), the brightness-weighted z; then into the tissue along the
    // refracted beam (the surface's normal from its slopes along x and z)
    std::array<std::vector<Eigen::Vector3d>, 2> side_top, side_dir;
    std::fill(col_z.begin(), col_z.end(), kNaN);
    for (int a = 1; a + 1 < A; ++a) {
      if (hits[a].empty()) continue;
      double wz = 0.0, w = 0.0;
      // a column that shows the thread's top standing out of the surface is
      // read from that alone
      const bool exposed = std::any_of(hits[a].begin(), hits[a].end(), [](const Hit& h) { return h.exposed; });
      const Hit* top = nullptr;
      for (const Hit& h : hits[a]) {
        if (h.exposed != exposed) continue;
        if (!top) top = &h;
        wz += h.weight * v.PointO(0, a, h.b).z();
        w += h.weight;
        if (h.y_top < top->y_top) top = &h;
      }
      const int b = top->b;
      col_z[a] = wz / w;
      const double ys = surface_y(a, b);
      if (exposed) {  // in air: the beam's own line, no refraction
        if (top->weight >= top->standing_limit) continue;  // the thread is out of the tissue here
        Eigen::Vector3d p = v.PointO(top->y_top, a, b);
        p.z() = col_z[a];
        const int side = p.x() > x_split ? 0 : 1;
        side_top[side].push_back(p);
        side_dir[side].push_back(Eigen::Vector3d::UnitY());
        continue;
      }
      const double yl = surface_y(a - 1, b), yr = surface_y(a + 1, b);
      const double yb0 = b > 0 ? surface_y(a, b - 1) : ys, yb1 = b + 1 < B ? surface_y(a, b + 1) : ys;
      if (!std::isfinite(ys) || !std::isfinite(yl) || !std::isfinite(yr) || !std::isfinite(yb0) || !std::isfinite(yb1)) continue;
      // surface y(x, z) in O (y down): its upward normal ∝ (∂y/∂x, −1, ∂y/∂z)
      const double sx = (yr - yl) / (2.0 * v.pattern.LateralStep_m());
      const double sz = (b > 0 && b + 1 < B ? (yb1 - yb0) / (2.0 * v.pattern.BscanStep_m()) : 0.0);
      const Eigen::Vector3d nrm = Eigen::Vector3d(sx, -1.0, sz).normalized();
      const Eigen::Vector3d d_in(0.0, 1.0, 0.0);
      const double cos_i = -nrm.dot(d_in);
      const double k = 1.0 / n_g;
      const double cos_t2 = 1.0 - k * k * (1.0 - cos_i * cos_i);
      if (cos_t2 <= 0.0) continue;
      const Eigen::Vector3d d_t = (k * d_in + (k * cos_i - std::sqrt(cos_t2)) * nrm).normalized();
      const double L = (top->y_top * dz - ys) / n_g;  // geometric length inside
      Eigen::Vector3d p = v.PointO(tissue[b][a], a, b) + L * d_t;  // the thread's upper surface
      p.z() = col_z[a] + L * d_t.z();  // the beam entered at the column's z and bent along z too
      // thread points at the surface itself are left out of the fits (the thread's end)
      if (p.y() + o.suture_radius_m - ys < o.end_clearance_m) continue;
      const int side = p.x() > x_split ? 0 : 1;
      side_top[side].push_back(p);
      side_dir[side].push_back(d_t);
    }
    // 4. a circle of the tip's radius per side, through the thread's axis.
    // The beam meets the thread's upper surface r / sin θ before the axis, θ
    // the angle between the beam and the thread (the circle's tangent): first
    // with θ = 90°, then twice with the tangent of the circle so fitted.
    // (a second search that finds too little keeps the first's result)
    const SutureGrade before = g;
    const std::array<std::vector<Eigen::Vector3d>, 2> xyz_before = side_xyz;
    const auto seen_before = side_seen;
    const std::vector<double> col_z_before = col_z;
    g.thread_O.clear();
    bool found_both = true;
    for (int s = 0; s < 2 && found_both; ++s) {
      Eigen::Vector2d c0 = guide[s].head<2>();
      for (int pass = 0; pass < 3; ++pass) {
        std::vector<Eigen::Vector2d> xy;
        side_xyz[s].clear();
        side_seen[s].clear();
        for (size_t i = 0; i < side_top[s].size(); ++i) {
          const Eigen::Vector3d& t = side_top[s][i];
          const Eigen::Vector3d& d = side_dir[s][i];
          double along = o.suture_radius_m;
          if (pass > 0) {
            const Eigen::Vector3d tangent = Eigen::Vector3d(-(t.y() - c0.y()), t.x() - c0.x(), 0.0).normalized();
            const double sin_theta = d.cross(tangent).norm();
            if (sin_theta < o.min_sin_beam_thread) continue;  // the beam runs nearly along the thread
            along = o.suture_radius_m / sin_theta;
          }
          const Eigen::Vector3d q = t + along * d;
          xy.emplace_back(q.x(), q.y());
          side_xyz[s].push_back(q);
          side_seen[s].emplace_back(t, d);
        }
        int used = 0;
        if (!FitCentre(xy, plan.radius_m, c0, o.trim_floor_m, &g.circle[s], &g.fit_rms_m[s], &used)) {
          g.message = std::string("too little of the suture found on the ") + (s == 0 ? "right" : "left") + " side (" +
                      std::to_string(xy.size()) + " points)";
          found_both = false;
          break;
        }
        g.thread_points[s] = used;
        c0 = g.circle[s].head<2>();
      }
      if (found_both) g.thread_O.insert(g.thread_O.end(), side_xyz[s].begin(), side_xyz[s].end());
    }
    if (!found_both) {
      if (search == 0) return g;
      g = before;
      side_xyz = xyz_before;
      side_seen = seen_before;
      col_z = col_z_before;
      break;
    }
    for (int s = 0; s < 2; ++s) guide[s] = g.circle[s];
  }
  // 5. the surface the crossings are taken on: each column's tissue line at
  // the thread's C-scan place (that of the nearest column showing the thread)
  double zsum = 0.0;
  int zn = 0;
  for (double z : col_z)
    if (std::isfinite(z)) zsum += z, ++zn;
  const double z_thread = zn ? zsum / zn : plan.points_O[0].z();
  g.surface_bscan = std::clamp(static_cast<int>(std::lround((z_thread - v.PointO(0, 0, 0).z()) / v.pattern.BscanStep_m())), 0, B - 1);
  auto z_at_column = [&](int a) {
    for (int d = 0; d < A; ++d) {
      if (a - d >= 0 && std::isfinite(col_z[a - d])) return col_z[a - d];
      if (a + d < A && std::isfinite(col_z[a + d])) return col_z[a + d];
    }
    return z_thread;
  };
  std::vector<Eigen::Vector2d>& surf = g.surface_O;  // (x, y) in O
  for (int a = 0; a < A; ++a)
    if (tissue_line[a].allFinite())
      surf.emplace_back(v.PointO(0, a, 0).x(), tissue_line[a][0] + tissue_line[a][1] * (z_at_column(a) - z_mid));
  if (surf.size() < 2) {
    g.message = "no tissue surface found in the region volume";
    return g;
  }
  // the surface's y at x (NaN off its ends)
  auto surface_at = [&](double x) {
    for (size_t i = 1; i < surf.size(); ++i)
      if ((surf[i - 1].x() - x) * (surf[i].x() - x) <= 0.0 && surf[i].x() != surf[i - 1].x())
        return surf[i - 1].y() + (x - surf[i - 1].x()) * (surf[i].y() - surf[i - 1].y()) / (surf[i].x() - surf[i - 1].x());
    return kNaN;
  };
  // crossings of a circle's lower arc with the surface polyline
  auto crossings = [&](const Eigen::Vector3d& c) {
    std::vector<Eigen::Vector2d> out;
    for (size_t i = 1; i < surf.size(); ++i) {
      auto f = [&](const Eigen::Vector2d& q) {
        const double dx = q.x() - c.x();
        if (std::abs(dx) >= c[2]) return kNaN;
        return q.y() - (c.y() + std::sqrt(c[2] * c[2] - dx * dx));  // y down: the lower arc is at c.y + …
      };
      const double f0 = f(surf[i - 1]), f1 = f(surf[i]);
      if (!std::isfinite(f0) || !std::isfinite(f1) || (f0 > 0.0) == (f1 > 0.0)) continue;
      const double t = f0 / (f0 - f1);
      out.push_back(surf[i - 1] + t * (surf[i] - surf[i - 1]));
    }
    return out;
  };
  // per side, the thread's plane z = c0 + c1 x + c2 y, by trimmed least
  // squares, starting from the points near the planned plane (that through
  // the four planned points): within three robust standard deviations of it
  // (at least trim_floor). A side's points lie along an arc, so x and y
  // nearly determine each other, and a stretch of thread seen far off in z
  // (in a B-scan near the region's edge) levers a first plane fitted to all
  // of them far enough that the trimming keeps it.
  std::array<Eigen::Vector3d, 2> plane{};
  std::array<bool, 2> plane_ok{};
  std::array<double, 2> plane_z_lo{}, plane_z_hi{};  // the z range of the points the plane kept
  Eigen::Vector3d planned_plane(plan.points_O[0].z(), 0.0, 0.0);
  {
    Eigen::Matrix<double, 4, 3> M;
    Eigen::Vector4d r;
    for (int i = 0; i < 4; ++i) {
      M.row(i) << 1.0, plan.points_O[i].x(), plan.points_O[i].y();
      r[i] = plan.points_O[i].z();
    }
    const Eigen::Vector3d c = M.colPivHouseholderQr().solve(r);
    if (c.allFinite()) planned_plane = c;
  }
  for (int s = 0; s < 2; ++s) {
    const auto& pts = side_xyz[s];
    if (pts.size() < static_cast<size_t>(o.min_local_points)) continue;  // plane_ok stays false
    // each pass: the points near the last plane (the planned one first), then the plane through them
    plane[s] = planned_plane;
    std::vector<char> keep(pts.size());
    std::vector<double> res(pts.size());
    for (int pass = 0; pass < 4; ++pass) {
      for (size_t i = 0; i < pts.size(); ++i) res[i] = std::abs(pts[i].z() - plane[s].dot(Eigen::Vector3d(1.0, pts[i].x(), pts[i].y())));
      const double cut = std::max(o.trim_floor_m, 3.0 * 1.4826 * Median(res));
      for (size_t i = 0; i < pts.size(); ++i) keep[i] = res[i] <= cut;
      const int m = static_cast<int>(std::count(keep.begin(), keep.end(), 1));
      if (m < o.min_local_points) {
        plane_ok[s] = false;
        break;
      }
      Eigen::MatrixXd M(m, 3);
      Eigen::VectorXd r(m);
      plane_z_lo[s] = INFINITY, plane_z_hi[s] = -INFINITY;
      for (size_t i = 0, j = 0; i < pts.size(); ++i) {
        if (!keep[i]) continue;
        M.row(j) << 1.0, pts[i].x(), pts[i].y();
        r[j++] = pts[i].z();
        plane_z_lo[s] = std::min(plane_z_lo[s], pts[i].z()), plane_z_hi[s] = std::max(plane_z_hi[s], pts[i].z());
      }
      plane[s] = M.colPivHouseholderQr().solve(r);
      plane_ok[s] = plane[s].allFinite();
    }
  }
  // 6. the thread across the wound's gap, in air: a straight line between
  // the right exit and the left bite (the pulled-through suture spans the
  // gap from hole to hole). Per column between the planned wall points, in
  // the B-scans, the first bright return from above within search_band_m of
  // the planned segment, with air over it and its underside clear of the
  // tissue's surface; per column the highest (the B-scan through the
  // thread's middle); the axis r / cos(slope) below that top; a robust line.
  // Where the thread's arc meets a wall at a shallow angle its crossing is
  // ill-conditioned along the wall, and this line, meeting the wall more
  // steeply, gives the crossing instead (step 7).
  bool gap_ok = false;
  Eigen::Vector2d gap_c(kNaN, kNaN);  // y = c0 + c1 x (O)
  double gap_x_lo = kNaN, gap_x_hi = kNaN;  // where the thread was seen in air
  if (o.gap_line) {
    const Eigen::Vector3d& Pr = plan.points_O[kRightExit];
    const Eigen::Vector3d& Pl = plan.points_O[kLeftBite];
    if (std::abs(Pr.x() - Pl.x()) > 1e-6) {
      const double s_plan = (Pr.y() - Pl.y()) / (Pr.x() - Pl.x());
      const double x_lo = std::min(Pr.x(), Pl.x()), x_hi = std::max(Pr.x(), Pl.x());
      const int band_px = std::max(2, static_cast<int>(std::lround(o.search_band_m / dz)));
      const int clear_px = static_cast<int>(std::lround(2.0 * o.suture_radius_m / dz)) + 2;
      const int half_px = std::max(1, static_cast<int>(std::lround(o.suture_radius_m / dz)));
      std::vector<double> gx, gy;
      for (int a = 0; a < A; ++a) {
        const double x = v.PointO(0, a, 0).x();
        if (x < x_lo || x > x_hi) continue;
        double top_best = INFINITY;
        for (int b = 0; b < B; ++b) {
          if (!std::isfinite(tissue[b][a])) continue;
          const double y_axis = Pl.y() + s_plan * (x - Pl.x());
          const double y_top = y_axis - o.suture_radius_m * std::sqrt(1.0 + s_plan * s_plan);
          const int centre = static_cast<int>(std::lround(y_top / dz));
          const int d0 = std::max(air + 1, centre - band_px);
          const int d1 = std::min({D - 2, centre + band_px, static_cast<int>(std::floor(tissue[b][a])) - clear_px});
          const std::uint8_t* col = v.voxels.data() + (static_cast<size_t>(b) * A + a) * D;
          for (int d = d0; d <= d1; ++d) {
            if (col[d - 1] + col[d] + col[d + 1] < 3 * o.min_brightness) continue;
            if (std::all_of(col + d - air, col + d - 1, [&](std::uint8_t c) { return c < o.min_brightness; })) {
              // the surface is the return's peak, not where its rising
              // edge first passes the threshold (the axial blur puts that
              // above the surface): the brightest mean of three within a
              // suture radius below
              int peak = d, peak_sum = 0;
              for (int e = d; e <= std::min(D - 2, d + half_px); ++e) {
                const int sum = col[e - 1] + col[e] + col[e + 1];
                if (sum > peak_sum) peak_sum = sum, peak = e;
              }
              top_best = std::min(top_best, static_cast<double>(peak));
            }
            break;  // the first bright return from above, in air or not
          }
        }
        if (std::isfinite(top_best)) gx.push_back(x), gy.push_back(top_best * dz);
      }
      // the axis below the tops, with the slope of the line through them
      Eigen::VectorXd c;
      if (static_cast<int>(gx.size()) >= o.min_local_points && FitPolynomial(gx, gy, 1, o.trim_floor_m, &c)) {
        gap_c = Eigen::Vector2d(c[0] + o.suture_radius_m * std::sqrt(1.0 + c[1] * c[1]), c[1]);
        gap_ok = gap_c.allFinite();
        // the stretch over which the fit's own points lie (the trimmed ones left out)
        for (size_t i = 0; i < gx.size(); ++i) {
          if (std::abs(gy[i] - (c[0] + c[1] * gx[i])) > 2.0 * o.trim_floor_m) continue;
          if (!(gx[i] >= gap_x_lo)) gap_x_lo = gx[i];
          if (!(gx[i] <= gap_x_hi)) gap_x_hi = gx[i];
        }
        gap_ok = gap_ok && std::isfinite(gap_x_lo);
      }
    }
  }
  g.gap_line_ok = gap_ok;
  g.gap_line = gap_c;
  // the surface's direction at a point of it (x, y): from its polyline ±50 µm along x
  auto surface_dir = [&](const Eigen::Vector2d& q) {
    const double h = 50e-6;
    const double y0 = surface_at(q.x() - h), y1 = surface_at(q.x() + h);
    if (!std::isfinite(y0) || !std::isfinite(y1)) return Eigen::Vector2d(kNaN, kNaN);
    return Eigen::Vector2d(2.0 * h, y1 - y0).normalized();
  };
  // sin of the angle between a direction and the surface at q
  auto sin_against_surface = [&](const Eigen::Vector2d& dir, const Eigen::Vector2d& q) {
    const Eigen::Vector2d t = surface_dir(q);
    if (!t.allFinite()) return 0.0;
    return std::abs(t.x() * dir.y() - t.y() * dir.x()) / dir.norm();
  };
  // a wall point lies on its own wall: the right exit where the surface
  // rises toward +x (y down: dy/dx < 0), the left bite where it falls
  // (in a narrow V a side's arc also meets the other wall within reach),
  // or where it falls back by at most own_wall_slack_rad (the corner of a
  // floor tilted against the wall, where a relaxed track may come out)
  auto on_own_wall = [&](const Eigen::Vector2d& q, int side) {
    const Eigen::Vector2d t = surface_dir(q);
    if (!t.allFinite()) return true;
    const double slack = std::sin(o.own_wall_slack_rad);
    return side == 0 ? t.y() < slack : t.y() > -slack;
  };
  // a crossing's C-scan place: on the side's plane of the thread (the
  // needle's path is planar; that plane may be tilted against the B-scans),
  // at the crossing; near the surface fewer B-scans show the thread, so the
  // columns there alone say little. Within the z range of the thread points
  // it was fitted to: the points of a short arc, as in a narrow notch, leave
  // the plane's tilt ill-determined, and its extrapolation can leave the
  // image. Without a plane, the z of the thread near it (us, zs), else its column's.
  auto place_z = [&](int side, const Eigen::Vector2d& q, const std::vector<double>& us, const std::vector<double>& zs) {
    double z = z_at_column(std::clamp(static_cast<int>(std::lround((q.x() - v.PointO(0, 0, 0).x()) / v.pattern.LateralStep_m())), 0, A - 1));
    Eigen::VectorXd cz;
    if (plane_ok[side])
      z = std::clamp(plane[side].dot(Eigen::Vector3d(1.0, q.x(), q.y())), plane_z_lo[side], plane_z_hi[side]);
    else if (us.size() >= 3 && FitPolynomial(us, zs, 0, o.trim_floor_m, &cz))
      z = cz[0];
    return z;
  };
  // the gap's thread line where it meets side s's own wall, nearest `near`
  // within `reach`, beyond where the thread was seen in air (the right exit
  // at that stretch's +x end, the left bite at its −x end); NaN if none
  auto gap_crossing = [&](int side, const Eigen::Vector2d& near, double reach) {
    Eigen::Vector2d at(kNaN, kNaN);
    double ad = reach;
    for (size_t i = 1; i < surf.size(); ++i) {
      const double f0 = surf[i - 1].y() - (gap_c[0] + gap_c[1] * surf[i - 1].x());
      const double f1 = surf[i].y() - (gap_c[0] + gap_c[1] * surf[i].x());
      if (!std::isfinite(f0) || !std::isfinite(f1) || (f0 > 0.0) == (f1 > 0.0)) continue;
      const Eigen::Vector2d q = surf[i - 1] + f0 / (f0 - f1) * (surf[i] - surf[i - 1]);
      const double step = 2.0 * v.pattern.LateralStep_m();
      if ((side == 0 ? q.x() < gap_x_hi - step : q.x() > gap_x_lo + step) || !on_own_wall(q, side)) continue;
      if ((q - near).norm() < ad) ad = (q - near).norm(), at = q;
    }
    return at;
  };
  for (int s = 0; s < 2; ++s) {
    const std::vector<Eigen::Vector2d> x = crossings(g.circle[s]);
    // the crossings nearest the plan's two points on this side
    const int outer = s == 0 ? kRightBite : kLeftExit, wall = s == 0 ? kRightExit : kLeftBite;
    for (int which : {outer, wall}) {
      const Eigen::Vector2d target(plan.points_O[which].x(), plan.points_O[which].y());
      Eigen::Vector2d best(kNaN, kNaN);
      double bd = 1e18;
      for (const auto& q : x)
        if ((q - target).norm() < bd && (which != wall || on_own_wall(q, s))) bd = (q - target).norm(), best = q;
      if (!std::isfinite(best.x()) || bd > 1.0e-3) {
        // a wall point whose side's circle does not meet its own wall near
        // the plan (a relaxed track that leaves the circle, meeting a wall
        // at a shallow angle, as in a wide U): the thread across the gap,
        // seen in air, ends at its hole
        const Eigen::Vector2d at = which == wall && gap_ok ? gap_crossing(s, target, 1.0e-3) : Eigen::Vector2d(kNaN, kNaN);
        if (!at.allFinite()) {
          g.message = std::string("the suture's ") + (s == 0 ? "right" : "left") +
                      " arc does not meet the surface near the planned " + SuturePointName(which);
          return g;
        }
        g.from_gap_line[s] = true;
        g.points_O[which] = Eigen::Vector3d(at.x(), at.y(), place_z(s, at, {}, {}));
        continue;
      }
      // refined on the thread within local_fit_m of it: in the frame of the
      // circle's tangent (u) and outward normal (v) there, the thread's
      // course as v(u) = v0 + v1·u − u²/2R (the circle's bend, its offset and
      // turn free, by a robust line), continued to the surface
      const Eigen::Vector2d arc_best = best;  // the arc's own crossing
      const Eigen::Vector2d nv = (best - g.circle[s].head<2>()).normalized(), tu(-nv.y(), nv.x());
      const double R = plan.radius_m;
      // which way along the tangent the tissue lies (the circle under the surface)
      const double probe = 0.1e-3;
      const Eigen::Vector2d ahead = best + probe * tu - probe * probe / (2.0 * R) * nv;
      const double inward = ahead.y() > surface_at(ahead.x()) ? 1.0 : -1.0;
      // the refined course v(u) = c0 + c1·u − u²/2R (the circle's bend kept)
      // and its crossing with the surface nearest u_start within
      // local_reach_m, looked for toward `first` before back; false if none
      auto surface_crossing = [&](const Eigen::VectorXd& c, double u_start, double first, Eigen::Vector2d* at) {
        auto curve = [&](double u) { return Eigen::Vector2d(best + u * tu + (c[0] + c[1] * u - u * u / (2.0 * R)) * nv); };
        auto below = [&](double u) {  // the curve's height under the surface at u
          const Eigen::Vector2d q = curve(u);
          return q.y() - surface_at(q.x());
        };
        const double step = 2e-6;
        for (double r = 0.0; r <= o.local_reach_m; r += step)
          for (double sgn : {first, -first}) {
            const double u0 = u_start + sgn * r, u1 = u_start + sgn * (r + step);
            const double f0 = below(u0), f1 = below(u1);
            if (std::isfinite(f0) && std::isfinite(f1) && (f0 > 0.0) != (f1 > 0.0)) {
              *at = curve(u0 + (u1 - u0) * f0 / (f0 - f1));
              return true;
            }
          }
        return false;
      };
      std::vector<double> us, vs, zs;
      std::vector<Eigen::Vector3d> local;
      std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> seen;
      for (size_t i = 0; i < side_xyz[s].size(); ++i) {
        const Eigen::Vector3d& q = side_xyz[s][i];
        const Eigen::Vector2d d = Eigen::Vector2d(q.x(), q.y()) - best;
        if (d.norm() >= o.local_fit_m) continue;
        local.push_back(q);
        seen.push_back(side_seen[s][i]);
        us.push_back(d.dot(tu));
        vs.push_back(d.dot(nv) + d.dot(tu) * d.dot(tu) / (2.0 * R));
        zs.push_back(q.z());
      }
      Eigen::VectorXd cl;
      // only where the thread measurably leaves the circle there: on a
      // thread that follows it the line's extrapolation to a surface it meets
      // at a shallow angle only adds error
      const bool departs = [&] {
        return !vs.empty() && std::abs(Median(vs)) > o.refine_min_offset_m;
      }();
      // the thread's own end first: its outermost stretch seen (end_window
      // along it from the point nearest the crossing), continued to the
      // surface; the thread is seen to within some tens of µm of its
      // crossings, so this reaches least far
      bool refined = false;
      if (o.local_reach_m > 0.0 && !us.empty()) {
        double w_out = 1e18;
        for (double u : us) w_out = std::min(w_out, inward * u);
        std::vector<size_t> end;
        for (size_t i = 0; i < us.size(); ++i)
          if (inward * us[i] <= w_out + o.end_window_m) end.push_back(i);
        // there the thread's axis lies r / sin θ beyond the surface the beam
        // met, θ against the thread's own direction on that stretch (near
        // its ends the track is no longer the circle)
        std::vector<Eigen::Vector2d> axis;
        for (size_t i : end) axis.emplace_back(local[i].x(), local[i].y());
        for (int it = 0; it < 2 && axis.size() >= 2; ++it) {
          Eigen::Vector2d mean = Eigen::Vector2d::Zero();
          for (const auto& q : axis) mean += q;
          mean /= static_cast<double>(axis.size());
          Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
          for (const auto& q : axis) C += (q - mean) * (q - mean).transpose();
          const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
          const Eigen::Vector3d tau(es.eigenvectors()(0, 1), es.eigenvectors()(1, 1), 0.0);
          for (size_t k = 0; k < end.size(); ++k) {
            const auto& [top, beam] = seen[end[k]];
            const double sin_theta = std::max(o.min_sin_beam_thread, beam.cross(tau).norm());
            const Eigen::Vector3d q = top + o.suture_radius_m / sin_theta * beam;
            axis[k] = Eigen::Vector2d(q.x(), q.y());
          }
        }
        std::vector<double> ue, ve;
        for (const auto& q : axis) {
          const Eigen::Vector2d d = q - best;
          ue.push_back(d.dot(tu));
          ve.push_back(d.dot(nv) + d.dot(tu) * d.dot(tu) / (2.0 * R));
        }
        // a thread that follows the circle there keeps the circle's crossing:
        // continuing a short stretch to a surface it meets at a shallow
        // angle only adds error
        const bool end_departs = [&] {
          if (end.empty()) return false;
          std::vector<double> m;
          for (size_t i : end) m.push_back(std::abs(vs[i]));
          return Median(m) > o.refine_min_offset_m;
        }();
        if (ue.size() >= static_cast<size_t>(o.min_local_points) && !end_departs) refined = true;
        Eigen::VectorXd ce;
        if (!refined && ue.size() >= static_cast<size_t>(o.min_local_points) && FitPolynomial(ue, ve, 1, o.trim_floor_m, &ce)) {
          // from the outermost point, outward first
          Eigen::Vector2d at;
          if (surface_crossing(ce, inward * w_out, -inward, &at)) best = at, refined = true;
        }
      }
      if (!refined && o.local_reach_m > 0.0 && departs && us.size() >= static_cast<size_t>(o.min_local_points) &&
          FitPolynomial(us, vs, 1, o.trim_floor_m, &cl)) {
        // its crossing nearest the circle's
        Eigen::Vector2d at;
        if (surface_crossing(cl, 0.0, 1.0, &at)) best = at;
      }
      // 7. a wall point: the gap's thread line meets the wall where it meets
      // it steeply enough against the arc (gap_line_min_sin_ratio: the
      // thread in air is seen directly; nearest the arc's crossing,
      // within local_reach_m + local_fit_m of it, and beyond where the
      // thread was seen in air: the wall lies outside that stretch, the
      // right exit at its +x end, the left bite at its −x end)
      // (a refinement that carried a wall point onto the other wall, along
      // thread seen over a narrow gap's floor, is undone)
      if (which == wall && !on_own_wall(best, s)) best = arc_best;
      if (which == wall && gap_ok) {
        const Eigen::Vector2d tangent_arc =
            Eigen::Vector2d(-(arc_best.y() - g.circle[s].y()), arc_best.x() - g.circle[s].x()).normalized();
        const double sin_arc = sin_against_surface(tangent_arc, arc_best);
        const Eigen::Vector2d at = gap_crossing(s, arc_best, o.local_reach_m + o.local_fit_m);
        if (at.allFinite() && sin_against_surface(Eigen::Vector2d(1.0, gap_c[1]), at) > o.gap_line_min_sin_ratio * sin_arc) {
          best = at;
          g.from_gap_line[s] = true;
        }
      }
      g.points_O[which] = Eigen::Vector3d(best.x(), best.y(), place_z(s, best, us, zs));
    }
  }
  g.error_O = PointErrors(g.points_O, plan);
  for (int i = 0; i < 4; ++i) g.error_3d_m[i] = g.error_O[i].norm();
  g.ok = true;
  return g;
}

}  // namespace octsuture
