// The contact plant: the planar floating-base robot (floating_base.hpp) with a
// series-elastic actuator at each of its six joints (eqs. 1-2 with the config's P, J, D,
// N, K_VT), standing on flat ground (z = 0) through compliant heel and toe contacts.
//
// Contact model, per sole point (docs/sim.md for the values and why):
//   penetration d = -z > 0:   F_n = max(0, k d (1 + c_hc d_dot))        (Hunt-Crossley)
//   stick spring to an anchor a set at touchdown:  F_t* = -k_t (x - a) - c_t x_dot
//   Coulomb cone:  F_t = clamp(F_t*, -mu F_n, mu F_n); while sliding, a is dragged so
//   that the spring stays on the cone.  No ground pull, no sticking at lift-off.
// Time stepping: semi-implicit Euler (default) with the contact and link-friction damping
// taken implicitly, (M + h B) (v+ - v) = h f(q, v), v+ used for the positions -- the
// contact damping on the light feet gives real poles near -1.4e4 1/s that an explicit
// step would have to resolve -- or classical RK4 (explicit).  The friction anchors are
// updated once per internal step, from the state at its start.
//
// FT sensors: the ground reaction on each foot (sum of its two point forces) as a wrench
// about the foot's FT frame (0.065 m below the ankle), in the foot frame: the sensor is
// taken to sit between the foot body and a massless sole.
#pragma once

#include <array>

#include "coman/sim/floating_base.hpp"
#include "coman/sim/plant.hpp"
#include "coman/sim/sea_drive.hpp"

namespace coman::sim {

struct ContactPoint {
  Vec2 pos = Vec2::Zero();     // world
  Vec2 vel = Vec2::Zero();
  Vec2 force = Vec2::Zero();   // ground on foot, world (F_t, F_n)
  double depth = 0.0;          // penetration (> 0 in contact), m
  bool loaded = false;         // F_n > 0
  bool sliding = false;        // on the friction cone
};

class ContactPlant final : public Plant {
 public:
  // Point order: left heel, left toe, right heel, right toe.
  static constexpr int kPoints = 4;

  explicit ContactPlant(std::shared_ptr<const ComanModels> models, const PlantOptions& o = {});

  // Places the foot named by s.phase (DS, LSS: left; RSS: right) flat on the ground with
  // its sole point at x = 0, sunk by the static penetration; that foot starts at rest.
  void reset(const InitialState& s) override;
  void set_phase(Phase) override {}   // the contacts decide
  void perturb_velocity(const Vec6& dqdot, const Vec3& dbase = Vec3::Zero()) override;

  // The full generalised state [x z pitch | drive order] (for checks); clears the
  // friction anchors and the fall flag, keeps the time.
  void set_state(const Vec9& q, const Vec9& v, const Vec6& theta, const Vec6& theta_dot);
  Vec9 q() const { return st_.q; }
  // Sets point i's friction anchor at world x (for checks: a linearisation about stance).
  void set_anchor(int i, double x) {
    anchor_.at(static_cast<std::size_t>(i)) = x;
    anchored_.at(static_cast<std::size_t>(i)) = true;
  }
  Vec9 v() const { return st_.v; }

  const FloatingBaseModel& floating_model() const { return fbm_; }
  const std::array<ContactPoint, kPoints>& contact_points() const { return cp_; }
  // Contact point positions in the foot frame.
  Vec2 point_in_foot(int i) const { return local_[i]; }

  // Accelerations of the current state for voltages V at the current time (what the
  // integrator uses; friction anchors are not advanced).
  void accelerations(const Vec6& V, Vec9& vdot, Vec6& thdd);
  // J: rigid-body kinetic + gravity, motor kinetic, SEA springs, contact springs.
  double energy() override;

 protected:
  void advance(const Vec6& V) override;
  void synthesise(SensorFrame& ideal, PlantTruth& truth) override;
  void save_own(OwnStateWriter& w) const override;
  void restore_own(OwnStateReader& r) override;

 private:
  // Contact forces at the kinematics in fbd_; commit: advance the friction anchors.
  // Adds J^T F to gen when non-null, b_scale times the damping Jacobian J^T (-dF/dv) J to
  // B when non-null (the implicit step passes M and h; only the triangle fb_factor reads,
  // the deeper coordinate's row, gets it); fills cp_ when record.
  void contacts(bool commit, Vec9* gen, Mat9* B, bool record, double b_scale = 1.0);
  // implicit_h > 0: accelerations of the linearly implicit step, (M + h B) a = f, with B
  // the contact and link-friction damping (semi-implicit Euler); 0: a = M^-1 f.
  void dynamics(double t, const Vec9& q, const Vec9& v, const Vec6& th, const Vec6& thd,
                const Vec6& V, bool commit, double implicit_h, Vec9& vdot, Vec6& thdd);

  // fb_kinematics(fbm_, fbd_, q, v) unless fbd_ holds the kinematics of these very bits.
  void kinematics(const Vec9& q, const Vec9& v);

  FloatingBaseModel fbm_;
  FloatingBaseData fbd_;
  Vec9 kin_q_ = Vec9::Zero(), kin_v_ = Vec9::Zero();   // the state of fbd_'s kinematics
  bool kin_valid_ = false;
  SeaDrive drive_;             // per drive (N: the physical joint's link friction)
  // Own state (saved by save_own): friction anchor x per point (LH LT RH RT) and whether it
  // is set; the held coordinates of lock_joints.
  std::array<double, kPoints> anchor_{};
  std::array<bool, kPoints> anchored_{};
  Vec9 locked_q_ = Vec9::Zero();
  std::array<Vec2, kPoints> local_{};
  std::array<ContactPoint, kPoints> cp_{};
};

}  // namespace coman::sim
