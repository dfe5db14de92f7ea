// SPDX-License-Identifier: MIT
// PinholeCamera (core/camera.hpp): pixel centres at ((i + 0.5) / W, (j + 0.5) / H), row 0 at the
// top; the angles between rays against the exact pinhole geometry (tan of the half field of view
// scaled by the pixel-centre offset); unit directions; and the inputs it must refuse.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <lightslab/core/camera.hpp>
#include <lightslab/core/error.hpp>

#include "support/random.hpp"

namespace ls = lightslab;
using lightslab::test::Rng;

namespace {

double angle_between(const glm::vec3& a, const glm::vec3& b) {
  const glm::dvec3 x = glm::normalize(glm::dvec3(a)), y = glm::normalize(glm::dvec3(b));
  // atan2 of |cross| and dot: accurate for small and large angles alike
  return std::atan2(glm::length(glm::cross(x, y)), glm::dot(x, y));
}

double radians(double deg) { return deg * std::numbers::pi / 180.0; }

ls::PinholeCamera make_camera(std::uint32_t w, std::uint32_t h, float fov = 60.0f) {
  return ls::PinholeCamera({1.0f, 2.0f, 3.0f}, {1.0f, 2.0f, -7.0f}, {0.0f, 1.0f, 0.0f}, fov, w, h);
}

}  // namespace

TEST(PinholeCamera, BasisIsOrthonormalAndFollowsTheInputs) {
  const ls::PinholeCamera cam({0.0f, 0.0f, 0.0f}, {3.0f, 0.0f, 4.0f}, {0.0f, 2.0f, 0.5f}, 45.0f, 32, 16);
  EXPECT_NEAR(glm::length(cam.forward() - glm::vec3{0.6f, 0.0f, 0.8f}), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::length(cam.right()), 1.0f, 1e-6f);
  EXPECT_NEAR(glm::length(cam.true_up()), 1.0f, 1e-6f);
  EXPECT_NEAR(glm::dot(cam.forward(), cam.right()), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::dot(cam.forward(), cam.true_up()), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::dot(cam.right(), cam.true_up()), 0.0f, 1e-6f);
  EXPECT_GT(glm::dot(cam.true_up(), cam.up()), 0.0f) << "true_up is on the side of up";
  // right-handed screen: right x up = -forward (the camera looks down its -z)
  EXPECT_NEAR(glm::length(glm::cross(cam.right(), cam.true_up()) + cam.forward()), 0.0f, 1e-6f);
  EXPECT_EQ(cam.width(), 32u);
  EXPECT_EQ(cam.height(), 16u);
  EXPECT_EQ(cam.pixel_count(), 512u);
  EXPECT_EQ(cam.fov_y_degrees(), 45.0f);
}

TEST(PinholeCamera, CentreRayOfAnOddImageIsTheForwardDirection) {
  for (const auto& [w, h] : {std::pair{1u, 1u}, std::pair{5u, 3u}, std::pair{101u, 51u}}) {
    const ls::PinholeCamera cam = make_camera(w, h);
    const ls::Ray r = cam.ray(w / 2, h / 2);
    EXPECT_EQ(r.origin, cam.eye());
    EXPECT_NEAR(angle_between(r.direction, cam.forward()), 0.0, 1e-6) << w << " x " << h;
  }
}

TEST(PinholeCamera, TopLeftPixelLooksUpAndLeft) {
  const ls::PinholeCamera cam = make_camera(8, 6);
  const glm::vec3 d = cam.ray(0, 0).direction;
  EXPECT_GT(glm::dot(d, cam.true_up()), 0.0f) << "row 0 is the top";
  EXPECT_LT(glm::dot(d, cam.right()), 0.0f) << "column 0 is the left";
  const glm::vec3 e = cam.ray(7, 5).direction;
  EXPECT_LT(glm::dot(e, cam.true_up()), 0.0f);
  EXPECT_GT(glm::dot(e, cam.right()), 0.0f);
  EXPECT_GT(glm::dot(d, cam.forward()), 0.0f);
}

