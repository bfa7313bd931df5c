#include "sim/tissue.h"

#include <chrono>
#include <stdexcept>

#ifdef OCTSUTURE_HAVE_OPENBLAS
extern "C" {
void openblas_set_num_threads(int num_threads);
int openblas_get_num_threads(void);
}
#endif

namespace octsuture::sim {

Pose TissueFrameInBench(const Scenario& s) {
  const BoxParam& b = s.scene.tissue_block;
  Pose X_LB = PoseFromXyzRpy(b.center_m, b.rpy_rad);
  Pose X_BT = Pose::Identity();
  X_BT.translation() = Eigen::Vector3d(0.0, 0.0, 0.5 * b.size_m.z());
  X_BT.linear().col(0) = Eigen::Vector3d::UnitX();
  X_BT.linear().col(1) = Eigen::Vector3d::UnitZ();
  X_BT.linear().col(2) = -Eigen::Vector3d::UnitY();
  return X_LB * X_BT;
}

Tissue::Tissue(const Scenario& s, const Pose& X_WT)
    : X_WT_(X_WT),
      size_T_(s.scene.tissue_block.size_m.x(), s.scene.tissue_block.size_m.z(), s.scene.tissue_block.size_m.y()),
      wound_(s.wound, s.tissue, s.seed, s.errors.wound_variation) {
  const auto& m = s.tissue.mesh;
  const double hx = 0.5 * size_T_.x(), hz = 0.5 * size_T_.z();
  const double margin = 1.5e-3;  // fine mesh beyond the wound's rims
  BlockMeshSpec spec;
  const double wl = s.wound.offset_m - 0.5 * s.wound.width_m * (1.0 + s.wound.perturbation) - margin;
  const double wr = s.wound.offset_m + 0.5 * s.wound.width_m * (1.0 + s.wound.perturbation) + margin;
  spec.x_nodes = GradedNodes(-hx, hx, wl, wr, m.fine_spacing_m, m.coarse_spacing_m, m.growth);
  // the stitch plane crosses the block's middle; keep the mesh fine ±2.5 mm around it
  spec.z_nodes = GradedNodes(-hz, hz, -2.5e-3, 2.5e-3, m.fine_spacing_m, m.coarse_spacing_m, m.growth);
  spec.thickness_m = size_T_.y();
  spec.top_spacing_m = m.top_spacing_m;
  spec.bottom_spacing_m = m.coarse_spacing_m;
  spec.growth = m.growth;
  spec.top_height = [this](double x, double z) { return wound_.TopHeight(x, z); };
  if (s.tissue.material == "porcine_skin") {
    spec.layer_depths_m = {s.materials.porcine_skin.epidermis_thickness_m};
    layers_ = {{s.materials.porcine_skin.epidermis_youngs_modulus_pa, s.materials.porcine_skin.poisson_ratio},
               {s.materials.porcine_skin.dermis_youngs_modulus_pa, s.materials.porcine_skin.poisson_ratio}};
  } else {
    layers_ = {{s.materials.phantom.youngs_modulus_pa, s.materials.phantom.poisson_ratio}};
  }
  grid_ = MeshBlock(spec);
  // the block is bonded to its stage: the bottom nodes hold
  for (int n : grid_.BottomNodes())
    for (int a = 0; a < 3; ++a) fixed_.push_back(3 * n + a);
  u_.setZero(3 * grid_.num_nodes());
  top_ = grid_.TopTriangles();

  // boundary: top, bottom and four sides, each quad as two triangles, outward
  const int nx = grid_.nx, nz = grid_.nz, ny = grid_.ny;
  auto quad = [this](int a, int b, int c, int d) {  // a b c d counter-clockwise seen from outside
    boundary_.push_back({a, b, c});
    boundary_.push_back({a, c, d});
  };
  boundary_ = top_;
  for (int k = 0; k + 1 < nz; ++k)
    for (int i = 0; i + 1 < nx; ++i)  // bottom, seen from below
      quad(grid_.Node(i, k, 0), grid_.Node(i + 1, k, 0), grid_.Node(i + 1, k + 1, 0), grid_.Node(i, k + 1, 0));
  for (int k = 0; k + 1 < nz; ++k)
    for (int j = 0; j + 1 < ny; ++j) {
      quad(grid_.Node(0, k, j), grid_.Node(0, k + 1, j), grid_.Node(0, k + 1, j + 1), grid_.Node(0, k, j + 1));  // −x
      quad(grid_.Node(nx - 1, k, j), grid_.Node(nx - 1, k, j + 1), grid_.Node(nx - 1, k + 1, j + 1),
           grid_.Node(nx - 1, k + 1, j));  // +x
    }
  for (int i = 0; i + 1 < nx; ++i)
    for (int j = 0; j + 1 < ny; ++j) {
      quad(grid_.Node(i, 0, j), grid_.Node(i, 0, j + 1), grid_.Node(i + 1, 0, j + 1), grid_.Node(i + 1, 0, j));  // −z
      quad(grid_.Node(i, nz - 1, j), grid_.Node(i + 1, nz - 1, j), grid_.Node(i + 1, nz - 1, j + 1),
           grid_.Node(i, nz - 1, j + 1));  // +z
    }
}

Tissue::~Tissue() {
  if (pending_.valid()) pending_.wait();  // (the thread reads the grid)
}

std::vector<ElasticMaterial> Tissue::Layers() const { return layers_; }

const ElasticSolver& Tissue::Solver() const {
  if (!solver_) {
    if (pending_.valid()) {
      const auto t0 = std::chrono::steady_clock::now();
      solver_ = pending_.get();
      solver_wait_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    } else {
      solver_ = std::make_unique<ElasticSolver>(grid_, layers_, fixed_);
    }
  }
  return *solver_;
}

void Tissue::PrepareSolver() const {
  if (solver_ || pending_.valid()) return;
  pending_ = std::async(std::launch::async, [this] {
    // (at the priority of the calibration's threads, which it shares the
    // cores with: at idle priority it got too little of them and the
    // execution waited about 2 s for it with a core idle. The factor does not
    // depend on when it is computed.)
#ifdef OCTSUTURE_HAVE_OPENBLAS
    // on one BLAS thread beside the work it overlaps (OpenBLAS's idle
    // threads spin), every core again for the solves after it
    const int threads = openblas_get_num_threads();
    openblas_set_num_threads(1);
    struct Restore {
      int n;
      ~Restore() { openblas_set_num_threads(n); }
    } restore{threads};
#endif
    return std::make_unique<ElasticSolver>(grid_, layers_, fixed_);
  });
}

void Tissue::SetDisplacement(const Eigen::VectorXd& u) {
  if (u.size() != u_.size()) throw std::invalid_argument("Tissue::SetDisplacement: wrong size");
  u_ = u;
}

Eigen::Vector3d Tissue::NodeW(int n) const { return X_WT_ * (grid_.X_T[n] + u_.segment<3>(3 * n)); }

}  // namespace octsuture::sim
