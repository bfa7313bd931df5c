#include "sim/tissue_fem.h"

#include "octsuture/clones.h"
#include "octsuture/oct/oct.h"
#include "sim/large_alloc.h"

#include <algorithm>
#include <array>
#include <functional>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/SparseCholesky>
#ifdef OCTSUTURE_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif

#ifdef OCTSUTURE_HAVE_OPENBLAS
extern "C" void openblas_set_num_threads(int);
#endif

namespace octsuture::sim {
namespace {

// CHOLMOD's dense kernels (OpenBLAS's) on the calling thread alone. OpenBLAS
// otherwise takes a thread per core (or OPENBLAS_NUM_THREADS), and its idle
// threads spin, taking the core the OCT's and the factorisation's threads
// want: a trial on a loaded machine ran its stitch several times slower. The
// factors here are small enough that one thread loses nothing. (The same
// bytes on every machine also need OpenBLAS set up for one thread as it
// loads: the command line sees to that.)
void SerialBlas() {
#ifdef OCTSUTURE_HAVE_OPENBLAS
  static std::once_flag once;
  std::call_once(once, [] { openblas_set_num_threads(1); });
#endif
}

// natural coordinates of corner c
inline Eigen::Vector3d Corner(int c) { return {(c & 1) ? 1.0 : -1.0, (c & 2) ? 1.0 : -1.0, (c & 4) ? 1.0 : -1.0}; }

// ∂N_c/∂ξ, (8 x 3)
Eigen::Matrix<double, 8, 3> ShapeGradient(const Eigen::Vector3d& xi) {
  Eigen::Matrix<double, 8, 3> G;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d s = Corner(c);
    const double a = 1.0 + s.x() * xi.x(), b = 1.0 + s.y() * xi.y(), d = 1.0 + s.z() * xi.z();
    G(c, 0) = 0.125 * s.x() * b * d;
    G(c, 1) = 0.125 * a * s.y() * d;
    G(c, 2) = 0.125 * a * b * s.z();
  }
  return G;
}

using Matrix24d = Eigen::Matrix<double, 24, 24>;

Matrix24d HexStiffness(const std::array<Eigen::Vector3d, 8>& X, const ElasticMaterial& m) {
  const double E = m.youngs_modulus_pa, nu = m.poisson_ratio;
  const double mu = E / (2.0 * (1.0 + nu));
  const double kappa = E / (3.0 * (1.0 - 2.0 * nu));
  // deviatoric elasticity in Voigt form, engineering shear strains
  Eigen::Matrix<double, 6, 6> Ddev = Eigen::Matrix<double, 6, 6>::Zero();
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) Ddev(a, b) = 2.0 * mu * ((a == b ? 1.0 : 0.0) - 1.0 / 3.0);
  for (int a = 3; a < 6; ++a) Ddev(a, a) = mu;

  Matrix24d K = Matrix24d::Zero();
  Eigen::Matrix<double, 24, 1> bbar = Eigen::Matrix<double, 24, 1>::Zero();
  double volume = 0.0;
  const double g = 1.0 / std::sqrt(3.0);
  for (int q = 0; q < 8; ++q) {
    const Eigen::Vector3d xi = g * Corner(q);
    const Eigen::Matrix<double, 8, 3> dNdxi = ShapeGradient(xi);
    Eigen::Matrix3d J = Eigen::Matrix3d::Zero();  // J_ab = ∂x_a/∂ξ_b
    for (int c = 0; c < 8; ++c) J += X[c] * dNdxi.row(c);
    const double detJ = J.determinant();
    if (!(detJ > 0.0)) throw std::runtime_error("tissue FEM: inverted hexahedron");
    const Eigen::Matrix<double, 8, 3> dNdx = dNdxi * J.inverse();
    Eigen::Matrix<double, 6, 24> B = Eigen::Matrix<double, 6, 24>::Zero();
    for (int c = 0; c < 8; ++c) {
      const double nx = dNdx(c, 0), ny = dNdx(c, 1), nz = dNdx(c, 2);
      B(0, 3 * c) = nx;
      B(1, 3 * c + 1) = ny;
      B(2, 3 * c + 2) = nz;
      B(3, 3 * c) = ny, B(3, 3 * c + 1) = nx;      // γ_xy
      B(4, 3 * c + 1) = nz, B(4, 3 * c + 2) = ny;  // γ_yz
      B(5, 3 * c) = nz, B(5, 3 * c + 2) = nx;      // γ_zx
      bbar.segment<3>(3 * c) += dNdx.row(c).transpose() * detJ;
    }
    K += B.transpose() * Ddev * B * detJ;
    volume += detJ;
  }
  bbar /= volume;
  K += kappa * volume * bbar * bbar.transpose();
  return K;
}

}  // namespace

