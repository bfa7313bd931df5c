// Simple RGB pictures for the results: a grey image with coloured marks
// drawn on it (polylines, dots, crosses), written as PNG.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace octsuture {

using Rgb = std::array<std::uint8_t, 3>;
inline constexpr Rgb kRed{230, 40, 40}, kGreen{40, 220, 60}, kBlue{60, 110, 255}, kYellow{250, 220, 30},
    kCyan{40, 220, 230}, kMagenta{230, 60, 230}, kWhite{255, 255, 255}, kOrange{255, 150, 30};

class Picture {
 public:
  // grey: rows × cols, row-major
  Picture(const std::uint8_t* grey, int rows, int cols);
  int rows() const { return rows_; }
  int cols() const { return cols_; }
  // (x, y) = (column, row), fractional
  void Dot(double x, double y, double radius, const Rgb& c);
  void Cross(double x, double y, double half, const Rgb& c, double width = 1.0);
  void Line(double x0, double y0, double x1, double y1, const Rgb& c, double width = 1.0);
  void Polyline(const std::vector<Eigen::Vector2d>& xy, const Rgb& c, double width = 1.0);
  void Write(const std::string& path) const;

 private:
  void Put(int x, int y, const Rgb& c);
  int rows_, cols_;
  std::vector<std::uint8_t> rgb_;
};

}  // namespace octsuture
