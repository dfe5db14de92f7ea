// SPDX-License-Identifier: MIT
// choose_field: the cheapest configuration meeting a budget, from one-axis-at-a-time curves,
// against an exactly additive error model (where the prediction must be exact).
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <vector>

#include <lightslab/render/choose.hpp>

namespace ls = lightslab;

namespace {

// Errors that add in MSE by construction: MSE = a/st^2 + b/uv^2 + q(precision) + k(code).
double q_of(const std::string& p) { return p == "unorm8" ? 2e-3 : p == "unorm16" ? 1e-7 : p == "f16" ? 1e-7 : 0.0; }
double k_of(const std::string& c) { return c == "direction3" ? 0.0 : c == "latlong" ? 2e-5 : 5e-5; }
double psnr(unsigned st, unsigned uv, const std::string& p, const std::string& c) {
  const double mse = 0.04 / (st * st) + 4.0 / (double(uv) * uv) + q_of(p) + k_of(c);
  return -10.0 * std::log10(mse);
}
ls::FieldConfig point(unsigned st, unsigned uv, const std::string& p = "f16", const std::string& c = "direction3") {
  ls::FieldConfig f;
  f.st = st;
  f.uv = uv;
  f.precision = p;
  f.code = c;
  f.psnr = psnr(st, uv, p, c);
  f.mib = double(st) * st * uv * uv * ls::field_sample_bytes(c, p) / 1048576.0;
  f.frame_ms = 10.0 + (p == "f32" ? 2.0 : 0.0) + (c == "direction3" ? 0.0 : -3.0);
  return f;
}

ls::FieldBudget budget(std::optional<double> target, std::optional<double> max_mib = {}, std::optional<double> max_ms = {},
                       ls::FieldBudget::Cheapest cheapest = ls::FieldBudget::Cheapest::memory) {
  ls::FieldBudget b;
  b.target_psnr = target;
  b.max_mib = max_mib;
  b.max_frame_ms = max_ms;
  b.cheapest = cheapest;
  return b;
}

std::vector<ls::FieldConfig> report() {  // the report's shape: axes through the centre (16, 128, f16, direction3)
  return {point(8, 128), point(16, 128), point(24, 128), point(16, 64), point(16, 256),
          point(16, 128, "f32"), point(16, 128, "unorm16"), point(16, 128, "unorm8"),
          point(16, 128, "f16", "latlong"), point(16, 128, "f16", "octahedral")};
}

}  // namespace

TEST(Choose, PredictionsOfAnAdditiveModelAreExact) {
  const auto all = ls::predict_field_configs(report());
  // 3 st x 3 uv x 4 precisions of direction codes, and 3 x 3 of each coordinate code at f16.
  EXPECT_EQ(all.size(), 3u * 3u * 4u + 2u * 3u * 3u);
  for (const auto& f : all) {
    EXPECT_NEAR(f.psnr, psnr(f.st, f.uv, f.precision, f.code), 1e-9) << f.code << " " << f.precision << " " << f.st << " " << f.uv;
    EXPECT_NEAR(f.mib, point(f.st, f.uv, f.precision, f.code).mib, 1e-9);
  }
  EXPECT_EQ(std::count_if(all.begin(), all.end(), [](const ls::FieldConfig& f) { return !f.predicted; }), 10);
}

TEST(Choose, TheCheapestConfigurationThatMeetsTheTarget) {
  const auto m = report();
  const auto all = ls::predict_field_configs(m);
  for (const double target : {20.0, 24.0, 26.0, 28.0}) {
    const auto c = ls::choose_field(m, budget(target));
    // Brute force over the same candidates.
    const ls::FieldConfig* want = nullptr;
    for (const auto& f : all)
      if (f.psnr >= target && (!want || f.mib < want->mib || (f.mib == want->mib && f.frame_ms < want->frame_ms))) want = &f;
    if (!want) {
      EXPECT_FALSE(c) << target;
      continue;
    }
    ASSERT_TRUE(c) << target;
    EXPECT_EQ(*c, *want) << target;
    EXPECT_GE(c->psnr, target);
  }
  // 8 bits where they meet the budget: a loose target picks unorm8, a tight one does not.
  const auto loose = ls::choose_field(m, budget(20.0));
  ASSERT_TRUE(loose);
  EXPECT_EQ(loose->precision, "unorm8");
  const auto tight = ls::choose_field(m, budget(28.0));
  ASSERT_TRUE(tight);
  EXPECT_NE(tight->precision, "unorm8");
  EXPECT_NE(tight->precision, "f32") << "f32 costs memory and gains nothing over f16 here";
  // Out of reach: nothing.
  EXPECT_FALSE(ls::choose_field(m, budget(60.0)));
  // Limits only: the best PSNR within them.
  const auto within = ls::choose_field(m, budget({}, 64.0));
  ASSERT_TRUE(within);
  EXPECT_LE(within->mib, 64.0);
  for (const auto& f : all)
    if (f.mib <= 64.0) {
      EXPECT_LE(f.psnr, within->psnr + 1e-12);
    }
  // Cheapest in time: a coordinate code (3 ms faster here) when it meets the target.
  const auto fast = ls::choose_field(m, budget(24.0, {}, {}, ls::FieldBudget::Cheapest::time));
  ASSERT_TRUE(fast);
  EXPECT_NE(fast->code, "direction3");
  EXPECT_THROW(ls::predict_field_configs({}), ls::Error);
}

TEST(Choose, TheMapWhereItMeetsTheTargetALightFieldOnlyWhereNeeded) {
  // The shape of bench/report's room scenes: with the walls near, the map seen from the centre
  // is far off and only the light fields reach a target; with them far, the map is the best.
  const std::vector<ls::IlluminationConfig> near = {
      {false, 0, 0, 32.0, 2.5, 17.0}, {true, 8, 16, 40.6, 5.0, 19.0}, {true, 16, 24, 55.0, 5.4, 22.5}, {true, 24, 32, 90.0, 5.9, 24.0}};
  const std::vector<ls::IlluminationConfig> far = {
      {false, 0, 0, 32.0, 2.5, 38.0}, {true, 8, 16, 40.6, 5.0, 24.0}, {true, 16, 24, 55.0, 5.4, 25.0}, {true, 24, 32, 90.0, 5.9, 25.5}};
  const auto lf = ls::choose_illumination(near, budget(21.0));
  ASSERT_TRUE(lf);
  EXPECT_TRUE(lf->light_field);
  EXPECT_EQ(lf->st, 16u);
  EXPECT_EQ(lf->uv, 24u);
  const auto map = ls::choose_illumination(far, budget(30.0));
  ASSERT_TRUE(map);
  EXPECT_FALSE(map->light_field);
  // Cheapest in time: the map too, where it meets the target.
  const auto fast = ls::choose_illumination(far, budget(20.0, {}, {}, ls::FieldBudget::Cheapest::time));
  ASSERT_TRUE(fast);
  EXPECT_FALSE(fast->light_field);
  // Out of reach, or no room for it.
  EXPECT_FALSE(ls::choose_illumination(near, budget(30.0)));
  EXPECT_FALSE(ls::choose_illumination(near, budget(21.0, 50.0)));
  // Limits only: the best PSNR within them.
  const auto best = ls::choose_illumination(near, budget({}, 60.0));
  ASSERT_TRUE(best);
  EXPECT_EQ(best->st, 16u);
  EXPECT_TRUE(ls::choose_illumination(std::vector<ls::IlluminationConfig>{}, budget(1.0)) == std::nullopt);
}