std::array<double, 8> HexShape(const Eigen::Vector3d& xi) {
  std::array<double, 8> N;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d s = Corner(c);
    N[c] = 0.125 * (1.0 + s.x() * xi.x()) * (1.0 + s.y() * xi.y()) * (1.0 + s.z() * xi.z());
  }
  return N;
}

Eigen::Vector3d RestPosition(const HexGrid& grid, const GridPoint& p) {
  const auto n = grid.HexNodes(p.hex);
  const auto N = HexShape(p.xi);
  Eigen::Vector3d X = Eigen::Vector3d::Zero();
  for (int c = 0; c < 8; ++c) X += N[c] * grid.X_T[n[c]];
  return X;
}

GridPoint LocatePoint(const HexGrid& grid, const Eigen::Vector3d& X_in, bool clamp) {
  Eigen::Vector3d X = X_in;
  if (clamp) {
    X.x() = std::clamp(X.x(), grid.x_nodes.front(), grid.x_nodes.back());
    X.z() = std::clamp(X.z(), grid.z_nodes.front(), grid.z_nodes.back());
  }
  // Columns are vertical lines, so x depends on ξ alone and z on ζ alone;
  // y blends the column heights bilinearly in (ξ, ζ) and linearly in η: the
  // inverse is closed-form.
  auto find = [](const std::vector<double>& v, double x) {
    if (x < v.front() || x > v.back()) return -1;
    const auto it = std::upper_bound(v.begin(), v.end(), x);
    return std::clamp(static_cast<int>(it - v.begin()) - 1, 0, static_cast<int>(v.size()) - 2);
  };
  const int i = find(grid.x_nodes, X.x()), k = find(grid.z_nodes, X.z());
  if (i < 0 || k < 0) return {};
  const double xi = 2.0 * (X.x() - grid.x_nodes[i]) / (grid.x_nodes[i + 1] - grid.x_nodes[i]) - 1.0;
  const double zeta = 2.0 * (X.z() - grid.z_nodes[k]) / (grid.z_nodes[k + 1] - grid.z_nodes[k]) - 1.0;
  const double w00 = 0.25 * (1 - xi) * (1 - zeta), w10 = 0.25 * (1 + xi) * (1 - zeta);
  const double w01 = 0.25 * (1 - xi) * (1 + zeta), w11 = 0.25 * (1 + xi) * (1 + zeta);
  auto height = [&](int j) {
    return w00 * grid.X_T[grid.Node(i, k, j)].y() + w10 * grid.X_T[grid.Node(i + 1, k, j)].y() +
           w01 * grid.X_T[grid.Node(i, k + 1, j)].y() + w11 * grid.X_T[grid.Node(i + 1, k + 1, j)].y();
  };
  double below = height(0);
  if (clamp) X.y() = std::clamp(X.y(), below, height(grid.ny - 1));
  if (X.y() < below) return {};
  for (int j = 0; j + 1 < grid.ny; ++j) {
    const double above = height(j + 1);
    if (X.y() <= above) {
      const double eta = 2.0 * (X.y() - below) / (above - below) - 1.0;
      return {grid.Hex(i, k, j), Eigen::Vector3d(xi, std::clamp(eta, -1.0, 1.0), zeta)};
    }
    below = above;
  }
  return {};
}

