// SPDX-License-Identifier: MIT
/// @file
/// lightslab::Error, thrown at library boundaries (files, user input, allocation sizes,
/// devices). Its message says what was wrong and where.
#pragma once

#include <stdexcept>
#include <string>

namespace lightslab {

/// The one exception type the library throws for environment and input failures.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace lightslab
