// Plant imperfections: the presets, the seeded draws and the pure functions the plants call
// at the drive torque and in the sensor path (docs/sim.md "Imperfections").
#include "coman/sim/imperfections.hpp"

#include <cmath>
#include <sstream>

#include "coman/sim/plant.hpp"   // OptionsError

namespace coman::sim {

namespace {

inline std::uint64_t mix64(std::uint64_t x) {   // splitmix64 finaliser
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

inline double unit(std::uint64_t x) { return static_cast<double>(x >> 11) * 0x1.0p-53; }

// Streams: one per kind of draw, so adding a draw of one kind never shifts another's.
enum Stream : std::uint64_t {
  kMass = 1, kComX, kComZ, kInertia, kStiffness, kStiction, kDelay, kFtBias, kFtDrift, kFtNoise
};

std::uint64_t name_hash(const std::string& s) {   // FNV-1a: a link's draw index by name
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

[[noreturn]] void bad(const std::string& field, double value, const std::string& what) {
  std::ostringstream os;
  os.precision(12);
  os << "PlantOptions.imperfections." << field << " = " << value << ": " << what;
  throw OptionsError(os.str());
}

struct Field {
  const char* name;
  double Imperfections::*d;
};
constexpr Field kFields[] = {
    {"mass_bias", &Imperfections::mass_bias},
    {"com_bias", &Imperfections::com_bias},
    {"mass_std", &Imperfections::mass_std},
    {"com_std", &Imperfections::com_std},
    {"inertia_std", &Imperfections::inertia_std},
    {"stiffness_std", &Imperfections::stiffness_std},
    {"stiction_min_V", &Imperfections::stiction_min_V},
    {"stiction_max_V", &Imperfections::stiction_max_V},
    {"coulomb_ratio", &Imperfections::coulomb_ratio},
    {"stribeck_velocity", &Imperfections::stribeck_velocity},
    {"backlash", &Imperfections::backlash},
    {"torque_drop", &Imperfections::torque_drop},
    {"torque_drop_knee", &Imperfections::torque_drop_knee},
    {"delay_min", &Imperfections::delay_min},
    {"delay_max", &Imperfections::delay_max},
    {"ft_noise_force", &Imperfections::ft_noise_force},
    {"ft_noise_torque", &Imperfections::ft_noise_torque},
    {"ft_bias_force", &Imperfections::ft_bias_force},
    {"ft_bias_torque", &Imperfections::ft_bias_torque},
    {"ft_drift_force", &Imperfections::ft_drift_force},
    {"ft_drift_torque", &Imperfections::ft_drift_torque},
};

}  // namespace

double imperfection_uniform(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  return unit(mix64(mix64(seed ^ mix64(stream * 0x632be59bd9b4e019ull)) ^ index));
}

double imperfection_gauss(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  const std::uint64_t key = mix64(mix64(seed ^ mix64(stream * 0x632be59bd9b4e019ull)) ^ index);
  const double u1 = 1.0 - unit(mix64(key));   // (0, 1]
  const double u2 = unit(mix64(key ^ 0xd1b54a32d192ed03ull));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

Imperfections paper_like(std::uint64_t seed) {
  Imperfections i;
  i.seed = seed;
  i.mass_std = 0.05;            // CAD masses vs the built robot: cables, electronics, bolts
  i.com_std = 0.005;            // m
  i.inertia_std = 0.10;
  i.stiffness_std = 0.05;       // spring manufacturing spread
  i.stiction_min_V = 0.8;       // the paper's measured stiction deadband (sec. 5.2)
  i.stiction_max_V = 1.2;
  i.coulomb_ratio = 0.8;
  i.stribeck_velocity = 0.02;
  i.backlash = 2.9e-4;          // 1 arcmin: a harmonic drive's lost motion
  i.torque_drop = 0.10;
  i.torque_drop_knee = 0.8;
  i.encoder_quantisation = true;
  i.delay_min = 1e-3;           // the 1-2 ms sensor-to-controller latency
  i.delay_max = 2e-3;
  i.ft_noise_force = 0.5;
  i.ft_noise_torque = 0.02;
  i.ft_bias_force = 2.0;
  i.ft_bias_torque = 0.1;
  i.ft_drift_force = 0.2;       // N/s: strain-gauge drift as the sensor warms
  i.ft_drift_torque = 0.01;
  return i;
}

Imperfections imperfections_preset(const std::string& name, std::uint64_t seed) {
  if (name == "none") {
    Imperfections i;
    i.seed = seed;
    return i;
  }
  if (name == "paper-like") return paper_like(seed);
  throw OptionsError("imperfections: unknown preset '" + name + "' (expected none or paper-like)");
}

std::vector<std::string> imperfection_fields() {
  std::vector<std::string> out{"seed", "encoder_quantisation"};
  for (const Field& f : kFields) out.emplace_back(f.name);
  return out;
}

bool set_imperfection(Imperfections& imp, const std::string& name, double value) {
  if (name == "seed") {
    if (!(value >= 0.0 && value <= 9007199254740992.0 && value == std::floor(value)))
      bad("seed", value, "expected a whole number from 0 to 2^53");
    imp.seed = static_cast<std::uint64_t>(value);
    return true;
  }
  if (name == "encoder_quantisation") {
    if (value != 0.0 && value != 1.0) bad("encoder_quantisation", value, "expected true or false (1 or 0)");
    imp.encoder_quantisation = value != 0.0;
    return true;
  }
  for (const Field& f : kFields)
    if (name == f.name) {
      imp.*(f.d) = value;
      return true;
    }
  return false;
}

double get_imperfection(const Imperfections& imp, const std::string& name) {
  if (name == "seed") return static_cast<double>(imp.seed);
  if (name == "encoder_quantisation") return imp.encoder_quantisation ? 1.0 : 0.0;
  for (const Field& f : kFields)
    if (name == f.name) return imp.*(f.d);
  throw OptionsError("imperfections: no field '" + name + "'");
}

void validate(const Imperfections& i) {
  for (const Field& f : kFields)
    if (!std::isfinite(i.*(f.d))) bad(f.name, i.*(f.d), "must be finite");
  if (!(std::abs(i.mass_bias) <= 0.5)) bad("mass_bias", i.mass_bias, "must be within [-0.5, 0.5]");
  if (!(std::abs(i.com_bias) <= 0.05)) bad("com_bias", i.com_bias, "must be within [-0.05, 0.05] m");
  auto in = [](const char* n, double v, double lo, double hi, const char* unit) {
    if (!(v >= lo && v <= hi)) {
      std::ostringstream m;
      m << "must be within [" << lo << ", " << hi << "]" << unit;
      bad(n, v, m.str());
    }
  };
  // Standard deviations capped so that a 4-sigma draw keeps every mass, inertia and spring positive.
  in("mass_std", i.mass_std, 0.0, 0.2, "");
  in("com_std", i.com_std, 0.0, 0.02, " m");
  in("inertia_std", i.inertia_std, 0.0, 0.2, "");
  in("stiffness_std", i.stiffness_std, 0.0, 0.2, "");
  in("stiction_min_V", i.stiction_min_V, 0.0, 10.0, " V");
  in("stiction_max_V", i.stiction_max_V, 0.0, 10.0, " V");
  if (i.stiction_min_V > i.stiction_max_V)
    bad("stiction_min_V", i.stiction_min_V, "must not exceed stiction_max_V = " + std::to_string(i.stiction_max_V));
  in("coulomb_ratio", i.coulomb_ratio, 0.0, 1.0, " (sliding friction does not exceed stiction)");
  if (!(i.stribeck_velocity > 0.0)) bad("stribeck_velocity", i.stribeck_velocity, "must be > 0 rad/s");
  in("backlash", i.backlash, 0.0, 0.05, " rad");
  in("torque_drop_knee", i.torque_drop_knee, 0.0, 0.999, " (of the voltage limit)");
  // d(torque)/dV = 1 - drop (2 V - knee) / span stays > 0 up to the limit.
  const double kf = i.torque_drop_knee, max_drop = (1.0 - kf) / (2.0 - kf);
  if (!(i.torque_drop >= 0.0 && i.torque_drop < max_drop))
    bad("torque_drop", i.torque_drop,
        "must be within [0, " + std::to_string(max_drop) + ") for torque_drop_knee = " + std::to_string(kf) +
            " (beyond it the torque would fall as the voltage rises)");
  in("delay_min", i.delay_min, 0.0, 1.0, " s");
  in("delay_max", i.delay_max, 0.0, 1.0, " s");
  if (i.delay_min > i.delay_max)
    bad("delay_min", i.delay_min, "must not exceed delay_max = " + std::to_string(i.delay_max));
  for (const char* n : {"ft_noise_force", "ft_noise_torque", "ft_bias_force", "ft_bias_torque", "ft_drift_force",
                        "ft_drift_torque"})
    if (get_imperfection(i, n) < 0.0) bad(n, get_imperfection(i, n), "must be >= 0");
}

bool has_model_errors(const Imperfections& i) {
  return i.mass_bias != 0.0 || i.com_bias != 0.0 || i.mass_std > 0.0 || i.com_std > 0.0 ||
         i.inertia_std > 0.0 || i.stiffness_std > 0.0;
}

std::shared_ptr<const ComanModels> perturbed_models(std::shared_ptr<const ComanModels> models,
                                                    const Imperfections& imp) {
  if (!models || !has_model_errors(imp)) return models;
  RobotDescription robot = models->robot;
  ComanConfig cfg = models->config;
  // The models need mirror-image legs (the DS model lumps them, LSS mirrors RSS), so the
  // two links of a pair share one draw: each right-leg link draws under its left twin's name.
  const auto& j = cfg.robot.joints;
  auto draw_name = [&](const std::string& link) {
    for (int k = 0; k < 3; ++k) {
      const JointInfo* r = robot.find_joint(j[5 - k]);
      const JointInfo* l = robot.find_joint(j[k]);
      if (r && l && r->child == link) return l->child;
    }
    return link;
  };
  const std::uint64_t s = imp.seed;
  for (LinkInfo& l : robot.links) {
    if (!l.has_inertial || l.mass <= 0.0) continue;
    const std::uint64_t k = name_hash(draw_name(l.name));
    const double fm = (1.0 + imp.mass_bias) * (1.0 + imp.mass_std * imperfection_gauss(s, kMass, k));
    const double fi = fm * (1.0 + imp.inertia_std * imperfection_gauss(s, kInertia, k));
    l.mass *= fm;
    l.inertia *= fi;
    l.com.x() += imp.com_bias + imp.com_std * imperfection_gauss(s, kComX, k);
    l.com.z() += imp.com_std * imperfection_gauss(s, kComZ, k);
  }
  for (int i = 0; i < kNumDrives; ++i)
    cfg.sea.P[i] *= 1.0 + imp.stiffness_std * imperfection_gauss(s, kStiffness, static_cast<std::uint64_t>(i));
  return build_coman_models(cfg, robot);
}

DriveImperfections realise_drives(const Imperfections& imp, const SeaParams& sea) {
  DriveImperfections d;
  d.friction = imp.stiction_max_V > 0.0;
  for (int i = 0; i < kNumDrives; ++i) {
    const double u = imperfection_uniform(imp.seed, kStiction, static_cast<std::uint64_t>(i));
    const double vs = imp.stiction_min_V + u * (imp.stiction_max_V - imp.stiction_min_V);
    d.static_friction[i] = sea.KVT[i] * vs;
    d.coulomb[i] = imp.coulomb_ratio * d.static_friction[i];
  }
  d.stribeck_velocity = imp.stribeck_velocity;
  d.backlash_half = 0.5 * imp.backlash;
  d.drop = imp.torque_drop;
  d.limit_V = sea.voltage_limit;
  d.knee_V = imp.torque_drop_knee * sea.voltage_limit;
  return d;
}

Vec6 effective_volts(const DriveImperfections& d, const Vec6& V) {
  if (d.drop <= 0.0) return V;
  Vec6 out = V;
  for (int i = 0; i < kNumDrives; ++i) {
    const double a = std::abs(V[i]);
    if (a <= d.knee_V) continue;
    // Torque = K_VT(V) V with the torque constant falling linearly from the knee to
    // (1 - drop) K_VT at the limit (validate() keeps the torque rising with the voltage).
    const double x = std::min(1.0, (a - d.knee_V) / (d.limit_V - d.knee_V));
    const double eff = a * (1.0 - d.drop * x);
    out[i] = std::copysign(eff, V[i]);
  }
  return out;
}

Vec6 backlash_theta(const DriveImperfections& d, const Vec6& theta, const Vec6& q_drive) {
  if (d.backlash_half <= 0.0) return theta;
  Vec6 out;
  for (int i = 0; i < kNumDrives; ++i) {
    const double e = theta[i] - q_drive[i];
    const double dz = std::abs(e) <= d.backlash_half ? 0.0 : e - std::copysign(d.backlash_half, e);
    out[i] = q_drive[i] + dz;
  }
  return out;
}

Vec6 motor_friction(const DriveImperfections& d, const Vec6& a_free, const Vec6& thd, const Vec6& J,
                    double h) {
  if (!d.friction) return a_free;
  Vec6 a;
  for (int i = 0; i < kNumDrives; ++i) {
    const double a_stop = -thd[i] / h;
    if (std::abs(J[i] * (a_stop - a_free[i])) <= d.static_friction[i]) {
      a[i] = a_stop;   // stiction holds (or friction stops the motor within this step)
      continue;
    }
    const double v = thd[i] / d.stribeck_velocity;
    const double tf = d.coulomb[i] + (d.static_friction[i] - d.coulomb[i]) * std::exp(-v * v);
    a[i] = a_free[i] - std::copysign(tf, thd[i] + h * a_free[i]) / J[i];
  }
  return a;
}

SensorImperfections realise_sensors(const Imperfections& imp, double io_period, double q_step,
                                    double theta_step) {
  SensorImperfections s;
  const double dmin = std::round(imp.delay_min / io_period), dmax = std::round(imp.delay_max / io_period);
  const double u = imperfection_uniform(imp.seed, kDelay, 0);
  s.delay_ticks = static_cast<int>(std::min(dmax, dmin + std::floor(u * (dmax - dmin + 1.0))));
  if (s.delay_ticks > kMaxSensorDelayTicks)
    bad("delay_max", imp.delay_max,
        "more than " + std::to_string(kMaxSensorDelayTicks) + " I/O periods of " + std::to_string(io_period) + " s");
  s.quantise = imp.encoder_quantisation;
  s.q_step = q_step;
  s.theta_step = theta_step;
  s.noise_seed = mix64(imp.seed ^ mix64(kFtNoise));
  s.noise_force = imp.ft_noise_force;
  s.noise_torque = imp.ft_noise_torque;
  // Sagittal channels only: f_x, f_z, t_y (the others carry no physics in a planar model).
  for (int side = 0; side < 2; ++side) {
    Wrench& b = side == 0 ? s.bias_left : s.bias_right;
    Wrench& r = side == 0 ? s.drift_left : s.drift_right;
    for (int c : {0, 2, 4}) {
      const std::uint64_t k = static_cast<std::uint64_t>(6 * side + c);
      const double sb = c == 4 ? imp.ft_bias_torque : imp.ft_bias_force;
      const double sr = c == 4 ? imp.ft_drift_torque : imp.ft_drift_force;
      b[c] = sb * imperfection_gauss(imp.seed, kFtBias, k);
      r[c] = sr * imperfection_gauss(imp.seed, kFtDrift, k);
    }
  }
  s.ft = imp.ft_noise_force > 0.0 || imp.ft_noise_torque > 0.0 || imp.ft_bias_force > 0.0 ||
         imp.ft_bias_torque > 0.0 || imp.ft_drift_force > 0.0 || imp.ft_drift_torque > 0.0;
  return s;
}

void apply_sensor_imperfections(const SensorImperfections& s, double t, SensorFrame& f) {
  if (s.ft) {
    const std::uint64_t n = static_cast<std::uint64_t>(f.seq) * 16u;
    int side = 0;
    for (Wrench* w : {&f.ft_left, &f.ft_right}) {
      const Wrench& b = side == 0 ? s.bias_left : s.bias_right;
      const Wrench& r = side == 0 ? s.drift_left : s.drift_right;
      for (int c : {0, 2, 4}) {
        const double sd = c == 4 ? s.noise_torque : s.noise_force;
        (*w)[c] += b[c] + r[c] * t + sd * imperfection_gauss(s.noise_seed, 0, n + 6 * side + c);
      }
      ++side;
    }
  }
  if (s.quantise) {
    for (int i = 0; i < kNumDrives; ++i) {
      if (s.q_step > 0.0) f.q[i] = s.q_step * std::nearbyint(f.q[i] / s.q_step);
      if (s.theta_step > 0.0) f.theta[i] = s.theta_step * std::nearbyint(f.theta[i] / s.theta_step);
    }
  }
}

}  // namespace coman::sim