#ifdef OCTSUTURE_HAVE_CHOLMOD
namespace {

// The dense part of the supernodal solves, on a supernode's block of L
// (column-major, nsrow × nscol, the lower triangle of its diagonal block on
// top) and its rows g of k right-hand sides (nsrow each, one after another).
// Each column of L is read once for all k, from the cache after the first
// (OCTSUTURE_CLONES).

// four doubles, loaded and stored at any alignment (lane by lane the same
// sums on every CPU: two SSE halves without AVX)
typedef double V4 __attribute__((vector_size(32), aligned(8)));
// how far ahead of its reads a column is fetched (doubles): L is read
// once a solve, from memory, faster fetched ahead than found by the CPU
constexpr int kPrefetch = 512;

// g_i −= l_i · gj_r, rows i0 … i1 − 1, for R right-hand sides (stride apart)
template <int R>
inline __attribute__((always_inline)) void Axpys(const double* l, int i0, int i1, const double* gj, double* g, int stride) {
  int i = i0;
  for (; i + 4 <= i1; i += 4) {
    __builtin_prefetch(l + i + kPrefetch);
    const V4 li = *reinterpret_cast<const V4*>(l + i);
    for (int r = 0; r < R; ++r) *reinterpret_cast<V4*>(g + static_cast<size_t>(r) * stride + i) -= li * gj[r];
  }
  for (; i < i1; ++i)
    for (int r = 0; r < R; ++r) g[static_cast<size_t>(r) * stride + i] -= l[i] * gj[r];
}

// the dot products of rows i0 … i1 − 1 of a column l of L with R right-hand
// sides (stride apart), each in eight interleaved parts
template <int R>
inline __attribute__((always_inline)) void Dots(const double* l, int i0, int i1, const double* g, int stride, double* out) {
  V4 acc[R][2];
  for (int r = 0; r < R; ++r) acc[r][0] = acc[r][1] = V4{0, 0, 0, 0};
  int i = i0;
  for (; i + 8 <= i1; i += 8) {
    __builtin_prefetch(l + i + kPrefetch);
    const V4 l0 = *reinterpret_cast<const V4*>(l + i), l1 = *reinterpret_cast<const V4*>(l + i + 4);
    for (int r = 0; r < R; ++r) {
      const double* gr = g + static_cast<size_t>(r) * stride + i;
      acc[r][0] += l0 * *reinterpret_cast<const V4*>(gr);
      acc[r][1] += l1 * *reinterpret_cast<const V4*>(gr + 4);
    }
  }
  for (int r = 0; r < R; ++r) {
    const double* gr = g + static_cast<size_t>(r) * stride;
    const V4 a = acc[r][0] + acc[r][1];
    double sum = (a[0] + a[2]) + (a[1] + a[3]);
    for (int t = i; t < i1; ++t) sum += l[t] * gr[t];
    out[r] = sum;
  }
}

// the column's work for all k right-hand sides, four at a time, while the
// column is in the cache
#define OCTSUTURE_EACH_BLOCK(F, ...)                                       \
  do {                                                                     \
    int c = 0;                                                             \
    for (; c + 4 <= k; c += 4) F<4>(__VA_ARGS__);                          \
    if (k - c == 3) F<3>(__VA_ARGS__);                                     \
    if (k - c == 2) F<2>(__VA_ARGS__);                                     \
    if (k - c == 1) F<1>(__VA_ARGS__);                                     \
  } while (0)

// forward: for each column j, g_j /= L_jj, then g_i −= L_ij g_j below it
OCTSUTURE_CLONES void SupernodeForward(const double* L, int nsrow, int nscol, int k, double* g, double* gj) {
  for (int j = 0; j < nscol; ++j) {
    const double* l = L + static_cast<size_t>(j) * nsrow;
    for (int r = 0; r < k; ++r) {
      double* gr = g + static_cast<size_t>(r) * nsrow;
      gj[r] = gr[j] = gr[j] / l[j];
    }
    OCTSUTURE_EACH_BLOCK(Axpys, l, j + 1, nsrow, gj + c, g + static_cast<size_t>(c) * nsrow, nsrow);
  }
}

// back (Lᵀ): for each column j from the last, g_j = (g_j − Σ_{i>j} L_ij g_i) / L_jj.
// The rows below the diagonal block hold the ancestors' values, known
// already: their part of every column's sum is taken first, the block read
// front to back, then the triangle's from the last column (t: k × nscol of
// work space, d: k)
OCTSUTURE_CLONES void SupernodeBack(const double* L, int nsrow, int nscol, int k, double* g, double* t, double* d) {
  for (int j = 0; j < nscol; ++j)  // (0 where no rows lie below the block)
    OCTSUTURE_EACH_BLOCK(Dots, L + static_cast<size_t>(j) * nsrow, nscol, nsrow, g + static_cast<size_t>(c) * nsrow, nsrow,
                         t + static_cast<size_t>(j) * k + c);
  for (int j = nscol - 1; j >= 0; --j) {
    const double* l = L + static_cast<size_t>(j) * nsrow;
    OCTSUTURE_EACH_BLOCK(Dots, l, j + 1, nscol, g + static_cast<size_t>(c) * nsrow, nsrow, d + c);
    const double* tj = t + static_cast<size_t>(j) * k;
    for (int r = 0; r < k; ++r) {
      double* gr = g + static_cast<size_t>(r) * nsrow;
      gr[j] = (gr[j] - (d[r] + tj[r])) / l[j];
    }
  }
}

#undef OCTSUTURE_EACH_BLOCK

}  // namespace
#endif

