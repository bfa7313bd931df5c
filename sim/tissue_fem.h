// Quasi-static linear elasticity of the tissue on its hexahedral grid.
//
// Trilinear hexahedra with the mean-dilatation (B-bar) treatment of the
// volumetric part (Hughes, "The Finite Element Method", §4.5; Nagtegaal,
// Parks & Rice 1974): 2×2×2 Gauss points for the deviatoric energy, the
// element's mean volumetric strain for the bulk energy.  Unlike plain linear
// tetrahedra it does not lock as ν → 0.5, which silicone and skin are near.
// Small strain: the stiffness is factorised once, and constraints (contact,
// the needle's track) enter through their Schur complement, so that a solve
// with m constraints costs m back-substitutions, not a new factorisation.
#pragma once

#include <array>
#include <memory>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "sim/tissue_mesh.h"

namespace octsuture::sim {

struct ElasticMaterial {
  double youngs_modulus_pa = 100e3;
  double poisson_ratio = 0.45;
};

// A material point given by its hex and natural coordinates ξ ∈ [−1, 1]³.
struct GridPoint {
  int hex = -1;
  Eigen::Vector3d xi = Eigen::Vector3d::Zero();
};

// Trilinear shape functions at ξ, corner order of HexGrid.
std::array<double, 8> HexShape(const Eigen::Vector3d& xi);
// The hex and natural coordinates of a rest position X_T; hex = −1 if it is
// outside the block.  With clamp, a point outside is taken to the block's
// nearest point in its vertical column (x and z clamped first), so that a
// field evaluated there is continuous across the mesh's faceted surface.
GridPoint LocatePoint(const HexGrid& grid, const Eigen::Vector3d& X_T, bool clamp = false);
// Rest position of a grid point.
Eigen::Vector3d RestPosition(const HexGrid& grid, const GridPoint& p);

class ElasticSolver {
 public:
  // One material per layer (HexGrid::hex_layer); fixed_dofs are node·3 + axis.
  ElasticSolver(const HexGrid& grid, std::vector<ElasticMaterial> layers, std::vector<int> fixed_dofs);
  ~ElasticSolver();

  // One linear equality on the displacement u: Σ coeff · u[dof] = value.
  struct Row {
    std::vector<std::pair<int, double>> coeffs;  // (dof, coefficient)
    double value = 0.0;
  };
  // Row asking that the displacement at point p along unit direction n be `value`.
  Row PointRow(const GridPoint& p, const Eigen::Vector3d& n, double value) const;

  // Minimises ½ uᵀKu − fᵀu subject to the rows, fixed DOFs held at 0.
  // u: (3·nnode); lambda: one generalised force per row, the force the
  // constraint applies along its direction (K u = f + Cᵀ λ).
  void Solve(const std::vector<Row>& rows, const Eigen::VectorXd& f, Eigen::VectorXd* u,
             Eigen::VectorXd* lambda) const;

  // Response matrix: entry (p, l) is the value of probe row p (its
  // coefficients applied to u; its value ignored) under a unit generalised
  // force along load row l, fixed DOFs held.  With the same rows for both it
  // is the flexibility C K⁻¹ Cᵀ that contact and track constraints need.
  // Costs one back-substitution per load row.
  Eigen::MatrixXd Response(const std::vector<Row>& loads, const std::vector<Row>& probes) const;

  // Displacement fields (3·nnode x m) for a unit generalised force along
  // each load row; fixed DOFs are zero.  One back-substitution per row.
  Eigen::MatrixXd UnitResponses(const std::vector<Row>& loads) const;
  // the value of a row's left side on a displacement field
  static double Apply(const Row& row, const Eigen::VectorXd& u);

  // the back substitution's split: supernodes solved before the threads
  // start, and in each of the two groups of subtrees (all 0 without
  // CHOLMOD's supernodal factor)
  std::array<int, 3> BackSolveSplit() const;

  int num_dofs() const { return 3 * grid_->num_nodes(); }
  int num_free_dofs() const { return static_cast<int>(free_to_full_.size()); }

 private:
  struct Factor;
  Eigen::SparseMatrix<double> FreeRows(const std::vector<Row>& rows) const;  // (m x nfree)
  // K⁻¹ B over the free DOFs for a sparse B (nfree x k)
  Eigen::MatrixXd SolveSparse(const Eigen::SparseMatrix<double>& B) const;
  const HexGrid* grid_;
  std::vector<int> full_to_free_;  // −1 for fixed
  std::vector<int> free_to_full_;
  std::unique_ptr<Factor> factor_;
};

}  // namespace octsuture::sim
