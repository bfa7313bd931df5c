#include "octsuture/perception/wound_analysis.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace octsuture {

const char* LayerSearchName(LayerSearch s) { return s == LayerSearch::kAmal ? "amal" : "shortest_path"; }

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// 1-D Gaussian smoothing with the ends held (samples beyond an end repeat it)
std::vector<double> Smooth(const std::vector<double>& x, double sigma) {
  if (sigma <= 0.0 || x.size() < 2) return x;
  const int r = static_cast<int>(std::ceil(3.0 * sigma));
  std::vector<double> k(2 * r + 1);
  double sum = 0.0;
  for (int i = -r; i <= r; ++i) sum += k[i + r] = std::exp(-0.5 * i * i / (sigma * sigma));
  for (double& v : k) v /= sum;
  const int n = static_cast<int>(x.size());
  std::vector<double> y(n, 0.0);
  for (int i = 0; i < n; ++i)
    for (int j = -r; j <= r; ++j) y[i] += k[j + r] * x[std::clamp(i + j, 0, n - 1)];
  return y;
}

struct HeapItem {
  float priority;
  int node;
  bool operator>(const HeapItem& o) const { return priority > o.priority; }
};

}  // namespace

LayerResult FindTopLayer(const std::uint8_t* image, int depth, int ascans, double pixel_m, double step_m,
                         const WoundAnalysisOptions& o) {
  if (depth < 8 || ascans < 8) throw std::invalid_argument("wound analysis: the B-scan is too small");
  const int sa = std::max(1, o.graph_step_ascans), sd = std::max(1, o.graph_step_depth);
  const int C = (ascans + sa - 1) / sa, R = (depth + sd - 1) / sd;
  // the coarse image (block means), blurred, and its dark-to-light gradient
  const cv::Mat full(ascans, depth, CV_8U, const_cast<std::uint8_t*>(image));
  cv::Mat coarse;
  cv::resize(full, coarse, cv::Size(R, C), 0, 0, cv::INTER_AREA);
  coarse.convertTo(coarse, CV_32F);
  const double sigma = o.image_blur_sigma_px / sd;  // in coarse depth pixels; laterally the same in A-scans
  cv::GaussianBlur(coarse, coarse, cv::Size(0, 0), std::max(0.3, sigma), std::max(0.3, o.image_blur_sigma_px / sa));
  // step edges: the mean over a window below (or beside) against the mean
  // over one above; a thin bright line (the sample's autocorrelation, the
  // reference's residue) answers far less than a boundary with tissue behind it
  const int kd = std::max(1, static_cast<int>(std::lround(o.step_window_depth_m / (sd * pixel_m)))) | 1;
  const int ka = std::max(1, static_cast<int>(std::lround(o.step_window_lateral_m / (sa * step_m)))) | 1;
  cv::Mat box_d, box_a;
  cv::blur(coarse, box_d, cv::Size(kd, 1), cv::Point(-1, -1), cv::BORDER_REPLICATE);
  cv::blur(coarse, box_a, cv::Size(1, ka), cv::Point(-1, -1), cv::BORDER_REPLICATE);
  const int hd = (kd + 1) / 2, ha = (ka + 1) / 2;
  std::vector<float> g(static_cast<size_t>(C) * R);
  float gmax = 0.0f;
  for (int c = 0; c < C; ++c) {
    const float* bd = box_d.ptr<float>(c);
    const float* a_lo = box_a.ptr<float>(std::max(0, c - ha));
    const float* a_hi = box_a.ptr<float>(std::min(C - 1, c + ha));
    for (int r = 0; r < R; ++r) {
      const float d = std::max(0.0f, bd[std::min(R - 1, r + hd)] - bd[std::max(0, r - hd)]);
      const float a = a_hi[r] - a_lo[r];
      const float v = std::sqrt(d * d + a * a);
      g[static_cast<size_t>(c) * R + r] = v;
      gmax = std::max(gmax, v);
    }
  }
  // the metal-free surface's specular line is far brighter than a steep
  // wall's edge: g saturates at a fraction of the largest gradient, so that
  // walls and the top surface both count as boundary
  const float gref = gmax > 0.0f ? static_cast<float>(o.gradient_saturation) * gmax : 1.0f;
  for (float& v : g) v = std::min(1.0f, v / gref);

  // best-first search from every node of the first column to any of the last
  const int N = C * R;
  const bool amal = o.search == LayerSearch::kAmal;
  std::vector<float> W(N, std::numeric_limits<float>::infinity()), P(N, std::numeric_limits<float>::infinity());
  std::vector<int> n_edges(N, 0), parent(N, -1);
  std::vector<char> done(N, 0);
  std::vector<float> len_pow;  // n^x
  if (amal) {
    len_pow.resize(static_cast<size_t>(N) + 2);
    for (size_t n = 0; n < len_pow.size(); ++n) len_pow[n] = static_cast<float>(std::pow(static_cast<double>(n), o.amal_exponent));
  }
  std::vector<HeapItem> heap;
  heap.reserve(static_cast<size_t>(N));
  for (int r = 0; r < R; ++r) {
    W[r] = 0.0f;
    P[r] = 0.0f;
    heap.push_back({0.0f, r});
  }
  std::make_heap(heap.begin(), heap.end(), std::greater<>());
  const float wmin = static_cast<float>(o.min_edge_weight);
  int target = -1, settled = 0;
  static constexpr int kDc[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
  static constexpr int kDr[8] = {-1, 0, 1, -1, 1, -1, 0, 1};
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), std::greater<>());
    const HeapItem it = heap.back();
    heap.pop_back();
    const int u = it.node;
    if (done[u] || it.priority > P[u]) continue;
    done[u] = 1;
    ++settled;
    const int cu = u / R, ru = u % R;
    if (cu == C - 1) {
      target = u;
      break;
    }
    const float gu = g[u];
    for (int k = 0; k < 8; ++k) {
      const int c = cu + kDc[k], r = ru + kDr[k];
      if (c < 0 || c >= C || r < 0 || r >= R) continue;
      const int v = c * R + r;
      if (done[v]) continue;
      const float w = 2.0f - (gu + g[v]) + wmin;
      const float Wv = W[u] + w;
      const int nv = n_edges[u] + 1;
      const float pv = amal ? Wv / len_pow[nv] : Wv;
      if (pv < P[v]) {
        P[v] = pv;
        W[v] = Wv;
        n_edges[v] = nv;
        parent[v] = u;
        heap.push_back({pv, v});
        std::push_heap(heap.begin(), heap.end(), std::greater<>());
      }
    }
  }
  LayerResult res;
  res.settled = settled;
  if (target < 0) return res;
  res.cost = P[target];
  res.edges = n_edges[target];
  std::vector<int> nodes;
  for (int u = target; u >= 0; u = parent[u]) nodes.push_back(u);
  std::reverse(nodes.begin(), nodes.end());
  std::vector<int> row_lo(C, std::numeric_limits<int>::max()), row_hi(C, -1);
  for (int u : nodes) {
    const int c = u / R, r = u % R;
    res.path_px.emplace_back((c + 0.5) * sa - 0.5, (r + 0.5) * sd - 0.5);
    row_lo[c] = std::min(row_lo[c], r);
    row_hi[c] = std::max(row_hi[c], r);
  }
  // the layer at full resolution: within the depths the path spans in this
  // coarse column and its neighbours (a steep wall's path runs beside it),
  // the first strong rise of the A-scan (smoothed 1-2-1) from above, at
  // least half the window's strongest: the boundary the beam meets first
  res.layer_px.assign(ascans, kNaN);
  std::vector<float> s(depth);
  for (int a = 0; a < ascans; ++a) {
    const int c = std::min(a / sa, C - 1);
    int lo = std::numeric_limits<int>::max(), hi = -1;
    for (int cc = std::max(0, c - 1); cc <= std::min(C - 1, c + 1); ++cc)
      lo = std::min(lo, row_lo[cc]), hi = std::max(hi, row_hi[cc]);
    if (hi < 0) continue;
    const std::uint8_t* col = image + static_cast<size_t>(a) * depth;
    // (the path lies anywhere in the band where g saturates, a few coarse
    // rows either side of the boundary)
    constexpr int kStep = 4;  // the rise: mean over kStep pixels below less the mean over kStep above
    const int d0 = std::max(kStep + 1, lo * sd - 3 * sd), d1 = std::min(depth - kStep - 2, (hi + 1) * sd + 3 * sd);
    if (d1 <= d0) continue;
    for (int d = d0 - kStep - 1; d <= std::min(depth - 2, d1 + kStep + 1 + o.peak_search_px); ++d)
      s[d] = 0.25f * col[d - 1] + 0.5f * col[d] + 0.25f * col[d + 1];
    auto rise = [&](int d) {
      float up = 0.0f, down = 0.0f;
      for (int k = 1; k <= kStep; ++k) up += s[d - k], down += s[d + k - 1];
      return (down - up) / kStep;
    };
    float max_rise = 0.0f;
    for (int d = d0; d <= d1; ++d) max_rise = std::max(max_rise, rise(d));
    if (max_rise <= 0.0f) continue;
    int best = -1;
    for (int d = d0; d <= d1; ++d)
      if (rise(d) >= 0.5f * max_rise) {
        // then to the steepest single-pixel rise of that edge
        best = d - 1;
        for (int k = d - 1; k <= std::min(d + kStep, depth - 3); ++k)
          if (s[k + 1] - s[k - 1] > s[best + 1] - s[best - 1]) best = k;
        break;
      }
    if (best < 0) continue;
    // the surface itself is the peak just below the steepest rise: a strong
    // return's log-compressed skirt rises a few pixels before it
    int peak = -1;
    for (int d = best; d <= std::min(best + o.peak_search_px, depth - 3); ++d)
      if (s[d] >= s[d - 1] && s[d] > s[d + 1]) {
        peak = d;
        break;
      }
    if (peak < 0) {
      res.layer_px[a] = best;
      continue;
    }
    const float den = s[peak - 1] - 2.0f * s[peak] + s[peak + 1];
    const double off = den < 0.0f ? std::clamp(0.5 * (s[peak - 1] - s[peak + 1]) / den, -0.5, 0.5) : 0.0;
    res.layer_px[a] = peak + off;
  }
  return res;
}

