#include "sim/tissue_mesh.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace octsuture::sim {

std::vector<double> GradedNodes(double lo, double hi, double fine_lo, double fine_hi, double fine, double coarse,
                                double growth) {
  if (!(hi > lo) || !(fine > 0.0) || !(coarse >= fine) || !(growth >= 1.0))
    throw std::invalid_argument("GradedNodes: need lo < hi, 0 < fine <= coarse, growth >= 1");
  fine_lo = std::clamp(fine_lo, lo, hi);
  fine_hi = std::clamp(fine_hi, fine_lo, hi);
  std::vector<double> mid;
  const int n_mid = std::max(1, static_cast<int>(std::ceil((fine_hi - fine_lo) / fine - 1e-9)));
  for (int i = 0; i <= n_mid; ++i) mid.push_back(fine_lo + (fine_hi - fine_lo) * i / n_mid);
  if (fine_hi - fine_lo < 1e-15) mid = {fine_lo};
  // outward from one end of the fine zone to the block's edge, then stretched to hit it
  auto grow = [&](double from, double to) {
    std::vector<double> steps;
    const double dir = to > from ? 1.0 : -1.0, span = std::abs(to - from);
    double h = fine, s = 0.0;
    while (s + h < span - 0.5 * h) {
      h = std::min(h * growth, coarse);
      steps.push_back(h);
      s += h;
    }
    std::vector<double> pts;
    if (span < 1e-15) return pts;
    if (steps.empty()) return std::vector<double>{to};
    const double scale = span / s;
    double x = from;
    for (double st : steps) {
      x += dir * st * scale;
      pts.push_back(x);
    }
    pts.back() = to;
    return pts;
  };
  std::vector<double> left = grow(mid.front(), lo), right = grow(mid.back(), hi);
  std::vector<double> out(left.rbegin(), left.rend());
  out.insert(out.end(), mid.begin(), mid.end());
  out.insert(out.end(), right.begin(), right.end());
  return out;
}

HexGrid MeshBlock(const BlockMeshSpec& spec) {
  if (spec.x_nodes.size() < 2 || spec.z_nodes.size() < 2)
    throw std::invalid_argument("MeshBlock: need two or more columns each way");
  HexGrid g;
  g.nx = static_cast<int>(spec.x_nodes.size());
  g.nz = static_cast<int>(spec.z_nodes.size());
  g.x_nodes = spec.x_nodes;
  g.z_nodes = spec.z_nodes;
  // depths of the levels below the top, as fractions of the thickness
  std::vector<double> depth{0.0};
  for (double h = spec.top_spacing_m; depth.back() < spec.thickness_m - 1e-12;) {
    depth.push_back(std::min(depth.back() + h, spec.thickness_m));
    h = std::min(h * spec.growth, spec.bottom_spacing_m);
  }
  if (depth.size() > 2 && spec.thickness_m - depth[depth.size() - 2] < 0.3 * spec.top_spacing_m)
    depth.erase(depth.end() - 2);  // no sliver layer at the bottom
  g.ny = static_cast<int>(depth.size());
  auto top = [&](double x, double z) { return spec.top_height ? spec.top_height(x, z) : 0.0; };
  g.X_T.resize(static_cast<size_t>(g.nx) * g.nz * g.ny);
  for (int k = 0; k < g.nz; ++k)
    for (int i = 0; i < g.nx; ++i) {
      const double x = spec.x_nodes[i], z = spec.z_nodes[k], h = top(x, z);
      if (!(h > -spec.thickness_m) || !(h <= 1e-3))
        throw std::invalid_argument("MeshBlock: top surface height " + std::to_string(h) + " m at x = " +
                                    std::to_string(x) + ", z = " + std::to_string(z) + " is outside the block");
      const double column = h + spec.thickness_m;
      for (int j = 0; j < g.ny; ++j) {
        const double s = 1.0 - depth[g.ny - 1 - j] / spec.thickness_m;  // 0 at the bottom, 1 at the top
        g.X_T[g.Node(i, k, j)] = Eigen::Vector3d(x, -spec.thickness_m + s * column, z);
      }
    }
  // every hex must keep a positive Jacobian at its corners
  g.hex_layer.assign(g.num_hexes(), 0);
  for (int k = 0; k + 1 < g.nz; ++k)
    for (int i = 0; i + 1 < g.nx; ++i)
      for (int j = 0; j + 1 < g.ny; ++j) {
        const int h = g.Hex(i, k, j);
        const auto n = g.HexNodes(h);
        for (int c = 0; c < 8; ++c) {
          const int cx = c ^ 1, cy = c ^ 2, cz = c ^ 4;  // neighbours along each axis
          const double sx = (c & 1) ? -1.0 : 1.0, sy = (c & 2) ? -1.0 : 1.0, sz = (c & 4) ? -1.0 : 1.0;
          const Eigen::Vector3d ex = sx * (g.X_T[n[cx]] - g.X_T[n[c]]), ey = sy * (g.X_T[n[cy]] - g.X_T[n[c]]),
                                ez = sz * (g.X_T[n[cz]] - g.X_T[n[c]]);
          if (!(ex.cross(ey).dot(ez) > 0.0))
            throw std::invalid_argument("MeshBlock: inverted hexahedron near x = " + std::to_string(spec.x_nodes[i]) +
                                        " m, z = " + std::to_string(spec.z_nodes[k]) + " m (surface too steep for the grid)");
        }
        Eigen::Vector3d centre = Eigen::Vector3d::Zero();
        for (int v : n) centre += g.X_T[v] / 8.0;
        const double d = top(centre.x(), centre.z()) - centre.y();
        int layer = 0;
        while (layer < static_cast<int>(spec.layer_depths_m.size()) && d > spec.layer_depths_m[layer]) ++layer;
        g.hex_layer[h] = layer;
      }
  return g;
}

std::array<int, 8> HexGrid::HexNodes(int h) const {
  const int j = h % (ny - 1), ik = h / (ny - 1), i = ik % (nx - 1), k = ik / (nx - 1);
  std::array<int, 8> n;
  for (int c = 0; c < 8; ++c) n[c] = Node(i + (c & 1), k + ((c >> 2) & 1), j + ((c >> 1) & 1));
  return n;
}

std::vector<std::array<int, 3>> HexGrid::TopTriangles() const {
  std::vector<std::array<int, 3>> t;
  const int j = ny - 1;
  for (int k = 0; k + 1 < nz; ++k)
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = Node(i, k, j), b = Node(i + 1, k, j), c = Node(i + 1, k + 1, j), d = Node(i, k + 1, j);
      // x × z points down (−y): wind a → d → c and a → c → b for an upward normal
      t.push_back({a, d, c});
      t.push_back({a, c, b});
    }
  return t;
}

std::vector<int> HexGrid::TopNodes() const {
  std::vector<int> out;
  for (int k = 0; k < nz; ++k)
    for (int i = 0; i < nx; ++i) out.push_back(Node(i, k, ny - 1));
  return out;
}

std::vector<int> HexGrid::BottomNodes() const {
  std::vector<int> out;
  for (int k = 0; k < nz; ++k)
    for (int i = 0; i < nx; ++i) out.push_back(Node(i, k, 0));
  return out;
}

}  // namespace octsuture::sim
