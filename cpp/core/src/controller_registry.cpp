#include "coman/core/controller_registry.hpp"

#include "coman/core/errors.hpp"

namespace coman {

namespace {

// The paper's law (controller.hpp) in the variant `t`: registered as "A", "B", "C".
ControllerInfo paper_controller(ControllerType t, unsigned uses) {
  ControllerInfo c;
  c.name = controller_name(t);
  c.code = static_cast<std::int8_t>(t);
  c.description = controller_description(t);
  c.uses = uses;
  c.make = [t](const FlexibleJointModel& m, const ControllerParams& p) -> std::unique_ptr<JointController> {
    auto g = std::make_unique<GravityCompensationController>(m, t, p.gains, false, p.saturation);
    g->set_feedforward(p.feedforward);
    return g;
  };
  return c;
}

// Never destroyed: controllers may be looked up from static destructors of other units.
std::vector<std::unique_ptr<ControllerInfo>>& table() {
  static auto* t = [] {
    auto* v = new std::vector<std::unique_ptr<ControllerInfo>>();
    v->push_back(std::make_unique<ControllerInfo>(paper_controller(ControllerType::A, kUsesKm1 | kUsesKm2 | kUsesKj2)));
    v->push_back(std::make_unique<ControllerInfo>(
        paper_controller(ControllerType::B, kUsesKm1 | kUsesKm2 | kUsesKj1 | kUsesKj2)));
    v->push_back(std::make_unique<ControllerInfo>(paper_controller(ControllerType::C, kUsesKm1 | kUsesKm2)));
    return v;
  }();
  return *t;
}

// "controllers A and C" / "controller C": the registered controllers that do not use `bit`.
std::string not_using(unsigned bit) {
  std::vector<std::string> n;
  for (const auto& c : table())
    if (!(c->uses & bit)) n.push_back(c->name);
  std::string s = n.size() == 1 ? "controller " : "controllers ";
  for (std::size_t i = 0; i < n.size(); ++i)
    s += (i == 0 ? "" : i + 1 == n.size() ? " and " : ", ") + n[i];
  return s;
}

}  // namespace

void register_controller(ControllerInfo info) {
  if (info.name.empty()) throw ConfigError("register_controller: empty name");
  if (info.code < 0) throw ConfigError("register_controller: " + info.name + ": code must be 0..127");
  if (!info.make) throw ConfigError("register_controller: " + info.name + ": no factory");
  if (!(info.uses & kUsesKm1) || !(info.uses & kUsesKm2))
    throw ConfigError("register_controller: " + info.name + ": every controller uses K_m1 and K_m2 (the motor PD)");
  for (const auto& c : table()) {
    if (c->name == info.name) throw ConfigError("register_controller: the name '" + info.name + "' is taken");
    if (c->code == info.code)
      throw ConfigError("register_controller: " + info.name + ": code " + std::to_string(info.code) +
                        " is taken by controller " + c->name);
  }
  table().push_back(std::make_unique<ControllerInfo>(std::move(info)));
}

std::vector<const ControllerInfo*> registered_controllers() {
  std::vector<const ControllerInfo*> v;
  for (const auto& c : table()) v.push_back(c.get());
  return v;
}

const ControllerInfo* find_controller(const std::string& name) {
  for (const auto& c : table())
    if (c->name == name) return c.get();
  return nullptr;
}

const ControllerInfo* find_controller(int code) {
  for (const auto& c : table())
    if (c->code == code) return c.get();
  return nullptr;
}

std::string registered_controller_names() {
  std::string s;
  const auto& t = table();
  for (std::size_t i = 0; i < t.size(); ++i)
    s += (i == 0 ? "" : i + 1 == t.size() ? " or " : ", ") + ("'" + t[i]->name + "'");
  return s;
}

const ControllerInfo& controller_or_throw(const std::string& name, const std::string& what) {
  if (const ControllerInfo* c = find_controller(name)) return *c;
  throw ConfigError(what + ": expected " + registered_controller_names() + ", got '" + name + "'");
}

std::string check_phase_gains(const ControllerInfo& c, const PhaseGains& g) {
  if (!g.K_m1.allFinite() || !g.K_m2.allFinite() || !g.K_j1.allFinite() || !g.K_j2.allFinite())
    return "gains must be finite";
  for (int i = 0; i < kNumDrives; ++i) {
    if (!(g.K_m1[i] > 0)) return "K_m1 must be > 0 (positive definite)";
    if (!(g.K_m2[i] > 0)) return "K_m2 must be > 0 (positive definite)";
    if (!(c.uses & kUsesKj1) && g.K_j1[i] != 0.0) return "K_j1 must be 0 for " + not_using(kUsesKj1);
    if (!(c.uses & kUsesKj2) && g.K_j2[i] != 0.0) return "K_j2 must be 0 for " + not_using(kUsesKj2);
  }
  return c.check ? c.check(g) : std::string();
}

PhaseGains used_gains(const ControllerInfo& c, const PhaseGains& g) {
  PhaseGains e = g;
  if (!(c.uses & kUsesKj1)) e.K_j1.setZero();
  if (!(c.uses & kUsesKj2)) e.K_j2.setZero();
  return e;
}

std::unique_ptr<JointController> make_controller(const ControllerInfo& c, const FlexibleJointModel& model,
                                                 const ControllerParams& params) {
  const std::string why = check_phase_gains(c, params.gains);
  if (!why.empty()) throw ConfigError("controller " + c.name + ": " + why);
  return c.make(model, params);
}

}  // namespace coman
