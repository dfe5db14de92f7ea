// SPDX-License-Identifier: MIT
// A mirror: Suzanne as a perfect mirror. The geometry field's outgoing ray is the reflected one
// (after every bounce between the head's parts), stored as a half-float direction and looked up
// in the lat-long map the HDRI comes in.
#include "../common/configured.hpp"

namespace ls = lightslab;

struct Mirror {
  using code = ls::Covered<ls::Direction3<ls::Half>>;
  using map = ls::LatLong;
  using model = ls::shading::Refract;  // the path's outgoing ray, here the mirrored one
  static constexpr std::string_view name = "mirror";
  static constexpr std::string_view summary = "mirror Suzanne, half-float direction codes, lat-long map";
  static constexpr bool dispersive = false;
  static void build(ls::Scene& s, const std::filesystem::path& data) {
    ls::examples::add_normalized(s, ls::load_mesh(data / "suzanne.obj"), ls::Material::mirror());
  }
  static ls::PinholeCamera camera(std::uint32_t n) { return ls::examples::front_camera(n); }
  static ls::TwoPlane slab(const ls::Sphere& b, unsigned st, unsigned uv) { return ls::examples::front_slab(b, st, uv); }
};

int main(int argc, char** argv) try {
  return ls::examples::run_configured<Mirror>(argc, argv, LIGHTSLAB_EXAMPLE_DATA);
} catch (const std::exception& e) {
  std::fprintf(stderr, "mirror: %s\n", e.what());
  return 1;
}
