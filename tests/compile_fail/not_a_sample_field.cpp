// EXPECT-ERROR: satisfaction of .*SampleType<S>.*NotASample
// A LightField over a type with no sample_traits specialization is refused by the SampleType
// concept in LightField's template head, and the diagnostic names the concept. The positive twin
// stores Rgb<float> instead and must compile.
#include <lightslab/lightslab.hpp>

namespace {
struct NotASample {
  float r = 0, g = 0, b = 0;
  friend bool operator==(const NotASample&, const NotASample&) = default;
};
}  // namespace

#ifdef LIGHTSLAB_POSITIVE_TWIN
using Stored = lightslab::Rgb<float>;
#else
using Stored = NotASample;
#endif

int main() {
  const lightslab::TwoPlane slab(lightslab::PlaneRect{.z = 0.0f}, lightslab::PlaneRect{.z = 1.0f});
  lightslab::LightField<Stored, lightslab::TwoPlane> field(slab);
  return field.size() == 16 ? 0 : 1;
}
