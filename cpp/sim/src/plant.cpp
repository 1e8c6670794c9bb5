// Shared plant machinery: options validation, the I/O step, pushes, save/restore, the
// sensor model (counter-based Gaussian noise, quantisation, one-tick delay), fall checks.
#include "coman/sim/plant.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>

#include <cstring>

#include "coman/core/planar_dynamics.hpp"

namespace coman::sim {

void OwnStateWriter::overflow() {
  throw OptionsError("save: the plant's own state exceeds PlantOwnState::kCapacity = " +
                     std::to_string(PlantOwnState::kCapacity) + " values");
}
void OwnStateReader::underflow() {
  throw OptionsError("restore: the saved state holds fewer values than this plant needs (another model?)");
}

const char* integrator_name(Integrator i) {
  switch (i) {
    case Integrator::Default: return "default";
    case Integrator::SemiImplicitEuler: return "semi-implicit-euler";
    case Integrator::RK4: return "rk4";
    case Integrator::Verlet: return "velocity-verlet";
  }
  return "?";
}

const char* fall_reason_name(FallReason r) {
  switch (r) {
    case FallReason::None: return "none";
    case FallReason::PitchBelow: return "upper-body pitch below bound";
    case FallReason::PitchAbove: return "upper-body pitch above bound";
    case FallReason::HeightBelow: return "upper-body height below bound";
    case FallReason::HeightAbove: return "upper-body height above bound";
    case FallReason::NonFinite: return "non-finite state";
  }
  return "?";
}

namespace {

[[noreturn]] void bad(const std::string& field, double value, const std::string& what) {
  std::ostringstream os;
  os.precision(12);
  os << "PlantOptions." << field << " = " << value << ": " << what;
  throw OptionsError(os.str());
}

void need_finite(const std::string& f, double v) {
  if (!std::isfinite(v)) bad(f, v, "must be finite");
}
void need_positive(const std::string& f, double v) {
  need_finite(f, v);
  if (!(v > 0.0)) bad(f, v, "must be > 0");
}
void need_nonnegative(const std::string& f, double v) {
  need_finite(f, v);
  if (v < 0.0) bad(f, v, "must be >= 0");
}

// Number of internal steps per I/O period; throws unless it is a whole number.
int substeps_of(double io, double h) {
  const double r = io / h;
  const double n = std::round(r);
  if (n < 1.0 || std::abs(r - n) > 1e-9 * n)
    bad("internal_step", h,
        "must divide io_period = " + std::to_string(io) + " s into a whole number of steps");
  return static_cast<int>(n);
}

// splitmix64 finaliser: a counter-based generator, so a noise sample depends only on
// (seed, seq, channel) -- not on how often sensors() was read -- and needs no saved state.
inline std::uint64_t mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

inline double unit(std::uint64_t x) { return static_cast<double>(x >> 11) * 0x1.0p-53; }

// Standard normal sample (Box-Muller) for channel ch of frame seq.
double gauss(std::uint64_t seed, std::int64_t seq, int ch) {
  const std::uint64_t key =
      mix64(seed ^ mix64(static_cast<std::uint64_t>(seq) * 128u + static_cast<std::uint64_t>(ch)));
  const double u1 = 1.0 - unit(mix64(key));          // (0, 1]
  const double u2 = unit(mix64(key ^ 0xd1b54a32d192ed03ull));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

inline double quantise(double x, double step) {
  return step > 0.0 ? step * std::nearbyint(x / step) : x;
}

void apply_sensor_model(const SensorOptions& o, SensorFrame& f) {
  if (o.noise) {
    const SensorNoise& n = o.noise_std;
    int ch = 0;
    for (int i = 0; i < kNumDrives; ++i) {
      f.q[i] += n.q * gauss(o.seed, f.seq, ch++);
      f.qdot[i] += n.qdot * gauss(o.seed, f.seq, ch++);
      f.theta[i] += n.theta * gauss(o.seed, f.seq, ch++);
      f.theta_dot[i] += n.theta_dot * gauss(o.seed, f.seq, ch++);
      f.tau[i] += n.tau * gauss(o.seed, f.seq, ch++);
    }
    for (Wrench* w : {&f.ft_left, &f.ft_right}) {
      (*w)[0] += n.force * gauss(o.seed, f.seq, ch++);
      (*w)[2] += n.force * gauss(o.seed, f.seq, ch++);
      (*w)[4] += n.torque * gauss(o.seed, f.seq, ch++);
    }
  }
  if (o.quantise) {
    const SensorQuantisation& s = o.quantisation;
    for (int i = 0; i < kNumDrives; ++i) {
      f.q[i] = quantise(f.q[i], s.q);
      f.qdot[i] = quantise(f.qdot[i], s.qdot);
      f.theta[i] = quantise(f.theta[i], s.theta);
      f.theta_dot[i] = quantise(f.theta_dot[i], s.theta_dot);
      f.tau[i] = quantise(f.tau[i], s.tau);
    }
    for (Wrench* w : {&f.ft_left, &f.ft_right}) {
      for (int k = 0; k < 3; ++k) (*w)[k] = quantise((*w)[k], s.force);
      for (int k = 3; k < 6; ++k) (*w)[k] = quantise((*w)[k], s.torque);
    }
  }
}

// The plant's own models: the controller's with the imperfections' model errors drawn in.
std::shared_ptr<const ComanModels> plant_models(std::shared_ptr<const ComanModels> models, const PlantOptions& o) {
  validate(o.imperfections);
  return perturbed_models(std::move(models), o.imperfections);
}

}  // namespace

void validate(const PlantOptions& o) {
  need_positive("io_period", o.io_period);
  need_nonnegative("internal_step", o.internal_step);
  if (o.internal_step > 0.0) {
    if (o.internal_step > o.io_period * (1.0 + 1e-12))
      bad("internal_step", o.internal_step,
          "must not exceed io_period = " + std::to_string(o.io_period) + " s");
    substeps_of(o.io_period, o.internal_step);
  }
  if (o.integrator != Integrator::Default && o.integrator != Integrator::SemiImplicitEuler &&
      o.integrator != Integrator::RK4 && o.integrator != Integrator::Verlet)
    bad("integrator", static_cast<int>(o.integrator), "unknown integrator");
  const SensorNoise& n = o.sensors.noise_std;
  need_nonnegative("sensors.noise_std.q", n.q);
  need_nonnegative("sensors.noise_std.qdot", n.qdot);
  need_nonnegative("sensors.noise_std.theta", n.theta);
  need_nonnegative("sensors.noise_std.theta_dot", n.theta_dot);
  need_nonnegative("sensors.noise_std.tau", n.tau);
  need_nonnegative("sensors.noise_std.force", n.force);
  need_nonnegative("sensors.noise_std.torque", n.torque);
  const SensorQuantisation& q = o.sensors.quantisation;
  need_nonnegative("sensors.quantisation.q", q.q);
  need_nonnegative("sensors.quantisation.qdot", q.qdot);
  need_nonnegative("sensors.quantisation.theta", q.theta);
  need_nonnegative("sensors.quantisation.theta_dot", q.theta_dot);
  need_nonnegative("sensors.quantisation.tau", q.tau);
  need_nonnegative("sensors.quantisation.force", q.force);
  need_nonnegative("sensors.quantisation.torque", q.torque);
  const FallBounds& f = o.fall;
  need_finite("fall.pitch_min", f.pitch_min);
  need_finite("fall.pitch_max", f.pitch_max);
  need_finite("fall.height_min", f.height_min);
  need_finite("fall.height_max", f.height_max);
  if (!(f.pitch_min < f.pitch_max))
    bad("fall.pitch_min", f.pitch_min, "must be below fall.pitch_max = " + std::to_string(f.pitch_max));
  if (!(f.height_min < f.height_max))
    bad("fall.height_min", f.height_min,
        "must be below fall.height_max = " + std::to_string(f.height_max));
  const ContactOptions& c = o.contact;
  need_finite("contact.heel_x", c.heel_x);
  need_finite("contact.toe_x", c.toe_x);
  if (!(c.heel_x < c.toe_x))
    bad("contact.heel_x", c.heel_x, "must be behind contact.toe_x = " + std::to_string(c.toe_x));
  need_positive("contact.stiffness", c.stiffness);
  need_nonnegative("contact.damping", c.damping);
  need_nonnegative("contact.friction", c.friction);
  need_positive("contact.tangential_stiffness", c.tangential_stiffness);
  need_nonnegative("contact.tangential_damping", c.tangential_damping);
  validate(o.imperfections);
}

StiffRates stiff_rates(const ComanModels& models) {
  StiffRates r;
  for (const FlexibleJointModel* fm : {&models.ds, &models.lss}) {   // RSS mirrors LSS
    const int n = fm->nq();
    PlanarData data(fm->rigid);
    const VecN q = VecN::Zero(n);
    const Eigen::MatrixXd M = mass_matrix(fm->rigid, data, q);
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n, n), N = Eigen::MatrixXd::Zero(n, n);
    for (int i = 0; i < kNumDrives; ++i) {
      const int j = fm->drive_joint[i];
      K(j, j) += fm->P[i];
    }
    for (int j = 0; j < n; ++j) N(j, j) = fm->N[j];
    // Eigenvalues of M^-1 X: the generalised symmetric problem X v = lambda M v.
    const Eigen::VectorXd ec = Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd>(N, M, Eigen::EigenvaluesOnly).eigenvalues();
    const Eigen::VectorXd ew = Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd>(K, M, Eigen::EigenvaluesOnly).eigenvalues();
    r.damping = std::max(r.damping, ec.maxCoeff());
    r.omega = std::max(r.omega, std::sqrt(std::max(0.0, ew.maxCoeff())));
    // Motor side: J theta'' = -D theta' - P theta + ...
    for (int i = 0; i < kNumDrives; ++i) {
      r.damping = std::max(r.damping, fm->D[i] / fm->J[i]);
      r.omega = std::max(r.omega, std::sqrt(fm->P[i] / fm->J[i]));
    }
  }
  return r;
}

bool stable_step(const StiffRates& r, double h) {
  return r.damping * h <= kMaxDampingStep && r.omega * h <= kMaxOmegaStep;
}

Plant::Plant(std::shared_ptr<const ComanModels> models, const PlantOptions& o, const char* name,
             double default_step, Integrator default_integrator)
    : models_(plant_models(std::move(models), o)), opt_(o), name_(name) {
  if (!models_) throw OptionsError("plant: models must not be null");
  validate(opt_);
  // Default: the largest step not above the plant's default that divides the period, and
  // small enough for the link friction and the springs of these models (docs/sim.md).
  const StiffRates rates = stiff_rates(*models_);
  substeps_ = opt_.internal_step > 0.0
                  ? substeps_of(opt_.io_period, opt_.internal_step)
                  : std::max(1, static_cast<int>(std::ceil(opt_.io_period / default_step - 1e-9)));
  if (opt_.internal_step > 0.0 && !stable_step(rates, opt_.io_period / substeps_)) {
    std::ostringstream m;
    m << "internal_step: " << opt_.internal_step << " s is outside the explicit integrators' stable range for "
      << "these models (fastest link-friction rate " << rates.damping << " /s and spring frequency " << rates.omega
      << " rad/s need h <= " << std::min(kMaxDampingStep / rates.damping, kMaxOmegaStep / rates.omega)
      << " s); use a smaller step or 0 (automatic)";
    throw OptionsError(m.str());
  }
  while (!opt_.internal_step && !stable_step(rates, opt_.io_period / substeps_) && substeps_ < 1000) ++substeps_;
  h_ = opt_.io_period / substeps_;   // exact division of the period
  integrator_ = opt_.integrator == Integrator::Default ? default_integrator : opt_.integrator;
  st_.plant = name_;
  drives_ = realise_drives(opt_.imperfections, models_->config.sea);
  sensor_imp_ = realise_sensors(opt_.imperfections, opt_.io_period, opt_.sensors.quantisation.q,
                                opt_.sensors.quantisation.theta);
}

void Plant::step(const Vec6& volts) {
  if (st_.fallen) return;
  if (!volts.allFinite()) throw OptionsError("step: volts must be finite");
  const double lim = models_->config.sea.voltage_limit;
  st_.volts = opt_.saturate_voltage ? Vec6(volts.cwiseMax(-lim).cwiseMin(lim)) : volts;
  advance(st_.volts);
  ++st_.tick;
  finish_tick(true);
}

void Plant::add_push(const Push& p) {
  auto fail = [](const std::string& what) { throw OptionsError("add_push: " + what); };
  if (!std::isfinite(p.magnitude) || p.magnitude < 0.0) fail("magnitude must be finite and >= 0");
  if (!std::isfinite(p.start)) fail("start must be finite");
  if (!std::isfinite(p.duration) || p.duration < 0.0) fail("duration must be finite and >= 0");
  if (!p.direction.allFinite() || p.direction.norm() < 1e-12)
    fail("direction must be a finite non-zero (x, z) vector");
  if (!p.point.allFinite()) fail("point must be finite");
  if (st_.num_pushes >= kMaxPushes)
    fail("at most " + std::to_string(kMaxPushes) + " pushes may be scheduled (clear_pushes first)");
  Push q = p;
  q.direction.normalize();
  st_.pushes[st_.num_pushes++] = q;
}

void Plant::clear_pushes() { st_.num_pushes = 0; }

PlantState Plant::save() const {
  PlantState s = st_;
  OwnStateWriter w(s.own);
  save_own(w);
  return s;
}

void Plant::restore(const PlantState& s) {
  if (std::strcmp(s.plant, name_) != 0)
    throw OptionsError(std::string("restore: state of a ") + s.plant + " plant given to a " + name_ +
                       " plant");
  // A state of another layout is refused before anything changes.
  PlantOwnState mine;
  OwnStateWriter w(mine);
  save_own(w);
  if (s.own.size != mine.size)
    throw OptionsError("restore: the saved state has " + std::to_string(s.own.size) + " own values, this " +
                       name_ + " plant " + std::to_string(mine.size) + " (another model?)");
  st_ = s;
  OwnStateReader r(st_.own);
  restore_own(r);
  on_restore();
  // Derived quantities are deterministic functions of the state: recompute them, but keep
  // the saved measured/reported frames (they carry the delay line).
  SensorFrame ideal;
  synthesise(ideal, truth_);
  truth_.fallen = st_.fallen;
  truth_.fall_reason = st_.fall_reason;
  truth_.fall_time = st_.fall_time;
  truth_.volts = st_.volts;
}

void Plant::begin_reset(const InitialState& s) {
  if (!std::isfinite(s.time)) throw OptionsError("reset: time must be finite");
  if (!s.q.allFinite() || !s.qdot.allFinite() || !s.theta.allFinite() ||
      !s.theta_dot.allFinite() || !s.base_velocity.allFinite())
    throw OptionsError("reset: initial state must be finite");
  st_ = PlantState{};
  st_.plant = name_;
  st_.t0 = s.time;
  st_.phase = s.phase;
}

void Plant::finish_tick(bool new_tick) {
  SensorFrame ideal;
  synthesise(ideal, truth_);
  ideal.utime = static_cast<std::int64_t>(std::llround(time() * 1e6));
  ideal.seq = st_.tick;
  apply_sensor_model(opt_.sensors, ideal);
  apply_sensor_imperfections(sensor_imp_, time() - st_.t0, ideal);
  const bool first = st_.tick == 0 && new_tick;   // nothing earlier to delay
  if (sensor_imp_.delay_ticks > 0) {
    // The imperfections' delay of d ticks (d >= the one-tick option's): the frame of tick
    // max(0, k - d), stamped with tick k's utime and seq.
    const int d = sensor_imp_.delay_ticks;
    constexpr std::int64_t n = kMaxSensorDelayTicks + 1;
    st_.delay_line[st_.tick % n] = ideal;
    if (new_tick || st_.tick == 0) {
      st_.reported = st_.delay_line[std::max<std::int64_t>(0, st_.tick - d) % n];
      st_.reported.utime = ideal.utime;
      st_.reported.seq = ideal.seq;
    }
  } else if (opt_.sensors.delay_one_tick && !first) {
    if (new_tick) {
      st_.reported = st_.measured;   // the previous tick's sample
      st_.reported.utime = ideal.utime;
      st_.reported.seq = ideal.seq;
    }
  } else {
    st_.reported = ideal;
  }
  st_.measured = ideal;
  truth_.volts = st_.volts;
  check_fall();
}

void Plant::check_fall() {
  if (!st_.fallen) {
    const FallBounds& b = opt_.fall;
    FallReason r = FallReason::None;
    const double pitch = truth_.upper_body_pitch, h = truth_.upper_body_pos[1];
    if (!std::isfinite(pitch) || !std::isfinite(h) || !st_.q.allFinite() || !st_.v.allFinite() ||
        !st_.theta.allFinite() || !st_.theta_dot.allFinite())
      r = FallReason::NonFinite;
    else if (pitch < b.pitch_min) r = FallReason::PitchBelow;
    else if (pitch > b.pitch_max) r = FallReason::PitchAbove;
    else if (h < b.height_min) r = FallReason::HeightBelow;
    else if (h > b.height_max) r = FallReason::HeightAbove;
    if (r != FallReason::None) {
      st_.fallen = true;
      st_.fall_reason = r;
      st_.fall_time = time();
    }
  }
  truth_.fallen = st_.fallen;
  truth_.fall_reason = st_.fall_reason;
  truth_.fall_time = st_.fall_time;
}

Vec6 static_motor_positions_of_drives(const FlexibleJointModel& fm, const Vec6& q) {
  PlanarData d(fm.rigid);
  const VecN qm = fm.St_pinv.transpose() * q;
  const Vec6 u = fm.St_pinv * gravity_torque(fm.rigid, d, qm);   // spring torques P (S q - theta)
  return q - u.cwiseQuotient(fm.P);
}

Vec6 static_motor_positions(const FlexibleJointModel& fm, PlanarData& data, const VecN& q) {
  const VecN& tg = gravity_torque(fm.rigid, data, q);
  const Vec6 u = fm.St_pinv * tg;   // per-drive spring torque P (S q - theta) at rest
  return fm.S * q - u.cwiseQuotient(fm.P);
}

void Plant::set_drive_order_motors(const InitialState& s) {
  if (s.motors_at_equilibrium) {
    st_.theta = static_motor_positions_of_drives(models_->model(s.phase), s.q);
    st_.theta_dot.setZero();
  } else {
    st_.theta = s.theta;
    st_.theta_dot = s.theta_dot;
  }
}

void contact_phase_and_cop(PlantTruth& tr, double num, double den, double lo, double hi, Phase previous) {
  tr.airborne = !tr.left.contact && !tr.right.contact;
  tr.phase = tr.left.contact && tr.right.contact ? Phase::DS
             : tr.left.contact                  ? Phase::LSS
             : tr.right.contact                 ? Phase::RSS
                                                : previous;
  if (den > 0.0) {
    tr.cop_x = num / den;
    tr.cop_in_support = tr.cop_x >= lo - 1e-12 && tr.cop_x <= hi + 1e-12;
  }
}

}  // namespace coman::sim
