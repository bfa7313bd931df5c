// The tissue block of the simulated world: its rest shape with the wound,
// its finite-element mesh and solver, and its current deformation.
#pragma once

#include <array>
#include <future>
#include <memory>
#include <vector>

#include "octsuture/scenario.h"
#include "octsuture/kinematics/se3.h"
#include "sim/tissue_fem.h"
#include "sim/tissue_mesh.h"
#include "sim/wound.h"

namespace octsuture::sim {

// X_LT: the tissue frame T on the bench, from scene.tissue_block (T's origin
// at the centre of the block's top face; x_T = the block's x, y_T = its z
// (up), z_T = −its y, so the wound runs along the block's y edge).
Pose TissueFrameInBench(const Scenario& s);

class Tissue {
 public:
  Tissue(const Scenario& s, const Pose& X_WT);
  ~Tissue();

  const Pose& X_WT() const { return X_WT_; }
  // the block moved on the stage (settling): its frame, and with it every
  // node, the wound and the deformation, rigidly
  void SetX_WT(const Pose& X_WT) { X_WT_ = X_WT; }
  const WoundShape& wound() const { return wound_; }
  const HexGrid& grid() const { return grid_; }
  const Eigen::Vector3d& size_T() const { return size_T_; }  // x, y (thickness), z extents
  std::vector<ElasticMaterial> Layers() const;
  // built on first use: factorising the stiffness takes seconds
  const ElasticSolver& Solver() const;
  // starts factorising the stiffness on a thread of its own (on one BLAS
  // thread), so that it is ready (or nearly) when Solver() is first called;
  // the factorisation Solver() would make but for the rounding that
  // OpenBLAS's thread count changes (~1e-14 relative)
  void PrepareSolver() const;
  // how long Solver() waited for PrepareSolver's factorisation to finish
  double solver_wait_s() const { return solver_wait_s_; }

  // current displacement of every node, (3·nnode), in T; zero at rest
  const Eigen::VectorXd& displacement() const { return u_; }
  void SetDisplacement(const Eigen::VectorXd& u);

  // deformed position of node n, in W
  Eigen::Vector3d NodeW(int n) const;
  // the whole boundary (top, sides, bottom) as triangles over the nodes,
  // outward normals; with NodeW it is the deformed surface in W
  const std::vector<std::array<int, 3>>& BoundaryTriangles() const { return boundary_; }
  // the top surface only (what the OCT sees)
  const std::vector<std::array<int, 3>>& TopTriangles() const { return top_; }

 private:
  Pose X_WT_;
  Eigen::Vector3d size_T_;
  WoundShape wound_;
  HexGrid grid_;
  std::vector<ElasticMaterial> layers_;
  std::vector<int> fixed_;
  Eigen::VectorXd u_;
  std::vector<std::array<int, 3>> boundary_, top_;
  mutable std::unique_ptr<ElasticSolver> solver_;
  mutable std::future<std::unique_ptr<ElasticSolver>> pending_;  // PrepareSolver's
  mutable double solver_wait_s_ = 0.0;
};

}  // namespace octsuture::sim
