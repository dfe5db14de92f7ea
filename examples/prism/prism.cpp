// SPDX-License-Identifier: MIT
// A dispersive prism: a triangular glass prism with one index of refraction per colour channel
// (a dense flint: 1.60 red, 1.62 green, 1.66 blue). Each channel has its own geometry field,
// baked with its own index, and the renderer takes each pixel channel from its own field
// (PerChannel), so white light splits into colours.
#include "../common/configured.hpp"

namespace ls = lightslab;

struct Prism {
  using code = ls::Covered<ls::Direction3<ls::Half>>;
  using map = ls::LatLong;
  using model = ls::shading::Refract;
  static constexpr std::string_view name = "prism";
  static constexpr std::string_view summary = "dispersive flint prism (IOR 1.60 / 1.62 / 1.66), one field per channel";
  static constexpr bool dispersive = true;
  static void build(ls::Scene& s, const std::filesystem::path&) {
    // An equilateral triangle in x-y, extruded along z; turned so the viewer looks through two faces.
    ls::TriangleMesh m = ls::make_prism({0.0f, 0.7f}, {-0.6f, -0.35f}, {0.6f, -0.35f}, -0.6f, 0.6f);
    const glm::mat4 turn = glm::mat4(glm::vec4(0, 0, -1, 0), glm::vec4(0, 1, 0, 0), glm::vec4(1, 0, 0, 0), glm::vec4(0, 0, 0, 1));
    s.add(std::move(m), ls::Material::dispersive({1.60f, 1.62f, 1.66f}), turn);
  }
  static ls::PinholeCamera camera(std::uint32_t n) { return ls::examples::front_camera(n); }
  static ls::TwoPlane slab(const ls::Sphere& b, unsigned st, unsigned uv) { return ls::examples::front_slab(b, st, uv); }
};

int main(int argc, char** argv) try {
  return ls::examples::run_configured<Prism>(argc, argv, LIGHTSLAB_EXAMPLE_DATA);
} catch (const std::exception& e) {
  std::fprintf(stderr, "prism: %s\n", e.what());
  return 1;
}
