// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Gl, the OpenGL backend policy: `LightField<S, P, Gl>` is a field whose samples
/// also live on the GPU, so that `gl::TwoPassRenderer` renders it without uploading it again.
///
/// The storage is the CPU's dense storage (the host copy: every LightField call, lookups
/// included, works on it exactly as on `Cpu<>`, so a Gl field is tested against itself) plus a
/// device copy made on first use in a context: `storage().texture(ctx)` uploads it
/// (gl/texture.hpp: a 4D field as a 2D array texture, an environment map as padded tiles),
/// checks the context's limits, and keeps it until a sample is stored (`set`, `fill`: the next
/// `texture(ctx)` uploads again) or another context asks. Writes through `data()` must be
/// followed by `invalidate()`. A copy of the field copies the host samples, not the device copy.
/// The device copy is shared (std::shared_ptr) with the renderers that use it, so it outlives
/// neither them nor the field. Not thread-safe: use a Gl field's device copy from the thread
/// whose context made it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>

#include "../backend/cpu.hpp"
#include "../concepts/backend.hpp"
#include "../core/half.hpp"
#include "../sample/rgb.hpp"
#include "context.hpp"
#include "texture.hpp"

namespace lightslab {

namespace gl::detail {
/// What the uploads read of a field: its storage, parameterization and extents.
template <class St, class Param>
struct FieldView {
  using sample_type = typename St::sample_type;
  using parameterization_type = Param;
  static constexpr std::size_t rank = St::rank;
  const St* st;
  const Param* p;
  const St& storage() const noexcept { return *st; }
  const Param& param() const noexcept { return *p; }
  Extents<rank> extents() const noexcept { return st->extents(); }
};
}  // namespace gl::detail

struct Gl {
  template <SampleType S, std::size_t R>
  class storage : public Cpu<>::template storage<S, R> {
    using base = typename Cpu<>::template storage<S, R>;

   public:
    using sample_type = S;
    static constexpr std::size_t rank = R;

    explicit storage(const Extents<R>& extents) : base(extents) {}
    storage(const storage& o) : base(o) {}
    storage& operator=(const storage& o) {
      base::operator=(o);
      invalidate();
      return *this;
    }
    storage(storage&&) noexcept = default;
    storage& operator=(storage&&) noexcept = default;

    void store(const Extents<R>& idx, const S& s) noexcept {
      base::store(idx, s);
      device_.reset();
    }
    /// Drops the device copy (after writing through data()).
    void invalidate() noexcept { device_.reset(); }
    /// Whether a device copy for this context exists now.
    bool on_device(const gl::Context& ctx) const noexcept { return device_ && context_ == ctx.id(); }

    /// The device copy in ctx, uploaded now if there is none for ctx.
    /// @throws Error when the field does not fit the context; ContextError when it is not
    ///         current or lost.
    template <class Param>
    std::shared_ptr<const gl::FieldTexture> texture(const gl::Context& ctx, const Param& param) const {
      if (!on_device(ctx)) {
        const gl::detail::FieldView<base, Param> view{this, &param};
        if constexpr (R == 4)
          device_ = std::make_shared<gl::FieldTexture>(gl::upload_field(ctx, view));
        else
          device_ = std::make_shared<gl::FieldTexture>(gl::upload_environment(ctx, view));
        context_ = ctx.id();
      }
      return device_;
    }

   private:
    mutable std::shared_ptr<gl::FieldTexture> device_;
    mutable std::uint64_t context_ = 0;
  };
};

static_assert(BackendFor<Gl, Rgb<Half>, 4>);

}  // namespace lightslab
