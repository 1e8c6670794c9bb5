// The configuration's open choices: a name looked up once, where the text arrives (the YAML
// loader, a command-line flag, a binding's keyword), in a registry that is open by name.
//
// Why a validated registry key and not an enum: the plants (coman/sim/plant_names.hpp) and
// the controllers (coman/core/controller_registry.hpp) are registries a new entry joins in
// one place; an enum here would be a second list to keep in step with each (and a
// test-only controller registered at run time has no enum value at all).  So the "type" of
// sim.plant and controller is the registry's entry: RegistryKey resolves the text to it at
// assignment, later code reads the entry (info()) and never compares strings, and a name
// the registry does not know is kept as text, which validate() reports naming the key and
// listing the registered names.
#pragma once

#include <string>

#include "coman/core/controller_registry.hpp"
#include "coman/sim/plant_names.hpp"   // header-only: the daemon library links no simulator

namespace coman::daemon {

// Registry: using Info = ...; static const Info* find(const std::string&).
template <class Registry>
class RegistryKey {
 public:
  using Info = typename Registry::Info;
  RegistryKey(const char* name) { *this = name; }   // NOLINT: a key is its name
  RegistryKey& operator=(const std::string& text) {
    text_ = text;
    info_ = Registry::find(text);
    return *this;
  }
  RegistryKey& operator=(const char* text) { return *this = std::string(text); }
  // The registry's entry; nullptr when the name was not registered (validate() refuses it).
  const Info* info() const { return info_; }
  // The name as given.
  const std::string& name() const { return text_; }
  bool operator==(const char* name) const { return info_ && text_ == name; }
  bool operator!=(const char* name) const { return !(*this == name); }

 private:
  std::string text_;
  const Info* info_ = nullptr;
};

struct PlantRegistry {
  using Info = sim::PlantInfo;
  static const Info* find(const std::string& name) { return sim::find_plant(name); }
};
struct ControllerRegistry {
  using Info = ControllerInfo;
  static const Info* find(const std::string& name) { return find_controller(name); }
};

// sim.plant (--plant): a plant of plant_names.hpp.
using PlantKey = RegistryKey<PlantRegistry>;
// controller (--controller): a registered controller (register_controller).
using ControllerKey = RegistryKey<ControllerRegistry>;

}  // namespace coman::daemon