// Rays through pixel centres: the pixel-centre offset from the optical axis is (1 - 1/H) of the
// half image height, so the top-centre and bottom-centre rays of an odd-width image subtend
// 2 atan(tan(fov / 2) (1 - 1 / H)), which tends to the field of view as H grows.
TEST(PinholeCamera, VerticalAngleMatchesPixelCentreGeometry) {
  for (const float fov : {10.0f, 60.0f, 120.0f, 170.0f}) {
    double previous_gap = std::numeric_limits<double>::infinity();
    for (const std::uint32_t H : {1u, 2u, 3u, 10u, 100u, 1000u}) {
      const std::uint32_t W = 7;
      const ls::PinholeCamera cam = make_camera(W, H, fov);
      const double got = angle_between(cam.ray(W / 2, 0).direction, cam.ray(W / 2, H - 1).direction);
      const double want = 2.0 * std::atan(std::tan(radians(fov) / 2.0) * (1.0 - 1.0 / H));
      EXPECT_NEAR(got, want, 2e-6) << "fov " << fov << " H " << H;
      const double gap = radians(fov) - got;
      EXPECT_LE(gap, previous_gap + 1e-6) << "approaches the field of view as H grows";
      previous_gap = gap;
    }
    EXPECT_LT(previous_gap, radians(fov) * 0.01);
  }
}

TEST(PinholeCamera, HorizontalExtentFollowsTheAspectRatio) {
  for (const auto& [W, H] : {std::pair{64u, 32u}, std::pair{33u, 99u}, std::pair{640u, 480u}}) {
    const float fov = 50.0f;
    const ls::PinholeCamera cam = make_camera(W, H | 1u, fov);  // odd height: a centre row exists
    const std::uint32_t h = H | 1u;
    const double t = std::tan(radians(fov) / 2.0) * static_cast<double>(W) / h;
    const double want = 2.0 * std::atan(t * (1.0 - 1.0 / W));
    const double got = angle_between(cam.ray(0, h / 2).direction, cam.ray(W - 1, h / 2).direction);
    EXPECT_NEAR(got, want, 2e-6) << W << " x " << h;
  }
}

TEST(PinholeCamera, EveryPixelRayIsTheExactPinholeRay) {
  Rng rng("PinholeCamera.EveryPixelRayIsTheExactPinholeRay");
  SCOPED_TRACE(lightslab::test::seed_trace());
  for (int trial = 0; trial < 5; ++trial) {
    const glm::vec3 eye{rng.uniformf(-5, 5), rng.uniformf(-5, 5), rng.uniformf(-5, 5)};
    const glm::vec3 target = eye + glm::vec3{rng.uniformf(-1, 1), rng.uniformf(-1, 1), rng.uniformf(0.5f, 1.0f)};
    const glm::vec3 up{rng.uniformf(-0.3f, 0.3f), 1.0f, rng.uniformf(-0.3f, 0.3f)};
    const float fov = rng.uniformf(20.0f, 100.0f);
    const std::uint32_t W = rng.integer(1u, 40u), H = rng.integer(1u, 30u);
    const ls::PinholeCamera cam(eye, target, up, fov, W, H);
    // the camera basis, rebuilt in double from the inputs
    const glm::dvec3 f = glm::normalize(glm::dvec3(target - eye));
    const glm::dvec3 r = glm::normalize(glm::cross(f, glm::dvec3(up)));
    const glm::dvec3 u = glm::cross(r, f);
    const double th = std::tan(radians(fov) / 2.0), tw = th * W / H;
    const std::vector<ls::Ray> rays = cam.generate();
    ASSERT_EQ(rays.size(), std::size_t{W} * H);
    for (std::uint32_t j = 0; j < H; ++j) {
      for (std::uint32_t i = 0; i < W; ++i) {
        const double x = (i + 0.5) / W, y = (j + 0.5) / H;
        const glm::dvec3 want = glm::normalize(f + (2 * x - 1) * tw * r + (1 - 2 * y) * th * u);
        const ls::Ray& ray = rays[std::size_t{j} * W + i];
        // generate() is row-major, column fastest. (The same ray up to rounding: with FMA
        // contraction, GCC may fuse the same expression differently in the two call sites.)
        ASSERT_EQ(ray.origin, cam.ray(i, j).origin);
        ASSERT_LT(glm::length(ray.direction - cam.ray(i, j).direction), 1e-6f) << "pixel " << i << ", " << j;
        ASSERT_EQ(ray.origin, eye);
        ASSERT_NEAR(glm::length(glm::dvec3(ray.direction)), 1.0, 1e-6);
        ASSERT_LT(glm::length(glm::dvec3(ray.direction) - want), 2e-6) << "pixel " << i << ", " << j;
      }
    }
  }
}

