// EXPECT-ERROR: satisfaction of .*WritableStorage<
// fill_index needs a storage that can be written sample by sample (WritableStorage); a read-only
// backend (the fetch-only archetype) is refused by the member's constraint. The positive twin
// builds the same field from samples handed to the storage, which is how read-only storage is
// filled, and must compile.
#include <vector>

#include <lightslab/lightslab.hpp>

#include "support/archetypes.hpp"

int main() {
  using lightslab::test::FetchOnlyBackend;
  using lightslab::test::PlanarArchetype;
  using Field = lightslab::LightField<lightslab::Rgb<float>, PlanarArchetype, FetchOnlyBackend>;
  const PlanarArchetype param(2, 2);
#ifdef LIGHTSLAB_POSITIVE_TWIN
  Field field(param, Field::storage_type(param.extents(), std::vector<lightslab::Rgb<float>>(4)));
#else
  Field field(param);
  field.fill_index([](const auto&) { return lightslab::Rgb<float>{}; });
#endif
  return field.size() == 4 ? 0 : 1;
}