struct ElasticSolver::Factor {
#ifdef OCTSUTURE_HAVE_CHOLMOD
  struct LLT : Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>> {
    cholmod_factor* factor() const { return m_cholmodFactor; }
  };
  LLT llt;
  // the supernodal elimination tree (empty unless the factor is supernodal):
  // the supernode of each permuted column, each supernode's parent (−1 at a
  // root), and the inverse of the fill-reducing permutation
  std::vector<int> col_super, parent, iperm;
  int max_nsrow = 0, max_nscol = 0;
  // the back solve's order: the supernodes from the roots down (top, each
  // before its children), then two groups of whole subtrees, one a thread,
  // of about the same size (each group's supernodes from the last)
  std::vector<int> top;
  std::array<std::vector<int>, 2> group;
  void Schedule() {
    const cholmod_factor* L = llt.factor();
    const int ns = static_cast<int>(parent.size());
    const int* super = static_cast<const int*>(L->super);
    const int* pi = static_cast<const int*>(L->pi);
    std::vector<double> subtree(ns);
    std::vector<std::vector<int>> children(ns);
    double total = 0.0;
    for (int q = 0; q < ns; ++q) {  // (a supernode's children come before it)
      const double own = static_cast<double>(pi[q + 1] - pi[q]) * (super[q + 1] - super[q]);
      subtree[q] += own;
      total += own;
      if (parent[q] >= 0) subtree[parent[q]] += subtree[q], children[parent[q]].push_back(q);
    }
    std::vector<int> cand;
    for (int q = 0; q < ns; ++q)
      if (parent[q] < 0) cand.push_back(q);
    std::array<std::vector<int>, 2> bins;
    double top_work = 0.0;
    for (;;) {
      // the largest subtrees first, each to the lighter group
      std::sort(cand.begin(), cand.end(), [&](int a, int b) { return subtree[a] != subtree[b] ? subtree[a] > subtree[b] : a < b; });
      double w[2] = {0.0, 0.0};
      bins[0].clear(), bins[1].clear();
      for (int q : cand) {
        const int b = w[1] < w[0] ? 1 : 0;
        w[b] += subtree[q];
        bins[b].push_back(q);
      }
      // balanced to 5 % of the whole, or the rest too small to split further
      if (std::abs(w[0] - w[1]) <= 0.05 * total || cand.empty() || children[cand[0]].empty() || top_work > 0.5 * total) break;
      const int q = cand[0];
      cand.erase(cand.begin());
      top.push_back(q);
      top_work += subtree[q];
      for (int c : children[q]) top_work -= subtree[c], cand.push_back(c);
    }
    std::sort(top.begin(), top.end(), std::greater<int>());
    for (int b = 0; b < 2; ++b) {
      std::vector<int> stack = bins[b];
      while (!stack.empty()) {
        const int q = stack.back();
        stack.pop_back();
        group[b].push_back(q);
        for (int c : children[q]) stack.push_back(c);
      }
      std::sort(group[b].begin(), group[b].end(), std::greater<int>());
    }
  }
  void IndexSupernodes() {
    const cholmod_factor* L = llt.factor();
    if (!L || !L->is_super || L->itype != CHOLMOD_INT || L->xtype != CHOLMOD_REAL || !L->Perm) return;
    const int n = static_cast<int>(L->n), ns = static_cast<int>(L->nsuper);
    const int* super = static_cast<const int*>(L->super);
    const int* pi = static_cast<const int*>(L->pi);
    const int* rows = static_cast<const int*>(L->s);
    const int* perm = static_cast<const int*>(L->Perm);
    col_super.assign(n, 0);
    parent.assign(ns, -1);
    iperm.assign(n, 0);
    for (int q = 0; q < ns; ++q)
      for (int c = super[q]; c < super[q + 1]; ++c) col_super[c] = q;
    // a supernode's parent holds its first row below the diagonal block
    for (int q = 0; q < ns; ++q) {
      const int nscol = super[q + 1] - super[q];
      if (pi[q + 1] - pi[q] > nscol) parent[q] = col_super[rows[pi[q] + nscol]];
    }
    for (int k = 0; k < n; ++k) iperm[perm[k]] = k;
    for (int q = 0; q < ns; ++q)
      max_nsrow = std::max(max_nsrow, pi[q + 1] - pi[q]), max_nscol = std::max(max_nscol, super[q + 1] - super[q]);
    Schedule();
  }
#else
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> llt;
#endif
};

