// SPDX-License-Identifier: MIT
/// @file
/// Forward declarations of the library's class templates, with their default template
/// arguments, in one place.
#pragma once

#include <cstddef>

#include "concepts/backend.hpp"
#include "concepts/parameterization.hpp"
#include "concepts/sample.hpp"

namespace lightslab {

struct ImageMajor;
template <class Layout = ImageMajor>
struct Cpu;

template <SampleType S, Parameterization P, class B = Cpu<>>
  requires BackendFor<B, S, P::rank>
class LightField;

template <StorageScalar T> struct Rgb;
template <StorageScalar T> struct TexCoord2;
template <StorageScalar T> struct Ray4;
template <StorageScalar T> struct Direction3;

class TwoPlane;
class PinholeCamera;

}  // namespace lightslab
