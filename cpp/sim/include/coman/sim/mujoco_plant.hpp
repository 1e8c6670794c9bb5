// The MuJoCo plant: MuJoCo (its C library) integrates the rigid bodies and the ground
// contacts of an MJCF model -- by default models/coman_sagittal_mujoco.xml, generated from
// the URDF by python -m coman.mujoco_model -- and the series-elastic drives are the contact
// plant's (sea_drive.hpp): the link torque P (theta - q) - N q_dot goes into qfrc_applied,
// the motors are integrated semi-implicitly beside MuJoCo's step at the same internal step.
//
// Per internal step h: MuJoCo's forward dynamics of the current state is already in the
// data (the applied forces depend on the state only: the voltages act on the motors), so
// the integrator (mj_Euler, or mj_implicit when the model asks for it) advances the links,
// the motors follow (theta_dot += h theta_ddot, theta += h theta_dot, from the state at the
// start of the step), and the forces of the new state are applied and mj_forward run --
// which leaves the contact forces of the current state in the data for the FT sensors.
//
// FT sensors: the ground wrench on each foot summed over its active contacts (MuJoCo's
// contact forces, mj_contactForce), about the foot's FT site, in the foot frame -- the
// contact plant's convention.  Pushes: xfrc_applied on the upper body at the push point.
// save()/restore(): MuJoCo's full physics state and warm start (mj_getState) with the motors.
// step() allocates nothing (MjData is made once, at construction).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "coman/sim/plant.hpp"
#include "coman/sim/sea_drive.hpp"

struct mjModel_;
struct mjData_;

namespace coman::sim {

// Builds the MuJoCo plant; throws OptionsError when this build has no MuJoCo or the model
// cannot be used (file, joint map).  The registry's "mujoco" entry.
std::unique_ptr<Plant> make_mujoco_plant(std::shared_ptr<const ComanModels> models, const PlantOptions& o);

// The MJCF the plant loads for these options: PlantOptions.mujoco.model, or the generated
// model beside the config's URDF (<stem>_mujoco.xml).
std::string mujoco_model_path(const ComanModels& models, const MujocoOptions& o);

// MuJoCo's version string, or "" when this build has no MuJoCo.
std::string mujoco_version();

#ifdef COMAN_WITH_MUJOCO
// The pipeline stages (mjDSBL_* flags) that model m has nothing for, which the plant switches
// off: sensors always (the plant reads none), equality, limit and frictionloss constraints,
// and springs with dampers (all passive forces) when the model has none of each.  Changes no
// result (mujoco_stages.cpp, docs/sim.md "Step").
int mujoco_unused_stages(const mjModel_* m);

class MujocoPlant final : public Plant {
 public:
  explicit MujocoPlant(std::shared_ptr<const ComanModels> models, const PlantOptions& o = {});
  ~MujocoPlant() override;

  // Places the foot named by s.phase (DS, LSS: left; RSS: right) flat with its sole site at
  // x = 0, z = 0 (touching, not sunk); that foot starts at rest.
  void reset(const InitialState& s) override;
  void set_phase(Phase) override {}   // the contacts decide
  void perturb_velocity(const Vec6& dqdot, const Vec3& dbase = Vec3::Zero()) override;
  // J: MuJoCo's kinetic + gravity energy of the links, motor kinetic, SEA springs (the soft
  // contacts' stored energy is not included).
  double energy() override;

  // [x z pitch | drive order] of the upper body, as the contact plant's q, v.
  VecState q() const { return st_.q; }
  VecState v() const { return st_.v; }
  const std::string& model_path() const { return path_; }
  int active_contacts() const;   // contacts with a force in the current state

 protected:
  void advance(const Vec6& V) override;
  void synthesise(SensorFrame& ideal, PlantTruth& truth) override;
  void save_own(OwnStateWriter& w) const override;
  void restore_own(OwnStateReader& r) override;
  void on_restore() override;

 private:
  // Applied forces of the current state at time t (drive torques, pushes), then mj_forward.
  void apply_and_forward(double t);
  void read_state();   // st_.q, st_.v from qpos / qvel
  void set_root(double x, double z, double pitch, double vx, double vz, double wpitch);
  double body_pitch(int body) const;
  Vec2 com_velocity() const;   // the robot's (the upper body's subtree's) CoM velocity
  // The imperfections' link mass, CoM and inertia errors (models_ against `nominal`) onto
  // the MJCF's bodies of the same names; OptionsError naming a link the model lacks.
  void apply_link_model_errors(const ComanModels& nominal, const std::string& path, mjModel_* m,
                               mjData_* d) const;

  std::string path_;
  mjModel_* m_ = nullptr;
  mjData_* d_ = nullptr;
  SeaDrive drive_;
  std::array<int, kNumDrives> qadr_{}, vadr_{};   // each drive's joint in qpos / qvel
  // The upper body's root: planar (slide x, slide z, hinge y; -1 if absent) or a free joint.
  int free_q_ = -1, free_v_ = -1;
  std::array<int, 3> root_q_{{-1, -1, -1}}, root_v_{{-1, -1, -1}};
  int ub_body_ = -1;
  std::vector<int> robot_bodies_;                 // the upper body and the bodies below it
  std::array<int, 2> foot_body_{}, sole_site_{}, ft_site_{};
  std::array<double, 2> sole_x_local_{};          // sole site x in the foot body (heel / toe split)
  int state_spec_ = 0, state_size_ = 0;
  mutable std::vector<double> state_buf_;         // mj_getState's output (sized at construction)
};
#endif

}  // namespace coman::sim