TEST(PinholeCamera, GenerateRowsWritesTheRequestedRows) {
  const ls::PinholeCamera cam = make_camera(5, 4);
  std::vector<ls::Ray> out(10);
  cam.generate_rows(1, 3, out);
  for (std::uint32_t j = 1; j < 3; ++j)
    for (std::uint32_t i = 0; i < 5; ++i) {
      EXPECT_EQ(out[(j - 1) * 5 + i].origin, cam.eye());
      EXPECT_LT(glm::length(out[(j - 1) * 5 + i].direction - cam.ray(i, j).direction), 1e-6f);
    }
  EXPECT_NEAR(glm::length(cam.ray_at(0.5f, 0.5f).direction - cam.forward()), 0.0f, 1e-6f);
}

namespace {
template <class Fn>
void expect_camera_error(Fn&& fn, const char* word) {
  try {
    fn();
    ADD_FAILURE() << "no lightslab::Error (expected one about '" << word << "')";
  } catch (const ls::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("PinholeCamera"), std::string::npos) << what;
    EXPECT_NE(what.find(word), std::string::npos) << "'" << word << "' not in: " << what;
  }
}
}  // namespace

TEST(PinholeCamera, RejectsInvalidInput) {
  const glm::vec3 eye{0.0f}, target{0.0f, 0.0f, -1.0f}, up{0.0f, 1.0f, 0.0f};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_NO_THROW(ls::PinholeCamera(eye, target, up, 60.0f, 4, 4));
  expect_camera_error([&] { ls::PinholeCamera(eye, eye, up, 60.0f, 4, 4); }, "coincide");
  expect_camera_error([&] { ls::PinholeCamera(eye, target, {0.0f, 0.0f, 2.0f}, 60.0f, 4, 4); }, "parallel");
  expect_camera_error([&] { ls::PinholeCamera(eye, target, {0.0f, 0.0f, -1.0f}, 60.0f, 4, 4); }, "parallel");
  expect_camera_error([&] { ls::PinholeCamera(eye, target, glm::vec3(0.0f), 60.0f, 4, 4); }, "parallel");
  expect_camera_error([&] { ls::PinholeCamera(eye, target, up, 0.0f, 4, 4); }, "field of view");
  expect_camera_error([&] { ls::PinholeCamera(eye, target, up, 180.0f, 4, 4); }, "field of view");
  expect_camera_error([&] { ls::PinholeCamera(eye, target, up, -30.0f, 4, 4); }, "field of view");
  expect_camera_error([&] { ls::PinholeCamera(eye, target, up, 60.0f, 0, 4); }, "width and height");
  expect_camera_error([&] { ls::PinholeCamera(eye, target, up, 60.0f, 4, 0); }, "width and height");
  expect_camera_error([&] { ls::PinholeCamera(eye, target, up, nan, 4, 4); }, "finite");
  expect_camera_error([&] { ls::PinholeCamera({nan, 0.0f, 0.0f}, target, up, 60.0f, 4, 4); }, "finite");
  expect_camera_error([&] { ls::PinholeCamera(eye, {0.0f, inf, 0.0f}, up, 60.0f, 4, 4); }, "finite");
  expect_camera_error([&] { ls::PinholeCamera(eye, target, {0.0f, nan, 0.0f}, 60.0f, 4, 4); }, "finite");
}
