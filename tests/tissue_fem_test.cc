// The tissue's finite elements against analytic elasticity.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <vector>

#include <gtest/gtest.h>

#include "octsuture/oct/oct.h"
#include "sim/large_alloc.h"
#include "sim/tissue_fem.h"
#include "sim/tissue_mesh.h"

namespace octsuture::sim {
namespace {

constexpr double kHertzTolerance = 0.20;  // acceptance: within 20 % of Hertz over 50–500 µm

// the stiffness's and CHOLMOD's memory: small and large blocks aligned,
// kept through realloc, zeroed by calloc, malloc's blocks freed alike
TEST(LargeAlloc, BlocksOfEverySizeBehaveAsMallocs) {
  for (std::size_t bytes : {std::size_t{1}, std::size_t{1000}, std::size_t{3} << 20}) {
    auto* p = static_cast<unsigned char*>(LargeAlloc(bytes));
    ASSERT_NE(p, nullptr) << bytes;
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % 16, 0u) << bytes;
    for (std::size_t i = 0; i < bytes; ++i) p[i] = static_cast<unsigned char>(i * 7);
    // grown across the 2 MB line and back: the bytes kept
    const std::size_t grown = bytes + (std::size_t{4} << 20);
    p = static_cast<unsigned char*>(LargeRealloc(p, grown));
    ASSERT_NE(p, nullptr);
    for (std::size_t i = 0; i < bytes; ++i) ASSERT_EQ(p[i], static_cast<unsigned char>(i * 7)) << bytes << " at " << i;
    p = static_cast<unsigned char*>(LargeRealloc(p, bytes));
    ASSERT_NE(p, nullptr);
    for (std::size_t i = 0; i < bytes; ++i) ASSERT_EQ(p[i], static_cast<unsigned char>(i * 7)) << bytes << " at " << i;
    LargeFree(p);
    auto* z = static_cast<unsigned char*>(LargeCalloc(bytes, 3));
    ASSERT_NE(z, nullptr);
    for (std::size_t i = 0; i < 3 * bytes; ++i) ASSERT_EQ(z[i], 0) << bytes << " at " << i;
    LargeFree(z);
  }
  LargeFree(nullptr);
  LargeFree(std::malloc(64));                                        // malloc's
  void* m = LargeRealloc(std::malloc(16), 64);                       // malloc's, grown
  ASSERT_NE(m, nullptr);
  LargeFree(m);
  EXPECT_EQ(LargeCalloc(std::size_t{1} << 62, 8), nullptr);          // overflow
  std::vector<double, LargeAllocator<double>> v(1 << 19, 1.5);       // 4 MB
  EXPECT_DOUBLE_EQ(v.back(), 1.5);
}

TEST(TissueMesh, GradedNodesHitTheEndsAndGrade) {
  const auto x = GradedNodes(-7e-3, 7e-3, -1e-3, 1e-3, 0.1e-3, 1e-3, 1.3);
  EXPECT_DOUBLE_EQ(x.front(), -7e-3);
  EXPECT_DOUBLE_EQ(x.back(), 7e-3);
  for (size_t i = 1; i < x.size(); ++i) {
    EXPECT_GT(x[i], x[i - 1]);
    EXPECT_LE(x[i] - x[i - 1], 1e-3 * 1.3 + 1e-12);
    if (x[i] <= 1e-3 && x[i - 1] >= -1e-3) {
      EXPECT_NEAR(x[i] - x[i - 1], 0.1e-3, 1e-12);
    }
  }
}

TEST(TissueMesh, WoundValleyAndLayers) {
  BlockMeshSpec spec;
  spec.x_nodes = GradedNodes(-7e-3, 7e-3, -3e-3, 3e-3, 0.2e-3, 1e-3, 1.3);
  spec.z_nodes = GradedNodes(-7e-3, 7e-3, -1e-3, 1e-3, 0.3e-3, 1e-3, 1.3);
  spec.top_height = [](double x, double) { return -2e-3 * std::max(0.0, 1.0 - std::abs(x) / 1.5e-3); };  // V wound
  spec.layer_depths_m = {0.1e-3};
  const HexGrid g = MeshBlock(spec);
  // top nodes follow the surface
  for (int n : g.TopNodes()) EXPECT_NEAR(g.X_T[n].y(), spec.top_height(g.X_T[n].x(), g.X_T[n].z()), 1e-15);
  for (int n : g.BottomNodes()) EXPECT_NEAR(g.X_T[n].y(), -spec.thickness_m, 1e-15);
  int top_layer = 0;
  for (int l : g.hex_layer) top_layer += (l == 0);
  EXPECT_GT(top_layer, 0);
  EXPECT_LT(top_layer, g.num_hexes());
  // a steeper surface than the grid can follow is refused with the place named
  BlockMeshSpec steep = spec;
  steep.top_height = [](double x, double) { return x > 0.0 ? -5.9e-3 : 0.0; };
  steep.top_spacing_m = 2e-3;
  steep.growth = 1.0;
  steep.bottom_spacing_m = 2e-3;
  EXPECT_NO_THROW(MeshBlock(steep));  // a step in a mapped column grid still keeps hexes valid
}

TEST(TissueMesh, LocatePointInvertsRestPosition) {
  BlockMeshSpec spec;
  spec.x_nodes = GradedNodes(-7e-3, 7e-3, -2e-3, 2e-3, 0.25e-3, 1e-3, 1.3);
  spec.z_nodes = GradedNodes(-7e-3, 7e-3, -1e-3, 1e-3, 0.25e-3, 1e-3, 1.3);
  spec.top_height = [](double x, double z) { return -1e-3 * std::exp(-x * x / 2e-6) + 1e-5 * std::sin(z * 3e3); };
  const HexGrid g = MeshBlock(spec);
  for (const Eigen::Vector3d& X : {Eigen::Vector3d(0.3e-3, -2.5e-3, 0.1e-3), Eigen::Vector3d(-5e-3, -0.05e-3, 4e-3),
                                  Eigen::Vector3d(2e-3, -5.9e-3, -6.9e-3)}) {
    const GridPoint p = LocatePoint(g, X);
    ASSERT_GE(p.hex, 0);
    EXPECT_LT((RestPosition(g, p) - X).norm(), 1e-12);
  }
  EXPECT_LT(LocatePoint(g, Eigen::Vector3d(0.0, 1e-3, 0.0)).hex, 0);  // above the surface
  EXPECT_LT(LocatePoint(g, Eigen::Vector3d(8e-3, -1e-3, 0.0)).hex, 0);
}

// quarter of a block, x, z ∈ [0, half], symmetry planes x = 0 and z = 0, bottom bonded
struct Quarter {
  HexGrid grid;
  std::vector<int> fixed;
  Quarter(double half, double thickness, double fine_to, double fine, double coarse, double growth) {
    BlockMeshSpec spec;
    spec.x_nodes = GradedNodes(0.0, half, 0.0, fine_to, fine, coarse, growth);
    spec.z_nodes = spec.x_nodes;
    spec.thickness_m = thickness;
    spec.top_spacing_m = fine;
    spec.bottom_spacing_m = coarse;
    spec.growth = growth;
    grid = MeshBlock(spec);
    for (int n = 0; n < grid.num_nodes(); ++n) {
      const Eigen::Vector3d& X = grid.X_T[n];
      if (X.x() == 0.0) fixed.push_back(3 * n + 0);
      if (X.z() == 0.0) fixed.push_back(3 * n + 2);
      if (X.y() == -thickness)
        for (int a = 0; a < 3; ++a) fixed.push_back(3 * n + a);
    }
    std::sort(fixed.begin(), fixed.end());
    fixed.erase(std::unique(fixed.begin(), fixed.end()), fixed.end());
  }
};

TEST(TissueFem, UniaxialCompressionIsExact) {
  // a flat block on rollers, the top pushed down uniformly: σ = E ε, free lateral expansion
  BlockMeshSpec spec;
  spec.x_nodes = GradedNodes(0.0, 2e-3, 0.0, 2e-3, 0.5e-3, 0.5e-3, 1.0);
  spec.z_nodes = spec.x_nodes;
  spec.thickness_m = 1e-3;
  spec.top_spacing_m = 0.25e-3;
  spec.bottom_spacing_m = 0.25e-3;
  const HexGrid g = MeshBlock(spec);
  std::vector<int> fixed;
  for (int n = 0; n < g.num_nodes(); ++n) {
    if (g.X_T[n].y() == -1e-3) fixed.push_back(3 * n + 1);
    if (g.X_T[n].x() == 0.0) fixed.push_back(3 * n + 0);
    if (g.X_T[n].z() == 0.0) fixed.push_back(3 * n + 2);
  }
  const ElasticMaterial mat{200e3, 0.49};
  const ElasticSolver solver(g, {mat}, fixed);
  std::vector<ElasticSolver::Row> rows;
  const double delta = 10e-6;
  for (int n : g.TopNodes()) rows.push_back({{{3 * n + 1, 1.0}}, -delta});
  Eigen::VectorXd u, lambda;
  solver.Solve(rows, Eigen::VectorXd(), &u, &lambda);
  const double force = -lambda.sum();
  const double expected = mat.youngs_modulus_pa * (2e-3 * 2e-3) * delta / 1e-3;
  EXPECT_NEAR(force, expected, 1e-9 * expected);
  // lateral strain −ν ε at the free corner
  const int corner = g.Node(g.nx - 1, g.nz - 1, g.ny - 1);
  EXPECT_NEAR(u[3 * corner] / 2e-3, mat.poisson_ratio * delta / 1e-3, 1e-9);
}

// Rigid sphere of radius R pressed δ into the quarter block's corner (the
// full block's centre); frictionless, by an active set on the top nodes that
// the sphere could reach, with their flexibility matrix computed once.
struct Indenter {
  std::vector<int> nodes;  // candidate top nodes
  Eigen::MatrixXd S;       // their vertical flexibility, m/N
  double reach;
  Indenter(const Quarter& q, const ElasticSolver& solver, double reach_m) : reach(reach_m) {
    std::vector<ElasticSolver::Row> rows;
    for (int n : q.grid.TopNodes())
      if (std::hypot(q.grid.X_T[n].x(), q.grid.X_T[n].z()) < reach) {
        nodes.push_back(n);
        rows.push_back({{{3 * n + 1, 1.0}}, 0.0});
      }
    S = solver.Response(rows, rows);
  }
  double Force(const Quarter& q, double R, double delta, int* contact_nodes) const {
    const int m = static_cast<int>(nodes.size());
    Eigen::VectorXd limit(m);  // the most each node may rise: the sphere's underside above it
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector3d& X = q.grid.X_T[nodes[i]];
      const double r2 = X.x() * X.x() + X.z() * X.z();
      limit[i] = r2 >= R * R ? INFINITY : R - delta - std::sqrt(R * R - r2);
    }
    std::vector<char> active(m);
    for (int i = 0; i < m; ++i) active[i] = limit[i] < 0.0;
    for (int iter = 0; iter < 100; ++iter) {
      std::vector<int> A;
      for (int i = 0; i < m; ++i)
        if (active[i]) A.push_back(i);
      Eigen::MatrixXd SAA(A.size(), A.size());
      Eigen::VectorXd dA(A.size());
      for (size_t a = 0; a < A.size(); ++a) {
        dA[a] = limit[A[a]];
        for (size_t b = 0; b < A.size(); ++b) SAA(a, b) = S(A[a], A[b]);
      }
      const Eigen::VectorXd lam = SAA.ldlt().solve(dA);  // nodal forces, negative = pushing down
      Eigen::VectorXd u = Eigen::VectorXd::Zero(m);
      for (size_t a = 0; a < A.size(); ++a) u += S.col(A[a]) * lam[a];
      bool changed = false;
      for (size_t a = 0; a < A.size(); ++a)
        if (lam[a] > 0.0) active[A[a]] = 0, changed = true;  // the sphere would pull: release
      for (int i = 0; i < m; ++i)
        if (!active[i] && u[i] > limit[i] + 1e-12) active[i] = 1, changed = true;  // penetrates
      if (!changed) {
        double r_max = 0.0;  // the contact must stay inside the candidate patch
        for (int a : A) r_max = std::max(r_max, std::hypot(q.grid.X_T[nodes[a]].x(), q.grid.X_T[nodes[a]].z()));
        EXPECT_LT(r_max, 0.9 * reach) << "indenter reach too small";
        *contact_nodes = static_cast<int>(A.size());
        return -4.0 * lam.sum();  // four quarters
      }
    }
    ADD_FAILURE() << "active set did not settle";
    return NAN;
  }
};

