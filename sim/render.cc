#include "sim/render.h"

#include "octsuture/oct/oct.h"

#include <GL/osmesa.h>
#include <png.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include <mujoco/mujoco.h>

namespace octsuture::sim {

void WritePng(const Image& img, const std::string& path) { WritePngRgb(path, img.rgb.data(), img.height, img.width); }

struct OffscreenRenderer::Impl {
  OSMesaContext ctx = nullptr;
  std::vector<unsigned char> buffer;  // OSMesa's colour buffer, RGBA
  int width = 0, height = 0;
  mjvScene scn;
  mjrContext con;
  mjvOption opt;
  mjvCamera cam;
};

OffscreenRenderer::OffscreenRenderer(const mjModel* m, int width, int height) : impl_(std::make_unique<Impl>()) {
  if (width > m->vis.global.offwidth || height > m->vis.global.offheight)
    throw std::invalid_argument("renderer: " + std::to_string(width) + "x" + std::to_string(height) +
                                " is larger than the model's offscreen buffer " + std::to_string(m->vis.global.offwidth) +
                                "x" + std::to_string(m->vis.global.offheight));
  Impl& r = *impl_;
  r.width = width;
  r.height = height;
  r.ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (!r.ctx) throw std::runtime_error("renderer: OSMesa could not create a context");
  r.buffer.resize(static_cast<size_t>(m->vis.global.offwidth) * m->vis.global.offheight * 4);
  if (!OSMesaMakeCurrent(r.ctx, r.buffer.data(), GL_UNSIGNED_BYTE, m->vis.global.offwidth, m->vis.global.offheight))
    throw std::runtime_error("renderer: OSMesa could not make its context current");
  mjv_defaultScene(&r.scn);
  mjr_defaultContext(&r.con);
  mjv_defaultOption(&r.opt);
  mjv_defaultCamera(&r.cam);
  mjv_makeScene(m, &r.scn, 4000);
  mjr_makeContext(m, &r.con, mjFONTSCALE_100);
  mjr_setBuffer(mjFB_OFFSCREEN, &r.con);
  if (r.con.currentBuffer != mjFB_OFFSCREEN) throw std::runtime_error("renderer: no offscreen buffer");
}

OffscreenRenderer::~OffscreenRenderer() {
  mjr_freeContext(&impl_->con);
  mjv_freeScene(&impl_->scn);
  if (impl_->ctx) OSMesaDestroyContext(impl_->ctx);
}

void OffscreenRenderer::UploadMesh(const mjModel* m, int mesh_id) { mjr_uploadMesh(m, &impl_->con, mesh_id); }

Image OffscreenRenderer::Render(const mjModel* m, mjData* d, const std::string& camera) {
  Impl& r = *impl_;
  const int cam = mj_name2id(m, mjOBJ_CAMERA, camera.c_str());
  if (cam < 0) throw std::invalid_argument("renderer: the scene has no camera '" + camera + "'");
  r.cam.type = mjCAMERA_FIXED;
  r.cam.fixedcamid = cam;
  mjv_updateScene(m, d, &r.opt, nullptr, &r.cam, mjCAT_ALL, &r.scn);
  const mjrRect viewport{0, 0, r.width, r.height};
  mjr_render(viewport, &r.scn, &r.con);
  Image img;
  img.width = r.width;
  img.height = r.height;
  std::vector<unsigned char> bottom_up(static_cast<size_t>(r.width) * r.height * 3);
  mjr_readPixels(bottom_up.data(), nullptr, viewport, &r.con);
  img.rgb.resize(bottom_up.size());
  const size_t row = static_cast<size_t>(r.width) * 3;
  for (int y = 0; y < r.height; ++y)
    std::copy_n(bottom_up.data() + (r.height - 1 - y) * row, row, img.rgb.data() + y * row);
  return img;
}

}  // namespace octsuture::sim