ElasticSolver::ElasticSolver(const HexGrid& grid, std::vector<ElasticMaterial> layers, std::vector<int> fixed)
    : grid_(&grid), factor_(std::make_unique<Factor>()) {
  UseLargeAllocForCholmod();
  SerialBlas();
  for (const auto& m : layers)
    if (!(m.youngs_modulus_pa > 0.0) || !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5))
      throw std::invalid_argument("tissue FEM: Young's modulus must be positive and Poisson's ratio in (−1, 0.5)");
  const int n = num_dofs();
  full_to_free_.assign(n, 0);
  for (int d : fixed) {
    if (d < 0 || d >= n) throw std::invalid_argument("tissue FEM: fixed DOF out of range");
    full_to_free_[d] = -1;
  }
  for (int d = 0; d < n; ++d)
    if (full_to_free_[d] == 0) {
      full_to_free_[d] = static_cast<int>(free_to_full_.size());
      free_to_full_.push_back(d);
    }
  // the lower triangle only: the factorisation reads no more (the upper
  // triangle, and the assembled matrix once factorised, would hold a few
  // hundred MB beside the trial's volumes)
  Eigen::SparseMatrix<double> K_free(num_free_dofs(), num_free_dofs());
  {
    std::vector<Eigen::Triplet<double>, LargeAllocator<Eigen::Triplet<double>>> free;
    free.reserve(static_cast<size_t>(grid.num_hexes()) * 300);
    for (int h = 0; h < grid.num_hexes(); ++h) {
      const auto nodes = grid.HexNodes(h);
      std::array<Eigen::Vector3d, 8> X;
      for (int c = 0; c < 8; ++c) X[c] = grid.X_T[nodes[c]];
      const int layer = std::min(grid.hex_layer[h], static_cast<int>(layers.size()) - 1);
      const Matrix24d Ke = HexStiffness(X, layers.at(layer));
      for (int a = 0; a < 24; ++a)
        for (int b = 0; b < 24; ++b) {
          const int da = 3 * nodes[a / 3] + a % 3, db = 3 * nodes[b / 3] + b % 3;
          const int fa = full_to_free_[da], fb = full_to_free_[db];
          if (fa >= 0 && fb >= 0 && fa >= fb) free.emplace_back(fa, fb, Ke(a, b));
        }
    }
    K_free.setFromTriplets(free.begin(), free.end());
  }
  factor_->llt.compute(K_free);
  if (factor_->llt.info() != Eigen::Success)
    throw std::runtime_error("tissue FEM: stiffness factorisation failed (is the block held in place?)");
#ifdef OCTSUTURE_HAVE_CHOLMOD
  factor_->IndexSupernodes();
#endif
}