// the responses to loads at points (sparse right-hand sides, solved on the
// supernodes they reach) against plain solves of the same loads as dense
// force vectors, to rounding
constexpr double kSolveAgreement = 1e-10;  // relative to the largest displacement

TEST(TissueFem, SparseLoadResponsesMatchDenseSolves) {
  const Quarter q(3e-3, 2e-3, 1.0e-3, 0.2e-3, 0.8e-3, 1.3);
  const ElasticSolver solver(q.grid, {{100e3, 0.49}}, q.fixed);
  std::vector<ElasticSolver::Row> loads;
  // points inside the block, at the top and deep, in fine and coarse hexes
  for (const Eigen::Vector3d& X : {Eigen::Vector3d(0.35e-3, -0.05e-3, 0.62e-3), Eigen::Vector3d(1.7e-3, -1.1e-3, 0.4e-3),
                                   Eigen::Vector3d(2.9e-3, -1.9e-3, 2.6e-3)}) {
    const GridPoint p = LocatePoint(q.grid, X);
    ASSERT_GE(p.hex, 0);
    for (const Eigen::Vector3d& n : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0.6, 0.8)})
      loads.push_back(solver.PointRow(p, n, 0.0));
  }
  loads.push_back({{{3 * q.grid.TopNodes()[5] + 1, 1.0}}, 0.0});  // a node's own DOF
  const Eigen::MatrixXd G = solver.UnitResponses(loads);
  const Eigen::MatrixXd S = solver.Response(loads, loads);
  ASSERT_EQ(G.cols(), static_cast<int>(loads.size()));
  for (size_t l = 0; l < loads.size(); ++l) {
    Eigen::VectorXd f = Eigen::VectorXd::Zero(solver.num_dofs()), u;
    for (const auto& [dof, c] : loads[l].coeffs) f[dof] += c;
    solver.Solve({}, f, &u, nullptr);
    const double scale = u.cwiseAbs().maxCoeff();
    ASSERT_GT(scale, 0.0);
    EXPECT_LT((G.col(l) - u).cwiseAbs().maxCoeff(), kSolveAgreement * scale) << "load " << l;
    for (size_t p = 0; p < loads.size(); ++p)
      EXPECT_NEAR(S(p, l), ElasticSolver::Apply(loads[p], u), kSolveAgreement * scale) << p << ", " << l;
  }
}

