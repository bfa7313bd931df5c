#include "octsuture/oct/picture.h"

#include <algorithm>
#include <cmath>

#include "octsuture/oct/oct.h"

namespace octsuture {

Picture::Picture(const std::uint8_t* grey, int rows, int cols) : rows_(rows), cols_(cols), rgb_(3ULL * rows * cols) {
  for (size_t i = 0; i < static_cast<size_t>(rows) * cols; ++i) rgb_[3 * i] = rgb_[3 * i + 1] = rgb_[3 * i + 2] = grey[i];
}

void Picture::Put(int x, int y, const Rgb& c) {
  if (x < 0 || y < 0 || x >= cols_ || y >= rows_) return;
  std::uint8_t* p = &rgb_[3 * (static_cast<size_t>(y) * cols_ + x)];
  p[0] = c[0], p[1] = c[1], p[2] = c[2];
}

void Picture::Dot(double x, double y, double r, const Rgb& c) {
  for (int yy = static_cast<int>(std::floor(y - r)); yy <= static_cast<int>(std::ceil(y + r)); ++yy)
    for (int xx = static_cast<int>(std::floor(x - r)); xx <= static_cast<int>(std::ceil(x + r)); ++xx)
      if ((xx - x) * (xx - x) + (yy - y) * (yy - y) <= r * r) Put(xx, yy, c);
}

void Picture::Cross(double x, double y, double h, const Rgb& c, double width) {
  Line(x - h, y - h, x + h, y + h, c, width);
  Line(x - h, y + h, x + h, y - h, c, width);
}

void Picture::Line(double x0, double y0, double x1, double y1, const Rgb& c, double width) {
  if (!std::isfinite(x0) || !std::isfinite(y0) || !std::isfinite(x1) || !std::isfinite(y1)) return;
  const double len = std::hypot(x1 - x0, y1 - y0);
  const int n = std::max(1, static_cast<int>(std::ceil(len * 2.0)));
  const double r = 0.5 * width;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    const double x = x0 + t * (x1 - x0), y = y0 + t * (y1 - y0);
    if (r <= 0.5) Put(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y)), c);
    else Dot(x, y, r, c);
  }
}

void Picture::Polyline(const std::vector<Eigen::Vector2d>& xy, const Rgb& c, double width) {
  for (size_t i = 1; i < xy.size(); ++i) Line(xy[i - 1].x(), xy[i - 1].y(), xy[i].x(), xy[i].y(), c, width);
}

void Picture::Write(const std::string& path) const { WritePngRgb(path, rgb_.data(), rows_, cols_); }

}  // namespace octsuture