Eigen::MatrixXd ElasticSolver::SolveSparse(const Eigen::SparseMatrix<double>& B) const {
#ifdef OCTSUTURE_HAVE_CHOLMOD
  const cholmod_factor* L = factor_->llt.factor();
  if (!factor_->parent.empty() && B.cols() > 0) {
    // K = Pᵀ L Lᵀ P, so K⁻¹ B = Pᵀ L⁻ᵀ L⁻¹ P B. The forward solve L y = P b of
    // a sparse b is nonzero only on the supernodes that b's rows reach in the
    // elimination tree (each supernode's and its ancestors'): those alone are
    // solved, a fifth of the factor for a load at a point. The back solve
    // fills every row: the supernodes from the roots down to two groups of
    // whole subtrees, then each group on a thread of its own (a supernode
    // reads only its ancestors' rows, so the groups do not meet; each
    // supernode's sums are the same on any number of threads).
    const int n = static_cast<int>(L->n), k = static_cast<int>(B.cols());
    const int* super = static_cast<const int*>(L->super);
    const int* pi = static_cast<const int*>(L->pi);
    const int* px = static_cast<const int*>(L->px);
    const int* rows = static_cast<const int*>(L->s);
    const double* x = static_cast<const double*>(L->x);
    const Factor& F = *factor_;
    Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(n, k);
    std::vector<char> reached(F.parent.size(), 0);
    for (int c = 0; c < k; ++c)
      for (Eigen::SparseMatrix<double>::InnerIterator it(B, c); it; ++it) {
        const int r = F.iperm[it.row()];
        Y(r, c) += it.value();
        for (int q = F.col_super[r]; q >= 0 && !reached[q]; q = F.parent[q]) reached[q] = 1;
      }
    double* y = Y.data();
    // supernode q's rows of Y (its own columns, then the rows below its
    // diagonal block) into g, nsrow a right-hand side, and the first count
    // of them back
    auto gather = [&](int q, double* g) {
      const int nsrow = pi[q + 1] - pi[q];
      const int* r = rows + pi[q];
      for (int c = 0; c < k; ++c)
        for (int i = 0; i < nsrow; ++i) g[static_cast<size_t>(c) * nsrow + i] = y[static_cast<size_t>(c) * n + r[i]];
    };
    auto scatter = [&](int q, const double* g, int count) {
      const int nsrow = pi[q + 1] - pi[q];
      const int* r = rows + pi[q];
      for (int c = 0; c < k; ++c)
        for (int i = 0; i < count; ++i) y[static_cast<size_t>(c) * n + r[i]] = g[static_cast<size_t>(c) * nsrow + i];
    };
    // work space of a thread: a supernode's rows, the sums below its block, one column's sums
    struct Work {
      std::vector<double> g, t, d;
    };
    std::array<Work, 2> work;
    for (Work& w : work) w = {std::vector<double>(static_cast<size_t>(F.max_nsrow) * k), std::vector<double>(static_cast<size_t>(F.max_nscol) * k), std::vector<double>(k)};
    // (a supernode's columns come before its parent's)
    for (int q = 0; q < static_cast<int>(F.parent.size()); ++q) {
      if (!reached[q]) continue;
      const int nscol = super[q + 1] - super[q], nsrow = pi[q + 1] - pi[q];
      double* g = work[0].g.data();
      gather(q, g);
      SupernodeForward(x + px[q], nsrow, nscol, k, g, work[0].d.data());
      scatter(q, g, nsrow);
    }
    auto back = [&](int q, Work& w) {  // (only its own rows change)
      const int nscol = super[q + 1] - super[q], nsrow = pi[q + 1] - pi[q];
      double* g = w.g.data();
      gather(q, g);
      SupernodeBack(x + px[q], nsrow, nscol, k, g, w.t.data(), w.d.data());
      scatter(q, g, nscol);
    };
    for (int q : F.top) back(q, work[0]);
    const int threads = std::min(2, OctThreads());
    RunOnThreads(threads, [&](int t) {
      for (int grp = t; grp < 2; grp += threads)
        for (int q : F.group[grp]) back(q, work[grp]);
    });
    const int* perm = static_cast<const int*>(L->Perm);
    Eigen::MatrixXd out(n, k);
    for (int c = 0; c < k; ++c)
      for (int i = 0; i < n; ++i) out(perm[i], c) = Y(i, c);
    return out;
  }
#endif
  return factor_->llt.solve(Eigen::MatrixXd(B));
}

ElasticSolver::~ElasticSolver() = default;

