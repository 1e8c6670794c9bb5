// Running a plant: the voltage-policy interface a controller plugs into, open-loop voltage
// sources, a test/baseline policy, and the run loop with its log.
#pragma once

#include <functional>
#include <memory>

#include "coman/sim/plant.hpp"

namespace coman::sim {

// What a controller implements to drive a plant: voltages for the next I/O period from the
// latest sensor frame.  compute() is called once per tick and must not allocate.
class VoltagePolicy {
 public:
  virtual ~VoltagePolicy() = default;
  // Called once, before the first tick, with the initial sensor frame.
  virtual void start(const SensorFrame& first, double t) {
    (void)first;
    (void)t;
  }
  virtual void compute(const SensorFrame& s, double t, Vec6& volts) = 0;
};

// Open loop: row k of the table during tick k (the last row is held); one row = constant.
class VoltageTable final : public VoltagePolicy {
 public:
  using Table = Eigen::Matrix<double, Eigen::Dynamic, kNumDrives, Eigen::RowMajor>;
  explicit VoltageTable(Table rows);
  void start(const SensorFrame&, double) override { k_ = 0; }
  void compute(const SensorFrame& s, double t, Vec6& volts) override;

 private:
  Table rows_;
  Eigen::Index k_ = 0;
};

// Open loop: volts = f(t).
class VoltageFunction final : public VoltagePolicy {
 public:
  explicit VoltageFunction(std::function<Vec6(double)> f) : f_(std::move(f)) {}
  void compute(const SensorFrame&, double t, Vec6& volts) override { volts = f_(t); }

 private:
  std::function<Vec6(double)> f_;
};

// TEST / BASELINE POLICY for exercising the plants -- not one of the paper's controllers
// (A: PDD, B: PPDD, C: PD, which live in coman_core).  Motor-position PD about the motor
// position that holds the set-point statically, plus that position's static voltage:
//   theta_ref = q_d - P^-1 u(q_d),   u = (S^T)^+ tau_g(q_d) of the chosen phase model
//   V = P (theta_ref - q_d) / K_VT + kp (theta_ref - theta) - kd theta_dot
// At rest V, theta = theta_ref and q = q_d exactly.  A set-point schedule (up to 8 steps)
// may be given up front.
class BaselineMotorPd final : public VoltagePolicy {
 public:
  static constexpr int kMaxSetpoints = 8;
  BaselineMotorPd(std::shared_ptr<const ComanModels> models, Phase gravity_model = Phase::DS,
                  const Vec6& kp = Vec6::Constant(33.0), const Vec6& kd = Vec6::Constant(0.5));
  // The set-point from time t on (t = -inf: replaces the one from the start, which is
  // q = 0 until set).  Times must increase.  Call before the run (it allocates).
  void add_setpoint(double t, const Vec6& q_d);
  void clear_setpoints();
  void compute(const SensorFrame& s, double t, Vec6& volts) override;

  const Vec6& kp() const { return kp_; }
  const Vec6& kd() const { return kd_; }

 private:
  std::shared_ptr<const ComanModels> models_;
  Phase phase_;
  Vec6 kp_, kd_;
  struct Sp {
    double t = 0.0;
    Vec6 theta_ref = Vec6::Zero(), v_ff = Vec6::Zero();
  };
  std::array<Sp, kMaxSetpoints> sp_{};
  int n_ = 0;
};

// One row per tick; row 0 is the state before the first step.  volts row k is what was
// applied from row k to row k + 1 (the last row: NaN).
struct SimulationLog {
  using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Index rows = 0;
  Eigen::VectorXd t;
  Mat q, qdot, theta, theta_dot, tau, ft_left, ft_right, volts;    // rows x 6
  Mat com, com_vel;                                                 // rows x 2
  Mat upper_body;                                                   // rows x 3: x, z, pitch
  Eigen::VectorXd cop_x, energy;                                    // energy: NaN unless asked
  Eigen::VectorXi contact_left, contact_right, phase, fallen;
  int fall_reason = 0;                                              // FallReason at the end

  void resize(Eigen::Index n);
  void record(Eigen::Index row, const Plant& plant, double energy);
};

struct SimulateOptions {
  bool stop_on_fall = true;     // end the run (and the log) at the tick the fall is seen
  bool record_energy = false;   // calls Plant::energy() every tick
};

// Runs duration / io_period ticks: sensors -> policy -> step.  The log is allocated before
// the loop; nothing in the loop allocates (unless the policy does).
SimulationLog simulate(Plant& plant, VoltagePolicy& policy, double duration,
                       const SimulateOptions& o = {});

}  // namespace coman::sim
