// SPDX-License-Identifier: MIT
// A modern configuration: half-float coordinates in an octahedral map (the whole sphere in one
// square, no singular point, low distortion), with the Fresnel combination of the paper's
// section 4.2 (a second field holds the first-surface reflection and its Fresnel weight).
#include "../common/configured.hpp"

namespace ls = lightslab;

struct OctahedralHalf {
  using code = ls::Covered<ls::TexCoord2<ls::Half>>;
  using map = ls::Octahedral;
  using model = ls::shading::Fresnel;
  static constexpr std::string_view name = "octahedral_half";
  static constexpr std::string_view summary = "glass bunny (IOR 1.5), half-float octahedral-map codes, Fresnel";
  static constexpr bool dispersive = false;
  static void build(ls::Scene& s, const std::filesystem::path& data) {
    ls::examples::add_normalized(s, ls::load_mesh(data / "bunny.obj"), ls::Material::glass(1.5f));
  }
  static ls::PinholeCamera camera(std::uint32_t n) { return ls::examples::front_camera(n); }
  static ls::TwoPlane slab(const ls::Sphere& b, unsigned st, unsigned uv) { return ls::examples::front_slab(b, st, uv); }
};

int main(int argc, char** argv) try {
  return ls::examples::run_configured<OctahedralHalf>(argc, argv, LIGHTSLAB_EXAMPLE_DATA);
} catch (const std::exception& e) {
  std::fprintf(stderr, "octahedral_half: %s\n", e.what());
  return 1;
}
