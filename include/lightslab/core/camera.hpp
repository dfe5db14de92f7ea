// SPDX-License-Identifier: MIT
/// @file
/// lightslab::PinholeCamera: eye, target, up, vertical field of view in degrees, width x height.
///
/// Pixel (i, j) is centred at ((i + 0.5) / W, (j + 0.5) / H) of the image rectangle; row 0 is
/// the top of the image, column 0 its left. The camera looks from `eye` towards `target`; `up`
/// need not be orthogonal to the view direction but must not be parallel to it. Rays have unit
/// directions and start at the eye. Any finite eye, target and up work, however far apart (up to
/// the whole float range) or close (denormal differences) and however long `up` is; so does any
/// finite image point of ray_at. NaN or infinite image points give a direction that is not finite,
/// which every parameterization reports `invalid` and the tracer passes as a miss.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <sstream>
#include <type_traits>
#include <vector>

#include "../detail/simd.hpp"
#include "error.hpp"
#include "ray.hpp"

namespace lightslab {

class PinholeCamera {
 public:
  /// @throws Error when the eye equals the target, `up` is parallel to the view direction,
  ///         the field of view is not in (0, 180) degrees, a size is zero, or an input is not finite.
  PinholeCamera(glm::vec3 eye, glm::vec3 target, glm::vec3 up, float fov_y_degrees,
                std::uint32_t width, std::uint32_t height)
      : eye_(eye), target_(target), up_(up), fov_y_degrees_(fov_y_degrees), width_(width),
        height_(height) {
    if (!all_finite(eye) || !all_finite(target) || !all_finite(up) || !std::isfinite(fov_y_degrees))
      fail("eye, target, up and field of view must be finite");
    if (width == 0 || height == 0) fail("width and height must be at least 1");
    if (!(fov_y_degrees > 0.0f && fov_y_degrees < 180.0f))
      fail("vertical field of view must be in (0, 180) degrees");
    // Scaled by powers of two (exactly: the same bits as unscaled wherever those are finite), so
    // that lengths neither overflow nor underflow: eyes and targets FLT_MAX or 1e-45 apart, ups
    // of any length. A difference that overflows float is taken in double first.
    glm::vec3 view = target - eye;
    if (!all_finite(view)) view = glm::vec3((glm::dvec3(target) - glm::dvec3(eye)) * 0x1p-64);
    view = pow2_scaled(view);
    const float len = glm::length(view);
    if (!(len > 0.0f)) fail("eye and target coincide");
    forward_ = view / len;
    const glm::vec3 u = pow2_scaled(up);
    const glm::vec3 r = glm::cross(forward_, u);
    const float rl = glm::length(r);
    if (!(rl > 1e-6f * glm::length(u))) fail("up is parallel to the view direction (or zero)");
    right_ = r / rl;
    true_up_ = glm::cross(right_, forward_);
    const float h = std::tan(0.5f * fov_y_degrees * 0.017453292519943295f);
    half_h_ = h;
    half_w_ = h * static_cast<float>(width) / static_cast<float>(height);
  }

  std::uint32_t width() const noexcept { return width_; }
  std::uint32_t height() const noexcept { return height_; }
  std::size_t pixel_count() const noexcept { return std::size_t{width_} * height_; }
  glm::vec3 eye() const noexcept { return eye_; }
  glm::vec3 target() const noexcept { return target_; }
  glm::vec3 up() const noexcept { return up_; }
  float fov_y_degrees() const noexcept { return fov_y_degrees_; }
  /// Unit view direction, and the camera's right and (orthogonalized) up axes.
  glm::vec3 forward() const noexcept { return forward_; }
  glm::vec3 right() const noexcept { return right_; }
  glm::vec3 true_up() const noexcept { return true_up_; }

  /// The ray through the point (x, y) of the image, both in [0, 1], y = 0 at the top.
  Ray ray_at(float x, float y) const noexcept {
    const glm::vec3 d = image_point(horizontal(x), row_base(vertical(y)));
    const float dd = detail::madd(d.z, d.z, detail::madd(d.y, d.y, d.x * d.x));
    if (dd <= 0x1p100f) return {eye_, d * (1.0f / std::sqrt(dd))};  // |d| >= 1: d . forward = 1
    return far_ray(x, y);
  }

  /// The ray through the centre of pixel (i, j): column i, row j (row 0 at the top).
  Ray ray(std::uint32_t i, std::uint32_t j) const noexcept { return ray_at(column_x(i), row_y(j)); }

  /// Writes the rays of rows [row_begin, row_end) into `out`, row-major, column fastest: out[k]
  /// is ray(i, j) bit for bit (detail::block_lanes columns at a time in vector code).
  /// @pre out.size() >= (row_end - row_begin) * width()
  void generate_rows(std::uint32_t row_begin, std::uint32_t row_end, std::span<Ray> out) const noexcept {
    generate_rows_into(row_begin, row_end, out.data(), nullptr);
  }
  /// generate_rows, and the rays' directions again, contiguous: directions[k] = out[k].direction
  /// (what an environment-map lookup of the background reads).
  /// @pre out.size() and directions.size() >= (row_end - row_begin) * width()
  void generate_rows(std::uint32_t row_begin, std::uint32_t row_end, std::span<Ray> out,
                     std::span<glm::vec3> directions) const noexcept {
    generate_rows_into(row_begin, row_end, out.data(), directions.data());
  }