std::array<int, 3> ElasticSolver::BackSolveSplit() const {
#ifdef OCTSUTURE_HAVE_CHOLMOD
  return {static_cast<int>(factor_->top.size()), static_cast<int>(factor_->group[0].size()),
          static_cast<int>(factor_->group[1].size())};
#else
  return {0, 0, 0};
#endif
}

ElasticSolver::Row ElasticSolver::PointRow(const GridPoint& p, const Eigen::Vector3d& n, double value) const {
  Row r;
  r.value = value;
  const auto nodes = grid_->HexNodes(p.hex);
  const auto N = HexShape(p.xi);
  for (int c = 0; c < 8; ++c)
    for (int a = 0; a < 3; ++a)
      if (N[c] * n[a] != 0.0) r.coeffs.emplace_back(3 * nodes[c] + a, N[c] * n[a]);
  return r;
}

Eigen::SparseMatrix<double> ElasticSolver::FreeRows(const std::vector<Row>& rows) const {
  std::vector<Eigen::Triplet<double>> t;
  for (size_t r = 0; r < rows.size(); ++r)
    for (const auto& [dof, c] : rows[r].coeffs)
      if (full_to_free_.at(dof) >= 0) t.emplace_back(static_cast<int>(r), full_to_free_[dof], c);
  Eigen::SparseMatrix<double> C(static_cast<int>(rows.size()), num_free_dofs());
  C.setFromTriplets(t.begin(), t.end());
  return C;
}

Eigen::MatrixXd ElasticSolver::Response(const std::vector<Row>& loads, const std::vector<Row>& probes) const {
  const Eigen::SparseMatrix<double> L = FreeRows(loads), P = FreeRows(probes);
  const int m = static_cast<int>(loads.size());
  Eigen::MatrixXd out(static_cast<int>(probes.size()), m);
  constexpr int kBlock = 64;  // columns per batch: bounds the dense work space
  for (int c0 = 0; c0 < m; c0 += kBlock) {
    const int nc = std::min(kBlock, m - c0);
    const Eigen::SparseMatrix<double> Lt = L.transpose();
    const Eigen::MatrixXd G = SolveSparse(Lt.middleCols(c0, nc));
    out.middleCols(c0, nc) = P * G;
  }
  return out;
}

Eigen::MatrixXd ElasticSolver::UnitResponses(const std::vector<Row>& loads) const {
  const Eigen::SparseMatrix<double> L = FreeRows(loads);
  const Eigen::SparseMatrix<double> Lt = L.transpose();
  const Eigen::MatrixXd G = SolveSparse(Lt);
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(num_dofs(), static_cast<int>(loads.size()));
  for (int i = 0; i < num_free_dofs(); ++i) out.row(free_to_full_[i]) = G.row(i);
  return out;
}

double ElasticSolver::Apply(const Row& row, const Eigen::VectorXd& u) {
  double v = 0.0;
  for (const auto& [dof, c] : row.coeffs) v += c * u[dof];
  return v;
}

void ElasticSolver::Solve(const std::vector<Row>& rows, const Eigen::VectorXd& f, Eigen::VectorXd* u,
                          Eigen::VectorXd* lambda) const {
  const int nf = num_free_dofs(), m = static_cast<int>(rows.size());
  Eigen::VectorXd f_free(nf);
  for (int i = 0; i < nf; ++i) f_free[i] = f.size() ? f[free_to_full_[i]] : 0.0;
  const Eigen::SparseMatrix<double> C = FreeRows(rows);
  Eigen::VectorXd d(m);
  for (int r = 0; r < m; ++r) d[r] = rows[r].value;
  const Eigen::VectorXd u0 = factor_->llt.solve(f_free);
  Eigen::VectorXd uf = u0;
  Eigen::VectorXd lam = Eigen::VectorXd::Zero(m);
  if (m > 0) {
    const Eigen::MatrixXd G = SolveSparse(C.transpose());  // K⁻¹ Cᵀ
    const Eigen::MatrixXd S = C * G;                                                // C K⁻¹ Cᵀ
    lam = S.ldlt().solve(d - C * u0);
    uf += G * lam;
  }
  u->setZero(num_dofs());
  for (int i = 0; i < nf; ++i) (*u)[free_to_full_[i]] = uf[i];
  if (lambda) *lambda = lam;
}

}  // namespace octsuture::sim
