// SPDX-License-Identifier: MIT
/// @file
/// Short names for the common fields.
///  - `RadianceField`: RGB radiance per ray (an illumination light field), half floats.
///  - `GeometryField`: per ray, the environment-map coordinates of the outgoing ray plus
///    coverage (the paper's section 4 geometry light field).
///  - `DirectionField`: per ray, the outgoing unit direction plus coverage.
///  - `Ray4Field`: per ray, the outgoing ray's (u,v,s,t) in an illumination field, plus coverage.
///  - `EnvironmentMap<EnvParam>`: RGB radiance per direction, half floats.
#pragma once

#include "../param/two_plane.hpp"
#include "../sample/covered.hpp"
#include "../sample/direction3.hpp"
#include "../sample/ray4.hpp"
#include "../sample/rgb.hpp"
#include "../sample/texcoord2.hpp"
#include "light_field.hpp"

namespace lightslab {

using RadianceField = LightField<Rgb<Half>, TwoPlane, Cpu<>>;
using GeometryField = LightField<Covered<TexCoord2<Half>>, TwoPlane, Cpu<>>;
using DirectionField = LightField<Covered<Direction3<Half>>, TwoPlane, Cpu<>>;
using Ray4Field = LightField<Covered<Ray4<Half>>, TwoPlane, Cpu<>>;

template <Parameterization EnvParam, class B = Cpu<>>
  requires(EnvParam::rank == 2)
using EnvironmentMap = LightField<Rgb<Half>, EnvParam, B>;

static_assert(BackendFor<Cpu<>, Rgb<Half>, 4> && BackendFor<Cpu<>, Covered<TexCoord2<Unorm8>>, 4> &&
              BackendFor<Cpu<>, Rgb<Half>, 2>);

}  // namespace lightslab
