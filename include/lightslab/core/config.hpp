// SPDX-License-Identifier: MIT
/// @file
/// Version macros and LIGHTSLAB_ASSERT, the library's one precondition check.
///
/// LIGHTSLAB_ASSERT(cond, msg) is on unless NDEBUG is defined; a user may define
/// LIGHTSLAB_ASSERT before including any lightslab header to route failures elsewhere.
/// A failed assertion prints the condition, the message and the location, then aborts:
/// it marks a bug in the caller, never a bad file or bad user input (those throw
/// lightslab::Error).
#pragma once

#define LIGHTSLAB_VERSION_MAJOR 0
#define LIGHTSLAB_VERSION_MINOR 1
#define LIGHTSLAB_VERSION_PATCH 0

#ifndef LIGHTSLAB_ASSERT
#ifdef NDEBUG
#define LIGHTSLAB_ASSERT(cond, msg) ((void)0)
#else
#include <cstdio>
#include <cstdlib>
#define LIGHTSLAB_ASSERT(cond, msg)                                                   \
  ((cond) ? (void)0                                                                  \
          : (std::fprintf(stderr, "%s:%d: lightslab assertion failed: %s (%s)\n",   \
                          __FILE__, __LINE__, #cond, msg),                           \
             std::abort()))
#endif
#endif