  /// All rays of the frame, row-major (index j * width + i).
  std::vector<Ray> generate() const {
    std::vector<Ray> rays(pixel_count());
    generate_rows(0, height_, rays);
    return rays;
  }

 private:

  void generate_rows_into(std::uint32_t row_begin, std::uint32_t row_end, Ray* out, glm::vec3* dirs) const noexcept {
    std::size_t k = 0;
    for (std::uint32_t j = row_begin; j < row_end; ++j) {
      const float y = row_y(j);
      const glm::vec3 base = row_base(vertical(y));
      std::uint32_t i = 0;
#if defined(LIGHTSLAB_VECTOR_EXT)
      constexpr std::size_t W = detail::block_lanes;
      using detail::f32xN;
      f32xN lane{};
      for (std::size_t l = 0; l < W; ++l) lane[l] = static_cast<float>(l);
      for (; i + W <= width_; i += W, k += W) {
        // column_x, horizontal, image_point and the normalization of ray_at, lane-wise
        const f32xN x = (lane + static_cast<float>(i) + 0.5f) / static_cast<float>(width_);
        const f32xN a = (2.0f * x - 1.0f) * half_w_;
        const f32xN dx = detail::madd(a, detail::splat(right_.x), detail::splat(base.x));
        const f32xN dy = detail::madd(a, detail::splat(right_.y), detail::splat(base.y));
        const f32xN dz = detail::madd(a, detail::splat(right_.z), detail::splat(base.z));
        const f32xN dd = detail::madd(dz, dz, detail::madd(dy, dy, dx * dx));
        const f32xN inv = 1.0f / detail::sqrt_of(dd);
        const f32xN nx = dx * inv, ny = dy * inv, nz = dz * inv;
        const auto near = dd <= 0x1p100f;
        if (detail::mask_bits(near) == (1u << W) - 1u) {
          static_assert(sizeof(Ray) == 6 * sizeof(float) && std::is_trivially_copyable_v<Ray>);
          const f32xN soa[6] = {detail::splat(eye_.x), detail::splat(eye_.y), detail::splat(eye_.z), nx, ny, nz};
          detail::store_aos<6>(out + k, soa);  // whole registers, not one float at a time
          if (dirs) {
            static_assert(sizeof(glm::vec3) == 3 * sizeof(float) && std::is_trivially_copyable_v<glm::vec3>);
            const f32xN d[3] = {nx, ny, nz};
            detail::store_aos<3>(dirs + k, d);
          }
        } else {
          for (std::size_t l = 0; l < W; ++l) {
            out[k + l] = near[l] ? Ray{eye_, {nx[l], ny[l], nz[l]}} : far_ray(x[l], y);
            if (dirs) dirs[k + l] = out[k + l].direction;
          }
        }
      }
#endif
      for (; i < width_; ++i, ++k) {
        out[k] = ray_at(column_x(i), y);
        if (dirs) dirs[k] = out[k].direction;
      }
    }
  }

  float column_x(std::uint32_t i) const noexcept { return (static_cast<float>(i) + 0.5f) / static_cast<float>(width_); }
  float row_y(std::uint32_t j) const noexcept { return (static_cast<float>(j) + 0.5f) / static_cast<float>(height_); }
  /// The offsets of image point (x, y) along right_ and true_up_ (2x and 2y are exact).
  float horizontal(float x) const noexcept { return (2.0f * x - 1.0f) * half_w_; }
  float vertical(float y) const noexcept { return (1.0f - 2.0f * y) * half_h_; }
  /// forward + b up, then + a right: fused explicitly, so that ray_at and generate_rows's lanes
  /// round alike whatever the compiler contracts.
  glm::vec3 row_base(float b) const noexcept {
    return {detail::madd(b, true_up_.x, forward_.x), detail::madd(b, true_up_.y, forward_.y),
            detail::madd(b, true_up_.z, forward_.z)};
  }
  glm::vec3 image_point(float a, const glm::vec3& base) const noexcept {
    return {detail::madd(a, right_.x, base.x), detail::madd(a, right_.y, base.y), detail::madd(a, right_.z, base.z)};
  }
  /// A point far outside the image (or a NaN one, which stays NaN): in double, where the
  /// offsets cannot overflow.
  Ray far_ray(float x, float y) const noexcept {
    const glm::dvec3 e = glm::dvec3(forward_) + ((2.0 * x - 1.0) * half_w_) * glm::dvec3(right_) +
                         ((1.0 - 2.0 * y) * half_h_) * glm::dvec3(true_up_);
    return {eye_, glm::vec3(e / glm::length(e))};
  }

  [[noreturn]] static void fail(const char* what) {
    std::ostringstream s;
    s << "lightslab::PinholeCamera: " << what;
    throw Error(s.str());
  }

  glm::vec3 eye_, target_, up_;
  float fov_y_degrees_;
  std::uint32_t width_, height_;
  glm::vec3 forward_{}, right_{}, true_up_{};
  float half_w_ = 0, half_h_ = 0;
};

}  // namespace lightslab
