// EXPECT-ERROR: needs an interpolable sample type
// Linear (the default filter) on a sample whose traits say interpolable = false (an object id:
// averaging ids is meaningless) stops at reconstruct's static_assert, whose message names the fix.
// The positive twin asks for Nearest and must compile.
#include <lightslab/lightslab.hpp>

#include "support/archetypes.hpp"

int main() {
  using lightslab::test::ObjectId;
  using lightslab::test::PlanarArchetype;
  static_assert(lightslab::SampleType<ObjectId> && !lightslab::InterpolableSample<ObjectId>);
  lightslab::LightField<ObjectId, PlanarArchetype> field(PlanarArchetype(4, 4));
#ifdef LIGHTSLAB_POSITIVE_TWIN
  const std::uint32_t id = field.at_coord(glm::vec2(0.5f), lightslab::Nearest{});
#else
  const std::uint32_t id = field.at_coord(glm::vec2(0.5f));
#endif
  return id == 0 ? 0 : 1;
}