Eigen::Vector3d WoundAnalysis::LtoO(const Eigen::Vector2d& p_L) const {
  const double c = std::cos(level_angle_rad), s = std::sin(level_angle_rad);
  // x_L along the B-scan, y_L up = −depth
  const Eigen::Vector2d p_B = level_origin_m + Eigen::Vector2d(c * p_L.x() + s * p_L.y(), s * p_L.x() - c * p_L.y());
  return origin_O + p_B.x() * along_O + p_B.y() * depth_O;
}

Eigen::Vector2d WoundAnalysis::OtoL(const Eigen::Vector3d& p_O) const {
  const Eigen::Vector3d d = p_O - origin_O;
  const Eigen::Vector2d q = Eigen::Vector2d(d.dot(along_O), d.dot(depth_O)) - level_origin_m;
  const double c = std::cos(level_angle_rad), s = std::sin(level_angle_rad);
  return {c * q.x() + s * q.y(), s * q.x() - c * q.y()};
}

double WoundAnalysis::HeightAt(double x) const {
  if (height_m.empty() || step_m <= 0.0) return kNaN;
  const double f = (x - x0_m) / step_m;
  if (f < 0.0 || f > static_cast<double>(height_m.size() - 1)) return kNaN;
  const size_t i = std::min(static_cast<size_t>(f), height_m.size() - 2);
  const double t = f - static_cast<double>(i);
  return (1.0 - t) * height_m[i] + t * height_m[i + 1];
}

