// SPDX-License-Identifier: MIT
/// @file
/// The umbrella header: the core library (concepts, samples, the two-plane parameterization,
/// the CPU backend, LightField and its aliases, cameras, execution policies). Needs GLM only;
/// it never pulls OpenGL, Embree or OpenImageIO (those live under io/, bake/ and gl/).
#pragma once

#include "backend/cpu.hpp"
#include "backend/filter.hpp"
#include "backend/reconstruct.hpp"
#include "concepts/backend.hpp"
#include "concepts/parameterization.hpp"
#include "concepts/sample.hpp"
#include "core/camera.hpp"
#include "core/config.hpp"
#include "core/error.hpp"
#include "core/half.hpp"
#include "core/parallel.hpp"
#include "core/ray.hpp"
#include "core/scalar.hpp"
#include "core/unorm.hpp"
#include "field/aliases.hpp"
#include "field/light_field.hpp"
#include "fwd.hpp"
#include "param/two_plane.hpp"
#include "sample/covered.hpp"
#include "sample/direction3.hpp"
#include "sample/ray4.hpp"
#include "sample/rgb.hpp"
#include "sample/texcoord2.hpp"
