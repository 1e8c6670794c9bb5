// What every fault makes the loop do, and what each mode may output: one table, one place
// (the shape of Cheetah-Software's ControlFSM: safety pre-check -> one mode -> safety
// post-check; docs/daemon.md "Faults and modes").  Pure functions, no state: the control
// loop asks them every tick and the table test (tests/cpp/test_safety_policy.cpp) walks
// every (mode, fault) pair.
#pragma once

#include <cstdint>

#include "messages.hpp"

namespace coman::daemon {

// The reaction a fault bit demands.
enum class Reaction : std::int8_t {
  Warn = 0,    // reported (status, log); the mode is kept
  Safe = 1,    // safe mode, latched until CMD_RESET
  Estop = 2,   // e-stop, latched until CMD_RESET
};

constexpr Reaction reaction_to(Fault f) {
  switch (f) {
    case kFaultEstop: return Reaction::Estop;
    case kFaultSensorNonFinite:
    case kFaultSensorStale:
    case kFaultHalWrite:
    case kFaultController:
    case kFaultFall:
    case kFaultJointBeyondLimit:
    case kFaultSensorJump:
    case kFaultFtRange:
    case kFaultPlant:
    case kFaultDriver: return Reaction::Safe;
    // The soft stop is itself the reaction to a joint near its limit; the watchdog moves
    // the mode itself (hold, then damp) and the switching condition is a warning.
    case kFaultJointLimit:
    case kFaultWatchdog:
    case kFaultSwitchCondition: return Reaction::Warn;
  }
  return Reaction::Safe;   // an unnamed bit: the conservative answer
}

inline constexpr Fault kAllFaults[] = {
    kFaultSensorNonFinite, kFaultSensorStale, kFaultJointLimit, kFaultWatchdog, kFaultEstop,
    kFaultHalWrite,        kFaultController,  kFaultFall,       kFaultSwitchCondition,
    kFaultJointBeyondLimit, kFaultSensorJump, kFaultFtRange,    kFaultPlant,
    kFaultDriver};

// Bits whose reaction is at least `r` (a bit with no name counts as Safe).
constexpr std::int32_t faults_demanding(Reaction r) {
  std::int32_t named = 0, m = 0;
  for (Fault f : kAllFaults) {
    named |= f;
    if (static_cast<int>(reaction_to(f)) >= static_cast<int>(r)) m |= f;
  }
  if (static_cast<int>(r) <= static_cast<int>(Reaction::Safe)) m |= ~named;
  return m;
}

// The pre-check's decision: the mode the loop must be in with these (latched) faults.
// E-stop beats safe; safe replaces every other mode, idle and damp included (0 V there
// too, but only CMD_RESET may leave it, so a later mode command cannot start control on a
// faulty robot).
constexpr Mode mode_under_faults(Mode m, std::int32_t faults) {
  if (m == Mode::Estop || (faults & faults_demanding(Reaction::Estop))) return Mode::Estop;
  if (m == Mode::Safe || (faults & faults_demanding(Reaction::Safe))) return Mode::Safe;
  return m;
}

// What the post-check lets through, by mode.
enum class OutputRule : std::int8_t {
  Controlled = 0,   // hold, balance, walk: controller + soft stop + saturation + slew limit
  RampToZero = 1,   // idle, and shutdown from any mode but e-stop: toward 0 V at the slew
                    // limit, |V| never grows, 0 V after voltage / slew ticks at most
  SafeOutput = 2,   // safe, damp: exactly the configured motor damping (0 V by default),
                    // saturated; e-stop: 0 V.  Nothing is added (no soft stop, no slew).
};

constexpr OutputRule output_rule(Mode m, bool shutting_down) {
  if (m == Mode::Estop) return OutputRule::SafeOutput;
  if (shutting_down || m == Mode::Idle) return OutputRule::RampToZero;
  if (m == Mode::Safe || m == Mode::Damp) return OutputRule::SafeOutput;
  return OutputRule::Controlled;
}

}  // namespace coman::daemon