WoundAnalysis AnalyzeWound(const Volume8& v, int bscan, const WoundAnalysisOptions& o) {
  if (bscan < 0 || bscan >= v.bscans) throw std::invalid_argument("wound analysis: no B-scan " + std::to_string(bscan));
  WoundAnalysis res;
  res.search = o.search;
  const int A = v.ascans, D = v.depth;
  const std::uint8_t* img = v.voxels.data() + static_cast<size_t>(bscan) * A * D;
  // the plane's geometry
  res.origin_O = v.PointO(0, 0, bscan);
  const double step = (v.PointO(0, A - 1, bscan) - res.origin_O).norm() / std::max(1, A - 1);
  res.along_O = (v.PointO(0, A - 1, bscan) - res.origin_O).normalized();
  res.depth_O = Eigen::Vector3d::UnitY();
  const double dz = v.depth_pixel_m;
  res.depth_pixel_m = dz;

  const LayerResult layer = FindTopLayer(img, D, A, dz, step, o);
  res.path_px = layer.path_px;
  res.path_cost = layer.cost;
  res.path_edges = layer.edges;
  res.settled_nodes = layer.settled;
  res.layer_px = layer.layer_px;
  if (layer.path_px.empty()) {
    res.message = "no top layer found in the B-scan";
    return res;
  }
  // B-plane points (m): along, depth
  std::vector<Eigen::Vector2d> pts;
  for (int a = 0; a < A; ++a)
    if (std::isfinite(res.layer_px[a])) pts.emplace_back(a * step, res.layer_px[a] * dz);
  if (pts.size() < 16) {
    res.message = "the top layer covers too few A-scans";
    return res;
  }
  // 2. the unwounded surface's line: depth = c0 + c1 · along, refitted
  // without the points well below it (the wound)
  std::vector<char> use(pts.size(), 1);
  double c0 = 0.0, c1 = 0.0;
  for (int iter = 0; iter < 12; ++iter) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0;
    for (size_t i = 0; i < pts.size(); ++i)
      if (use[i]) {
        sx += pts[i].x(), sy += pts[i].y(), sxx += pts[i].x() * pts[i].x(), sxy += pts[i].x() * pts[i].y(), n += 1;
      }
    const double det = n * sxx - sx * sx;
    if (n < 8 || det <= 0.0) break;
    c1 = (n * sxy - sx * sy) / det;
    c0 = (sy - c1 * sx) / n;
    bool changed = false;
    for (size_t i = 0; i < pts.size(); ++i) {
      const char u = (pts[i].y() - (c0 + c1 * pts[i].x())) * std::cos(std::atan(c1)) < o.level_band_m;
      changed = changed || u != use[i];
      use[i] = u;
    }
    if (!changed) break;
  }
  res.level_angle_rad = std::atan(c1);
  res.level_origin_m = Eigen::Vector2d(0.0, c0);
  // levelled points, x_L increasing along the B-scan
  std::vector<Eigen::Vector2d> lev;
  for (const auto& p : pts) {
    const double c = std::cos(res.level_angle_rad), s = std::sin(res.level_angle_rad);
    const Eigen::Vector2d q = p - res.level_origin_m;
    lev.emplace_back(c * q.x() + s * q.y(), s * q.x() - c * q.y());
  }
  // resampled at the A-scan step as the upper envelope of the levelled
  // layer: the rotation turns a wall that is vertical in the image (along
  // the beam) past the vertical, and what a beam of the levelled frame meets
  // first is the highest point over each x
  res.step_m = step;
  double xmin = lev.front().x(), xmax = lev.front().x();
  for (const auto& p : lev) xmin = std::min(xmin, p.x()), xmax = std::max(xmax, p.x());
  res.x0_m = xmin;
  const int n = static_cast<int>(std::floor((xmax - xmin) / step)) + 1;
  res.height_m.assign(n, -std::numeric_limits<double>::infinity());
  for (size_t k = 0; k + 1 < lev.size(); ++k) {
    const Eigen::Vector2d& p = lev[k];
    const Eigen::Vector2d& q = lev[k + 1];
    const double xa = std::min(p.x(), q.x()), xb = std::max(p.x(), q.x());
    for (int i = static_cast<int>(std::ceil((xa - xmin) / step - 1e-9)); i < n && res.x0_m + i * step <= xb + 1e-12; ++i) {
      const double x = res.x0_m + i * step;
      const double t = xb > xa ? (x - p.x()) / (q.x() - p.x()) : 0.0;
      res.height_m[i] = std::max(res.height_m[i], p.y() + std::clamp(t, 0.0, 1.0) * (q.y() - p.y()));
    }
  }
  for (int i = 0; i < n; ++i)  // a gap (A-scans without a layer): the previous value
    if (!std::isfinite(res.height_m[i])) res.height_m[i] = i > 0 ? res.height_m[i - 1] : lev.front().y();
  // 3. the paper's smoothing, gradient and thresholds
  res.smooth_m = Smooth(res.height_m, o.smooth_sigma_px);
  res.gradient_um.assign(n, 0.0);
  for (int i = 1; i + 1 < n; ++i) res.gradient_um[i] = 0.5e6 * (res.smooth_m[i + 1] - res.smooth_m[i - 1]);
  // the wound: the deepest excursion of the smoothed layer below the level
  // band that has level surface on both sides (a drop at the B-scan's end,
  // such as the block's edge, is not a wound)
  int best_lo = -1, best_hi = -1;
  double best_depth = 0.0;
  for (int i = 0; i < n;) {
    if (res.smooth_m[i] >= -o.level_band_m) {
      ++i;
      continue;
    }
    int j = i;
    double deepest = 0.0;
    while (j < n && res.smooth_m[j] < -o.level_band_m) deepest = std::max(deepest, -res.smooth_m[j++]);
    if (i > 0 && j < n && deepest > best_depth) best_depth = deepest, best_lo = i, best_hi = j - 1;
    i = j;
  }
  if (best_lo < 0) {
    res.message = "no wound in the B-scan: the levelled top layer has no valley with unwounded surface on both sides";
    return res;
  }
  // the paper's rule within it: from 3σ outside the valley, the first sample
  // inward past the threshold
  const int reach = static_cast<int>(std::ceil(3.0 * o.smooth_sigma_px));
  int is = -1, ie = -1;
  for (int i = std::max(1, best_lo - reach); i <= best_hi; ++i)
    if (res.gradient_um[i] < o.start_threshold) {
      is = i;
      break;
    }
  for (int i = std::min(n - 2, best_hi + reach); i >= best_lo; --i)
    if (res.gradient_um[i] > o.end_threshold) {
      ie = i;
      break;
    }
  if (is < 0 || ie < 0 || ie <= is) {
    res.message = "no wound in the B-scan: the levelled top layer never falls and rises past the gradient thresholds";
    return res;
  }
  auto point = [&](double x_L, double y_L) {
    WoundPoint w;
    w.p_L = Eigen::Vector2d(x_L, y_L);
    w.p_O = res.LtoO(w.p_L);
    const Eigen::Vector3d d = w.p_O - res.origin_O;
    w.ascan = d.dot(res.along_O) / step;
    w.depth_px = d.dot(res.depth_O) / dz;
    return w;
  };
  auto x_at = [&](double i) { return res.x0_m + i * step; };
  res.start_threshold = point(x_at(is), res.smooth_m[is]);
  res.end_threshold = point(x_at(ie), res.smooth_m[ie]);
  // 4. the rims where the level surface meets the wall, and the deepest point
  const std::vector<double> fine = Smooth(res.height_m, o.deep_sigma_px);
  double x_start = x_at(is), x_end = x_at(ie);
  if (o.refine_rims) {
    auto rim = [&](int i_thr, int dir) -> double {
      // first sample, from 3σ outside the threshold point inward, below −rim_drop
      int i = std::clamp(i_thr - dir * reach, 0, n - 1);
      while (i >= 0 && i < n && res.height_m[i] > -o.rim_drop_m) i += dir;
      if (i < 0 || i >= n) return x_at(i_thr);
      // the wall's line over the next rim_fit_depth_m
      double sx = 0, sy = 0, sxx = 0, sxy = 0, m = 0;
      for (int j = i; j >= 0 && j < n && res.height_m[j] > -o.rim_drop_m - o.rim_fit_depth_m; j += dir) {
        const double x = x_at(j), y = res.height_m[j];
        sx += x, sy += y, sxx += x * x, sxy += x * y, m += 1;
      }
      const double x_in = x_at(i), x_out = x_at(i - dir);  // first wall sample and the last level one
      if (m < 2) return 0.5 * (x_in + x_out);  // a vertical wall
      const double det = m * sxx - sx * sx;
      if (det <= 0.0) return 0.5 * (x_in + x_out);
      const double b = (m * sxy - sx * sy) / det, a = (sy - b * sx) / m;
      if (b * dir >= 0.0) return 0.5 * (x_in + x_out);
      const double x0 = -a / b;  // where the wall's line reaches the level
      const double lo = x_in - dir * (o.rim_drop_m + o.rim_fit_depth_m) / std::abs(b);
      return dir > 0 ? std::clamp(x0, std::min(lo, x_out), x_in) : std::clamp(x0, x_in, std::max(lo, x_out));
    };
    x_start = rim(is, +1);
    x_end = rim(ie, -1);
  }
  res.start = point(x_start, 0.0);
  res.end = point(x_end, 0.0);
  const int i0 = std::clamp(static_cast<int>(std::ceil((x_start - res.x0_m) / step)), 0, n - 1);
  const int i1 = std::clamp(static_cast<int>(std::floor((x_end - res.x0_m) / step)), 0, n - 1);
  int id = i0;
  for (int i = i0; i <= i1; ++i)
    if (fine[i] < fine[id]) id = i;
  res.deepest = point(x_at(id), fine[id]);
  res.depth_m = -fine[id];
  res.width_m = x_end - x_start;
  if (res.depth_m < o.min_wound_depth_m) {
    res.message = "no wound in the B-scan: its deepest point is " + std::to_string(res.depth_m * 1e3) +
                  " mm below the surface";
    return res;
  }
  res.ok = true;
  return res;
}

}  // namespace octsuture
