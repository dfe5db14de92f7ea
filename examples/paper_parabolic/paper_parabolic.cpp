// SPDX-License-Identifier: MIT
// The paper's own configuration (Heidrich et al. 1999, section 4): the geometry field stores, for
// every ray, the outgoing direction as 8-bit coordinates in a parabolic environment map
// (TexCoord2<unorm8>, as the paper's RGB-coded pixel textures), so pass 2 is one bilinear texture
// read. A parabolic map holds one hemisphere (+Z): the viewer looks along +Z through the glass
// bunny, and every refracted ray that leaves backwards is clamped to the map's rim.
#include "../common/configured.hpp"

namespace ls = lightslab;

struct PaperParabolic {
  using code = ls::Covered<ls::TexCoord2<ls::Unorm8>>;
  using map = ls::Parabolic;
  using model = ls::shading::Refract;
  static constexpr std::string_view name = "paper_parabolic";
  static constexpr std::string_view summary = "glass bunny (IOR 1.5), 8-bit parabolic-map codes, refraction";
  static constexpr bool dispersive = false;
  static void build(ls::Scene& s, const std::filesystem::path& data) {
    ls::examples::add_normalized(s, ls::load_mesh(data / "bunny.obj"), ls::Material::glass(1.5f));
  }
  // From -Z, looking along +Z (the hemisphere the map holds); the eye between (s,t) samples.
  static ls::PinholeCamera camera(std::uint32_t n) { return ls::examples::front_camera(n, -1.0f); }
  static ls::TwoPlane slab(const ls::Sphere& b, unsigned st, unsigned uv) { return ls::examples::front_slab(b, st, uv, -1.0f); }
};

int main(int argc, char** argv) try {
  return ls::examples::run_configured<PaperParabolic>(argc, argv, LIGHTSLAB_EXAMPLE_DATA);
} catch (const std::exception& e) {
  std::fprintf(stderr, "paper_parabolic: %s\n", e.what());
  return 1;
}
