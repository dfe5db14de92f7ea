// SPDX-License-Identifier: MIT
/// @file
/// lightslab::EmbreeDevice: an owning handle to an Embree 3 device whose errors become
/// lightslab::Error exceptions naming the call that failed and Embree's own message.
///
/// Embree reports errors through a callback and `rtcGetDeviceError`; `check(what)` turns the
/// pending error (if any) into an exception. Call it after every Embree call that can fail.
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include <embree3/rtcore.h>

#include "../core/error.hpp"

namespace lightslab {

/// Embree's error code as text.
inline const char* embree_error_name(RTCError e) noexcept {
  switch (e) {
    case RTC_ERROR_NONE: return "no error";
    case RTC_ERROR_UNKNOWN: return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
  }
  return "unrecognized error";
}

class EmbreeDevice {
 public:
  /// @param config Embree's device configuration string (e.g. "threads=2"); empty for defaults.
  /// @throws Error when Embree cannot create the device.
  explicit EmbreeDevice(const std::string& config = {}) : state_(std::make_shared<State>()) {
    state_->device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
    if (!state_->device) {
      const RTCError e = rtcGetDeviceError(nullptr);
      throw Error("Embree: rtcNewDevice(\"" + config + "\") failed: " + embree_error_name(e));
    }
    rtcSetDeviceErrorFunction(state_->device, &EmbreeDevice::on_error, state_.get());
  }

  RTCDevice get() const noexcept { return state_->device; }

  /// Throws Error("Embree: <what>: <message>") when Embree has recorded an error since the last
  /// check (and clears it).
  void check(const char* what) const {
    const RTCError e = rtcGetDeviceError(state_->device);
    std::string message;
    {
      std::lock_guard lk(state_->m);
      message.swap(state_->last_message);
    }
    if (e != RTC_ERROR_NONE)
      throw Error(std::string("Embree: ") + what + " failed: " + embree_error_name(e) +
                  (message.empty() ? std::string() : " (" + message + ")"));
  }

 private:
  struct State {
    RTCDevice device = nullptr;
    std::mutex m;
    std::string last_message;
    State() = default;
    State(const State&) = delete;
    State& operator=(const State&) = delete;
    ~State() {
      if (device) rtcReleaseDevice(device);
    }
  };

  static void on_error(void* user, RTCError, const char* str) {
    auto* s = static_cast<State*>(user);
    std::lock_guard lk(s->m);
    s->last_message = str ? str : "";
  }

  std::shared_ptr<State> state_;
};

}  // namespace lightslab
