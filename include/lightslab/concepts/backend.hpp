// SPDX-License-Identifier: MIT
/// @file
/// The BackendFor concept: a backend policy B provides, for a sample type S and a rank R, a
/// storage type `B::storage<S, R>` holding a rank-R grid of samples.
///
/// Like mdspan's accessor, `fetch(index)` returns a sample *by value*, so a storage need not keep
/// samples as such: a vector-quantized storage decodes `codebook[indices[...]]` there. Samples are
/// addressed by an Extents-like index, dimension 0 fastest. A storage that can also be written
/// sample by sample (dense storage) models WritableStorage. A storage names its `sample_type`
/// and `rank`.
#pragma once

#include <concepts>
#include <cstddef>

#include "parameterization.hpp"
#include "sample.hpp"

namespace lightslab {

template <class B, class S, std::size_t R>
concept BackendFor =
    SampleType<S> && requires { typename B::template storage<S, R>; } &&
    std::constructible_from<typename B::template storage<S, R>, const Extents<R>&> &&
    std::copyable<typename B::template storage<S, R>> &&
    // Reconstruction and LightField read these from the storage itself.
    std::same_as<typename B::template storage<S, R>::sample_type, S> &&
    (B::template storage<S, R>::rank == R) &&
    requires(const typename B::template storage<S, R>& st, const Extents<R>& idx) {
      { st.extents() } -> std::convertible_to<Extents<R>>;
      { st.size() } -> std::convertible_to<std::size_t>;
      { st.size_bytes() } -> std::convertible_to<std::size_t>;
      { st.fetch(idx) } -> std::convertible_to<S>;
    };

template <class St, class S, std::size_t R>
concept WritableStorage = requires(St& st, const Extents<R>& idx, const S& s) { st.store(idx, s); };

}  // namespace lightslab