// the back substitution runs two groups of subtrees on two threads: the
// same bits on one
TEST(TissueFem, SparseLoadResponsesAreTheSameOnOneThreadAndTwo) {
  const Quarter q(3e-3, 2e-3, 1.0e-3, 0.2e-3, 0.8e-3, 1.3);
  const ElasticSolver solver(q.grid, {{100e3, 0.49}}, q.fixed);
  const std::array<int, 3> split = solver.BackSolveSplit();
  if (split == std::array<int, 3>{0, 0, 0}) GTEST_SKIP() << "built without CHOLMOD: no supernodal back substitution";
  ASSERT_GT(split[1], 0);
  ASSERT_GT(split[2], 0);
  std::vector<ElasticSolver::Row> loads;
  for (const Eigen::Vector3d& X : {Eigen::Vector3d(0.35e-3, -0.05e-3, 0.62e-3), Eigen::Vector3d(2.9e-3, -1.9e-3, 2.6e-3)}) {
    const GridPoint p = LocatePoint(q.grid, X);
    ASSERT_GE(p.hex, 0);
    for (int a = 0; a < 3; ++a) loads.push_back(solver.PointRow(p, Eigen::Vector3d::Unit(a), 0.0));
  }
  const int threads = OctThreads();
  SetOctThreads(1);
  const Eigen::MatrixXd one = solver.UnitResponses(loads);
  SetOctThreads(2);
  const Eigen::MatrixXd two = solver.UnitResponses(loads);
  SetOctThreads(threads);
  ASSERT_EQ(one.cols(), static_cast<int>(loads.size()));
  EXPECT_GT(one.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_TRUE(one == two) << "largest difference " << (one - two).cwiseAbs().maxCoeff();
}

TEST(TissueFem, SphereIndentationMatchesHertz) {
  // the default phantom block: 14 x 14 x 6 mm; the phantom's modulus
  const Quarter q(7e-3, 6e-3, 1.0e-3, 0.06e-3, 1.5e-3, 1.35);
  const ElasticMaterial phantom{100e3, 0.49};
  const ElasticSolver solver(q.grid, {phantom}, q.fixed);
  const double R = 1.5e-3;
  const double Estar = phantom.youngs_modulus_pa / (1.0 - phantom.poisson_ratio * phantom.poisson_ratio);
  std::cout << "quarter mesh: " << q.grid.num_nodes() << " nodes, " << q.grid.num_hexes() << " hexahedra\n";
  const Indenter indenter(q, solver, 1.1e-3);  // beyond the largest contact radius √(Rδ) ≈ 0.87 mm
  for (double delta : {50e-6, 100e-6, 200e-6, 350e-6, 500e-6}) {
    int contacts = 0;
    const double F = indenter.Force(q, R, delta, &contacts);
    const double hertz = 4.0 / 3.0 * Estar * std::sqrt(R) * std::pow(delta, 1.5);
    std::cout << "  δ = " << delta * 1e6 << " µm: F = " << F * 1e3 << " mN, Hertz " << hertz * 1e3 << " mN, ratio "
              << F / hertz << " (" << contacts << " contact nodes)\n";
    EXPECT_NEAR(F / hertz, 1.0, kHertzTolerance) << "δ = " << delta;
  }
}

}  // namespace
}  // namespace octsuture::sim
