// The configuration's closed choices as enums, parsed once where the text arrives (the YAML
// loader, a command-line flag, a binding's keyword): Choice<E> holds the enum and, when the
// text named none of E's values, that text, which validate() reports naming the key
// ("FILE: walk.switch_on: expected one of auto, schedule, forces, got 'x'").
#pragma once

#include <cstring>
#include <string>

#include "coman/core/feedforward.hpp"
#include "coman/core/flexible_joint.hpp"
#include "mode.hpp"

namespace coman::daemon {

// hal (--hal): the simulator in-process, the robot (through its LCM bridge), or either's
// frames with the motors held at 0 V.
enum class HalKind { Sim, Robot, Idle };
// realtime.pacing (robot HAL): a tick on each sensor frame, or on the daemon's own clock.
enum class RobotPacing { Frames, Clock };
// walk.switch_on: when a walk's phase switches happen (auto: forces where there are contacts).
enum class SwitchOn { Auto, Schedule, Forces };
// cop_feedback.enabled (auto: on with free feet).
enum class CopFeedback { Auto, On, Off };
// walk.switch_instant: at which tick of the switching window a phase switch happens (first:
// the first tick the schedule / FT sensors and eq. (27) allow; least_jump: the first such tick
// whose raw controller jump is within walk.switch_jump_target, docs/controllers.md).
enum class SwitchInstant { First, LeastJump };
// walk.ds_law: the double-support law's treatment of the two legs (docs/controllers.md,
// "Switching jumps").  paper: the lumped DS model's law (eqs. 11-12), both drives of a joint
// driven toward the mean of the legs; per_leg: each leg toward its own reference through its
// own drives (ds_legs.hpp); auto: per_leg with the CoP layer (cop_feedback.ds_legs), paper
// without it.
enum class DsLaw { Auto, Paper, PerLeg };
// walk.ds_feedforward: the double support's feed-forward (its load split).  paper: the DS
// model's, the weight split equally between the legs throughout; whole_body: the whole-body
// closed chain with the load moving from the old support foot to the new one over the double
// support (ds_whole_body.hpp), so that it meets the SS model's at both switches.
enum class DsFeedforward { Paper, WholeBody };

template <class E>
struct ChoiceNames;   // static constexpr struct {E value; const char* name;} list[]

template <>
struct ChoiceNames<HalKind> {
  static constexpr struct { HalKind value; const char* name; } list[] = {
      {HalKind::Sim, "sim"}, {HalKind::Robot, "robot"}, {HalKind::Idle, "idle"}};
};
template <>
struct ChoiceNames<RobotPacing> {
  static constexpr struct { RobotPacing value; const char* name; } list[] = {
      {RobotPacing::Frames, "frames"}, {RobotPacing::Clock, "clock"}};
};
template <>
struct ChoiceNames<SwitchOn> {
  static constexpr struct { SwitchOn value; const char* name; } list[] = {
      {SwitchOn::Auto, "auto"}, {SwitchOn::Schedule, "schedule"}, {SwitchOn::Forces, "forces"}};
};
template <>
struct ChoiceNames<CopFeedback> {
  static constexpr struct { CopFeedback value; const char* name; } list[] = {
      {CopFeedback::Auto, "auto"}, {CopFeedback::On, "on"}, {CopFeedback::Off, "off"}};
};
template <>
struct ChoiceNames<SwitchInstant> {
  static constexpr struct { SwitchInstant value; const char* name; } list[] = {
      {SwitchInstant::First, "first"}, {SwitchInstant::LeastJump, "least_jump"}};
};
template <>
struct ChoiceNames<DsLaw> {
  static constexpr struct { DsLaw value; const char* name; } list[] = {
      {DsLaw::Auto, "auto"}, {DsLaw::Paper, "paper"}, {DsLaw::PerLeg, "per_leg"}};
};
template <>
struct ChoiceNames<DsFeedforward> {
  static constexpr struct { DsFeedforward value; const char* name; } list[] = {
      {DsFeedforward::Paper, "paper"}, {DsFeedforward::WholeBody, "whole_body"}};
};
// initial_mode: the modes a run may start in.
template <>
struct ChoiceNames<Mode> {
  static constexpr struct { Mode value; const char* name; } list[] = {
      {Mode::Idle, "idle"}, {Mode::Hold, "hold"}, {Mode::Balance, "balance"}, {Mode::Walk, "walk"}};
};
template <>
struct ChoiceNames<Phase> {
  static constexpr struct { Phase value; const char* name; } list[] = {
      {Phase::DS, "DS"}, {Phase::LSS, "LSS"}, {Phase::RSS, "RSS"}};
};

template <class E>
class Choice {
 public:
  constexpr Choice(E v) : v_(v) {}   // NOLINT: a Choice is its value
  Choice& operator=(E v) {
    v_ = v;
    invalid_.clear();
    return *this;
  }
  Choice& operator=(const std::string& text) {
    for (const auto& n : ChoiceNames<E>::list)
      if (text == n.name) return *this = n.value;
    invalid_ = text.empty() ? std::string("(empty)") : text;
    return *this;
  }
  Choice& operator=(const char* text) { return *this = std::string(text); }
  E get() const { return v_; }
  operator E() const { return v_; }   // NOLINT: compared and switched on as the enum
  const char* name() const {
    for (const auto& n : ChoiceNames<E>::list)
      if (n.value == v_) return n.name;
    return "?";
  }
  // The text that named no value ("" when the choice is valid).
  const std::string& invalid() const { return invalid_; }
  // "auto, schedule, forces"
  static std::string options() {
    std::string s;
    for (const auto& n : ChoiceNames<E>::list) s += (s.empty() ? "" : ", ") + std::string(n.name);
    return s;
  }

 private:
  E v_;
  std::string invalid_;
};

// feedforward (--feedforward): a set of terms (coman/core/feedforward.hpp), written as
// exact, gravity, none or the terms joined by '+'; parsed once where the text arrives, the
// text kept for --print-config and a refusal's message.
class FeedforwardChoice {
 public:
  FeedforwardChoice(const char* text) { *this = text; }   // NOLINT: a choice is its text
  FeedforwardChoice& operator=(const std::string& text) {
    text_ = text;
    why_.clear();
    if (!parse_feedforward(text, terms_, why_) && why_.empty()) why_ = "cannot read '" + text + "'";
    return *this;
  }
  FeedforwardChoice& operator=(const char* text) { return *this = std::string(text); }
  unsigned terms() const { return terms_; }
  const std::string& name() const { return text_; }
  // Why the text names no set of terms ("" when it does).
  const std::string& invalid() const { return why_; }

 private:
  std::string text_;
  unsigned terms_ = kFfExact;
  std::string why_;
};

}  // namespace coman::daemon
