// The paper's own simulation (sec. 5.2): the DS, LSS and RSS flexible-joint models of
// coman_core (eqs. 1-4), switched by an explicit set_phase() call.  The support foot is
// fixed to the ground with its sole at the world origin (the reduced plant cannot tip or
// slip; its CoP may leave the support polygon, which truth() reports).
//
// State map at a switch (docs/sim.md): motors are the same six drives in every model and
// never change.  DS -> SS: q_SS = S_SS^T S_m q0 (every joint of both legs takes the lumped
// angle; LSS order = drive order, RSS = reversed).  SS -> DS: q0 = the support leg's
// (ankle, knee, hip), so the support leg, the upper body and everything on the support
// side keep their positions and velocities; the swing leg snaps to the support leg's
// angles.  LSS <-> RSS directly is rejected (go through DS).
//
// FT sensors: the ground reaction on the support foot (feet) follows from the total
// momentum rate and gravity, F = m a_com - m g - F_push, and the moment about the support
// ankle from the support foot's equilibrium (support-ankle equation): tau_A = -tau_ankle -
// m_foot g (x_foot_com - x_A).  In DS both are split equally between the feet.
#pragma once

#include <array>

#include "coman/sim/plant.hpp"

namespace coman::sim {

class ReducedPlant final : public Plant {
 public:
  // Default: one internal step of 1 ms per I/O period, velocity Verlet (docs/sim.md).
  explicit ReducedPlant(std::shared_ptr<const ComanModels> models, const PlantOptions& o = {});

  bool phase_switch_remaps_state() const override { return true; }
  void reset(const InitialState& s) override;
  void set_phase(Phase p) override;
  void perturb_velocity(const Vec6& dqdot, const Vec3& dbase = Vec3::Zero()) override;

  // The current phase model and its coordinates.
  const FlexibleJointModel& model() const { return model_of(st_.phase); }
  VecN q_model() const { return st_.q.head(model().nq()); }
  VecN v_model() const { return st_.v.head(model().nq()); }

  // Accelerations of the current state for voltages V at the current time, pushes
  // included: exactly what the integrator uses (= flexible_forward_dynamics of coman_core
  // when no push is active).
  void accelerations(const Vec6& V, VecN& qdd, Vec6& thdd);

  // Total stored energy (flexible_energy of the current model), J.
  double energy() override;

 protected:
  void advance(const Vec6& V) override;
  void synthesise(SensorFrame& ideal, PlantTruth& truth) override;
  void save_own(OwnStateWriter& w) const override;
  void restore_own(OwnStateReader& r) override;
  void on_restore() override;

 private:
  const FlexibleJointModel& model_of(Phase p) const { return models_->model(p); }
  PlanarData& data() { return data_[static_cast<int>(st_.phase)]; }
  void link_acc(double t, const VecN& q, const VecN& v, const Vec6& th, const Vec6& thd,
                VecN& qdd);
  void refresh_cache();

  std::array<PlanarData, 3> data_;
  // Frames per phase model: upper body, support sole, support FT sensor, swing sole.
  std::array<int, 3> ub_frame_{}, sole_frame_{}, ft_frame_{}, swing_sole_frame_{};
  // Own state (saved by save_own): the link accelerations carried by the integrator
  // (velocity Verlet: at the predicted velocities), so a restore continues bit for bit; in
  // double support the drive-order offsets of each leg from the lumped DS coordinates,
  // frozen at the SS -> DS switch (feet apart between steps; docs/sim.md).
  VecN qdd_;
  Vec6 ds_offset_ = Vec6::Zero();
};

// Link acceleration of a planar model's CoM for (v, qdd), m a_com = sum_b m_b a_b, on the
// positions already in d (forward_kinematics of this q); fills the velocities for v.
Vec2 com_acceleration_after_kinematics(const PlanarModel& m, PlanarData& d, const VecN& v,
                                       const VecN& qdd);

}  // namespace coman::sim
