#include "sim/tissue_fem.h"

#include "sim/large_alloc.h"

#include <algorithm>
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
  cholmod_factor* L = factor_->llt.factor();
  if (!factor_->parent.empty() && B.cols() > 0) {
    // K = Pᵀ L Lᵀ P, so K⁻¹ B = Pᵀ L⁻ᵀ L⁻¹ P B. The forward solve L y = P b of
    // a sparse b is nonzero only on the supernodes that b's rows reach in the
    // elimination tree (each supernode's and its ancestors'): those alone are
    // solved, a fifth of the factor for a load at a point; the back solve
    // fills every row and is CHOLMOD's.
    const int n = static_cast<int>(L->n), k = static_cast<int>(B.cols());
    const int* super = static_cast<const int*>(L->super);
    const int* pi = static_cast<const int*>(L->pi);
    const int* px = static_cast<const int*>(L->px);
    const int* rows = static_cast<const int*>(L->s);
    const double* x = static_cast<const double*>(L->x);
    const std::vector<int>& col_super = factor_->col_super;
    const std::vector<int>& parent = factor_->parent;
    Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(n, k);
    std::vector<char> reached(parent.size(), 0);
    for (int c = 0; c < k; ++c)
      for (Eigen::SparseMatrix<double>::InnerIterator it(B, c); it; ++it) {
        const int r = factor_->iperm[it.row()];
        Y(r, c) += it.value();
        for (int q = col_super[r]; q >= 0 && !reached[q]; q = parent[q]) reached[q] = 1;
      }
    // (a supernode's columns come before its parent's)
    for (int q = 0; q < static_cast<int>(parent.size()); ++q) {
      if (!reached[q]) continue;
      const int c0 = super[q], nscol = super[q + 1] - c0, nsrow = pi[q + 1] - pi[q];
      const Eigen::Map<const Eigen::MatrixXd> Lq(x + px[q], nsrow, nscol);  // column-major, diagonal block on top
      auto Yq = Y.middleRows(c0, nscol);
      Lq.topRows(nscol).triangularView<Eigen::Lower>().solveInPlace(Yq);
      if (nsrow > nscol) {
        const Eigen::MatrixXd E = Lq.bottomRows(nsrow - nscol) * Yq;
        const int* below = rows + pi[q] + nscol;
        for (int i = 0; i < nsrow - nscol; ++i) Y.row(below[i]) -= E.row(i);
      }
    }
    cholmod_common& common = factor_->llt.cholmod();
    cholmod_dense Yc = Eigen::viewAsCholmod(Y);
    cholmod_dense* X = cholmod_solve(CHOLMOD_Lt, L, &Yc, &common);
    if (!X) throw std::runtime_error("tissue FEM: back-substitution failed (CHOLMOD status " + std::to_string(common.status) + ")");
    const int* perm = static_cast<const int*>(L->Perm);
    const double* xv = static_cast<const double*>(X->x);
    Eigen::MatrixXd out(n, k);
    for (int c = 0; c < k; ++c)
      for (int i = 0; i < n; ++i) out(perm[i], c) = xv[static_cast<size_t>(c) * X->d + i];
    cholmod_free_dense(&X, &common);
    return out;
  }
#endif
  return factor_->llt.solve(Eigen::MatrixXd(B));
}

ElasticSolver::~ElasticSolver() = default;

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
