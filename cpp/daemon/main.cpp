// coman_daemon: the real-time control loop of the COMAN sagittal controllers.
//
//   coman_daemon [--config config/daemon.yaml] [--hal sim|robot|idle] [--plant reduced|contact|mujoco]
//                [--realtime on|off] [--rate HZ] [--controller NAME] [--gains FILE] [--feedforward F]
//                [--mode idle|hold|balance|walk] [--setpoint q1,..,q6] [--duration S]
//                [--trajectory FILE] [--switch-on auto|schedule|forces] [--push M,T0,DT[,DX,DZ]]
//                [--cop-feedback auto|on|off] [--no-cop-feedback] [--plant-model-error M,C]
//                [--imperfections none|paper-like|FILE] [--imperfections-seed N]
//                [--sensor-noise SEED] [--initial-offset A,A,A,A,A,A] [--walk-start S] [--log FILE] [--log-max-bytes N]
//                [--lcm-url URL] [--run-id N] [--auth-key-file F] [--lockstep] [--require-rt] [--print-config]
//                [--timing]
//
// Exit status: 0 after a clean shutdown (SIGINT/SIGTERM or --duration), 2 for a bad
// configuration or argument, 3 when --require-rt is given and real-time set-up fails,
// 1 when the run had to end early (the backend cannot go on: a diverged simulated plant)
// or for any other failure.
#include <atomic>
#include <pthread.h>
#include <sched.h>
#include <cmath>
#include <fstream>
#include <iterator>
#include <random>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "coman/core/coman_models.hpp"
#include "coman/core/errors.hpp"
#include "coman/core/sensor_frame.hpp"
#include "coman/hal/sim_backend.hpp"
#include "coman/sim/plant_registry.hpp"
#include "control_loop.hpp"
#include "daemon_config.hpp"
#include "imperfections_config.hpp"
#include "gain_bounds.hpp"
#include "hal_limits.hpp"
#include "install_layout.hpp"
#include "io_thread.hpp"
#include "lcm_robot_bridge.hpp"
#include "phase_timer.hpp"
#include "rt_runner.hpp"
#include "trajectory_file.hpp"

using namespace coman;
using namespace coman::daemon;

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }

[[noreturn]] void usage_error(const std::string& what) {
  std::fprintf(stderr, "coman_daemon: %s (see --help)\n", what.c_str());
  std::exit(2);
}

const char* kHelp =
    "usage: coman_daemon [options]\n"
    "  --config FILE        daemon configuration (default: the installed data/config/daemon.yaml)\n"
    "  --hal sim|robot|idle backend (overrides hal)\n"
    "  --plant NAME         simulated plant (overrides sim.plant; the plants are listed below)\n"
    "  --realtime on|off    pace the sim HAL to the wall clock (overrides sim.realtime)\n"
    "  --rate HZ            control rate, 100..5000\n"
    "  --controller NAME    a registered controller: A, B, C (PDD, PPDD, PD with gravity\n"
    "                       compensation) or another (docs/controllers.md); the gains file must give it gains\n"
    "  --gains FILE         controller gains (overrides gains; e.g. coman tune's output)\n"
    "  --feedforward F      exact | gravity | none | terms joined by + (overrides feedforward)\n"
    "  --mode M             initial mode: idle, hold, balance, walk\n"
    "  --setpoint a,b,c,d,e,f   balance set-point, rad, drive order LA LK LH RH RK RA\n"
    "  --duration S         run S seconds of loop time, then shut down cleanly\n"
    "  --trajectory FILE    walking trajectory (coman trajectory) played in walk mode\n"
    "  --switch-on auto|schedule|forces   phase switching (overrides walk.switch_on)\n"
    "  --cop-feedback auto|on|off   CoP/ZMP feedback above the joint controllers (cop_feedback.enabled)\n"
    "  --no-cop-feedback    the paper's pure joint tracking (same as --cop-feedback off)\n"
    "  --log FILE           LCM event log of what the daemon publishes and receives\n"
    "  --log-max-bytes N    stop logging (not controlling) at N bytes (overrides log.max_bytes)\n"
    "  --push M,T0,DT[,DX,DZ]  sim HAL: push the upper body with M newtons from T0 for DT s\n"
    "  --sensor-noise SEED  sim HAL: seeded sensor noise (docs/sim.md)\n"
    "  --bumpless on|off    the decaying offset at phase switches (walk.bumpless_transfer)\n"
    "  --switch-instant first|least_jump   where in the switching window a phase switch happens\n"
    "                       (walk.switch_instant; least_jump: the first allowed tick whose raw\n"
    "                       controller jump is within --switch-jump-target V, default 1.2)\n"
    "  --ds-law auto|paper|per_leg   the double-support law's legs (walk.ds_law; paper: the\n"
    "                       lumped DS model's mean of the legs, per_leg: each leg its own)\n"
    "  --ds-feedforward paper|whole_body   the double support's feed-forward load split\n"
    "                       (walk.ds_feedforward; whole_body: the load moves between the feet,\n"
    "                       continuous with the SS models' at the switches)\n"
    "  --gain-blend S       walk.gain_blend: the DS law's gains blended with the single supports'\n"
    "                       over S seconds at each end of a double support (0: off)\n"
    "  --initial-offset A,A,A,A,A,A  sim HAL: rad added to the plant's initial posture per drive\n"
    "                       (LA..RA, each within 0.05; a trial's posture error, docs/experiments.md)\n"
    "  --walk-start S       --mode walk: enter the trajectory S s in (0..1 s; a trial's start\n"
    "                       against the gait phase), the plant starting in that posture\n"
    "  --plant-model-error M,C   sim HAL: the plant's link masses x (1 + M) and CoMs moved C m\n"
    "  --imperfections SPEC  sim HAL: none, paper-like or a YAML file with an imperfections: block\n"
    "                        (overrides sim.imperfections; docs/sim.md)\n"
    "  --imperfections-seed N  sim HAL: the seed of the imperfections' draws (integer >= 0)\n"
    "                       along each link's x axis, the controller keeping the nominal model\n"
    "  --lcm-url URL        LCM provider (e.g. memq:// for a self-contained run)\n"
    "  --run-id N           this run's id, which commands must carry (default: random, printed)\n"
    "  --auth-key-file F    HMAC-SHA256 key: commands must be signed with it (lcm.auth_key_file)\n"
    "  --lockstep           robot HAL: wait for each sensor frame and answer it once, on simulated\n"
    "                       time (robot_hal.lockstep; an outside simulator is the robot)\n"
    "  --require-rt         refuse to start without SCHED_FIFO and mlockall\n"
    "  --print-config       print the effective configuration and exit\n"
    "  --timing             print the wall time of each phase (config, models, trajectory, plant and\n"
    "                       loop set-up, run, log flush) at exit\n";

// The balance set-point is refused here as the I/O thread refuses CMD_SET_SETPOINT over
// LCM: every angle within the URDF limits of its joint (the LSS model is in drive order).
void check_setpoint(const Vec6& q, const ComanModels& m) {
  const PlanarModel& l = m.lss.rigid;
  for (int i = 0; i < kNumDrives; ++i) {
    if (q[i] >= l.lower[i] && q[i] <= l.upper[i]) continue;
    std::ostringstream o;
    o << "--setpoint: " << kDriveNames[i] << " (" << l.joint_names[i] << ") " << q[i]
      << " rad is outside the joint limits [" << l.lower[i] << ", " << l.upper[i] << "] rad of "
      << m.robot.source;
    usage_error(o.str());
  }
}

// What the command line asks beyond the configuration's keys.
struct SimExperiment {                   // sim HAL only: experiments
  std::vector<sim::Push> pushes;
  long long noise_seed = -1;             // seeded sensor noise
  double mass_error = 0.0, com_error = 0.0;   // plant model != controller model
  Vec6 initial_offset = Vec6::Zero();         // the trial's initial posture error
  long long imperfections_seed = -1;          // -1 = the file's or 1
  bool imperfections_given = false;
  bool any() const {
    return !pushes.empty() || noise_seed >= 0 || mass_error != 0.0 || com_error != 0.0 ||
           initial_offset != Vec6::Zero() || imperfections_given || imperfections_seed >= 0;
  }
};
struct Args {
  bool help = false;
  bool print_config = false;
  bool timing = false;                   // --timing: the phases' wall time at exit
  Vec6 setpoint = Vec6::Zero();
  double walk_start = 0.0;               // s into the trajectory where the walk begins
  SimExperiment sim;
};

// --config FILE (the last one given), loaded and validated; exits 2 when it cannot be.
DaemonConfig load_config(int argc, char** argv) {
  std::string config_path = default_daemon_config_path();
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--config") == 0 && i + 1 < argc) config_path = argv[i + 1];
  try {
    return load_daemon_config(config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coman_daemon: %s\n", e.what());
    std::exit(2);
  }
}

double parse_seed(const std::string& flag, double seed) {
  if (!(seed >= 0.0 && seed <= 9007199254740992.0 && seed == std::floor(seed)))
    usage_error(flag + ": expected an integer seed >= 0");
  return seed;
}

// The command line, one option at a time: a malformed value exits 2 (usage_error).
struct ArgReader {
  int argc;
  char** argv;
  int i = 1;
  std::string a;   // the option being read
  std::string val() {
    if (i + 1 >= argc) usage_error(a + ": missing value");
    return argv[++i];
  }
  double number(const std::string& s) const {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0') usage_error(a + ": expected a number, got '" + s + "'");
    if (!std::isfinite(v)) usage_error(a + ": expected a finite number, got '" + s + "'");
    return v;
  }
};

// An option overriding a configuration key (validated afterwards); false for any other.
bool config_override(ArgReader& r, DaemonConfig& cfg, SimExperiment& x) {
  const std::string& a = r.a;
  if (a == "--hal") {
    cfg.hal = r.val();
  } else if (a == "--plant") {
    cfg.plant = r.val();
  } else if (a == "--realtime") {
    const std::string v = r.val();
    if (v != "on" && v != "off") usage_error("--realtime: expected on or off, got '" + v + "'");
    cfg.realtime = v == "on";
  } else if (a == "--rate") {
    cfg.rate_hz = r.number(r.val());
  } else if (a == "--controller") {
    cfg.controller = r.val();
  } else if (a == "--gains") {
    cfg.gains = r.val();
  } else if (a == "--feedforward") {
    cfg.feedforward = r.val();
  } else if (a == "--mode") {
    cfg.initial_mode = r.val();
  } else if (a == "--duration") {
    cfg.duration = r.number(r.val());
  } else if (a == "--imperfections") {
    cfg.imperfections = r.val();
    x.imperfections_given = true;
  } else if (a == "--trajectory") {
    cfg.trajectory = r.val();
  } else if (a == "--switch-on") {
    cfg.switch_on = r.val();
  } else if (a == "--switch-instant") {
    cfg.switch_instant = r.val();
  } else if (a == "--ds-law") {
    cfg.ds_law = r.val();
  } else if (a == "--ds-feedforward") {
    cfg.ds_feedforward = r.val();
  } else if (a == "--gain-blend") {
    cfg.gain_blend = r.number(r.val());
  } else if (a == "--switch-jump-target") {
    cfg.switch_jump_target = r.number(r.val());
  } else if (a == "--cop-feedback") {
    cfg.cop_feedback = r.val();
  } else if (a == "--bumpless") {
    const std::string v = r.val();
    if (v != "on" && v != "off") usage_error("--bumpless: expected on or off, got '" + v + "'");
    cfg.bumpless_transfer = v == "on";
  } else if (a == "--no-cop-feedback") {
    cfg.cop_feedback = "off";
  } else if (a == "--log") {
    cfg.log_path = r.val();
  } else if (a == "--log-max-bytes") {
    cfg.log_max_bytes = r.number(r.val());
  } else if (a == "--lcm-url") {
    cfg.lcm_url = r.val();
  } else if (a == "--run-id") {
    const double id = r.number(r.val());
    if (!(id >= 1 && id <= 9.007199254740992e15 && id == std::floor(id)))
      usage_error("--run-id: expected a whole number from 1 to 2^53");
    cfg.run_id = static_cast<std::int64_t>(id);
  } else if (a == "--auth-key-file") {
    cfg.auth_key_file = r.val();
  } else if (a == "--lockstep") {
    cfg.lockstep = true;
  } else if (a == "--require-rt") {
    cfg.require_rt = true;
  } else {
    return false;
  }
  return true;
}

// An option of this run that is not a configuration key (the set-point, the sim HAL's
// experiments, --print-config); false for an unknown one.
bool run_option(ArgReader& r, Args& args) {
  const std::string& a = r.a;
  SimExperiment& x = args.sim;
  if (a == "--setpoint") {
    std::stringstream ss(r.val());
    std::string item;
    int n = 0;
    while (std::getline(ss, item, ',')) {
      if (n >= 6) usage_error("--setpoint: expected 6 comma-separated angles");
      char* end = nullptr;
      const double v = std::strtod(item.c_str(), &end);
      if (item.empty() || *end != '\0' || !std::isfinite(v))
        usage_error("--setpoint: " + std::string(kDriveNames[n]) + ": expected a finite angle in rad, got '" +
                    item + "'");
      args.setpoint[n++] = v;
    }
    if (n != 6) usage_error("--setpoint: expected 6 comma-separated angles (LA LK LH RH RK RA)");
  } else if (a == "--push") {
    // MAG,START,DURATION[,DIR_X,DIR_Z]: N, s, s; world direction (default +x, a rear push)
    std::stringstream ss(r.val());
    std::vector<double> f;
    for (std::string item; std::getline(ss, item, ',');) f.push_back(r.number(item));
    if (f.size() != 3 && f.size() != 5) usage_error("--push: expected MAG,START,DURATION[,DIR_X,DIR_Z]");
    sim::Push p;
    p.magnitude = f[0];
    p.start = f[1];
    p.duration = f[2];
    if (f.size() == 5) p.direction = Vec2(f[3], f[4]);
    x.pushes.push_back(p);
  } else if (a == "--sensor-noise") {
    x.noise_seed = static_cast<long long>(parse_seed(a, r.number(r.val())));
  } else if (a == "--initial-offset") {
    std::stringstream ss(r.val());
    int n = 0;
    for (std::string item; std::getline(ss, item, ',');) {
      if (n >= 6) usage_error("--initial-offset: expected 6 comma-separated angles (LA LK LH RH RK RA)");
      const double v = r.number(item);
      if (!(std::abs(v) <= 0.05)) usage_error("--initial-offset: each angle must be within [-0.05, 0.05] rad");
      x.initial_offset[n++] = v;
    }
    if (n != 6) usage_error("--initial-offset: expected 6 comma-separated angles (LA LK LH RH RK RA)");
  } else if (a == "--walk-start") {
    args.walk_start = r.number(r.val());
    if (!(args.walk_start >= 0.0 && args.walk_start <= 1.0)) usage_error("--walk-start: expected seconds in [0, 1]");
  } else if (a == "--plant-model-error") {
    std::stringstream ss(r.val());
    std::vector<double> f;
    for (std::string item; std::getline(ss, item, ',');) f.push_back(r.number(item));
    if (f.size() != 2) usage_error("--plant-model-error: expected MASS_FRACTION,COM_OFFSET_M");
    if (!(std::abs(f[0]) <= 0.5)) usage_error("--plant-model-error: mass fraction must be within [-0.5, 0.5]");
    if (!(std::abs(f[1]) <= 0.05)) usage_error("--plant-model-error: CoM offset must be within [-0.05, 0.05] m");
    x.mass_error = f[0];
    x.com_error = f[1];
  } else if (a == "--imperfections-seed") {
    x.imperfections_seed = static_cast<long long>(parse_seed(a, r.number(r.val())));
  } else if (a == "--print-config") {
    args.print_config = true;
  } else if (a == "--timing") {
    args.timing = true;
  } else {
    return false;
  }
  return true;
}

// The command line's overrides onto cfg (validated afterwards) and its other options;
// stops at --help.
Args parse_args(int argc, char** argv, DaemonConfig& cfg) {
  Args args;
  for (ArgReader r{argc, argv, 1, {}}; r.i < argc; ++r.i) {
    r.a = argv[r.i];
    if (r.a == "--help" || r.a == "-h") {
      args.help = true;
      return args;
    }
    if (r.a == "--config") {
      ++r.i;   // read by load_config
      continue;
    }
    if (!config_override(r, cfg, args.sim) && !run_option(r, args)) usage_error("unknown option '" + r.a + "'");
  }
  return args;
}

void print_help() {
  std::fputs(kHelp, stdout);
  std::fputs("plants (--plant, sim.plant):\n", stdout);
  for (const sim::PlantInfo& p : sim::kPlants) std::printf("  %-9s %s\n", p.name, p.description);
}

// What the configuration names: the robot's models, the gains, the trajectory.
struct Inputs {
  std::shared_ptr<const ComanModels> models;
  GainSet gains;
  Trajectory trajectory;
};

// Exits 2 when a file cannot be read or is refused (gains outside gain_bounds, a balance
// set-point outside the joint limits).
Inputs load_inputs(const DaemonConfig& cfg, const Args& args, PhaseTimer& timer) {
  Inputs in;
  try {
    in.models = load_coman_models(cfg.robot_config);
    in.gains = load_gains(cfg.gains);
    const std::string out_of_bounds = check_gain_bounds(in.gains, cfg);
    if (!out_of_bounds.empty()) throw ConfigError(cfg.gains + ": " + out_of_bounds);
    timer.mark("models");
    if (!cfg.trajectory.empty())   // drive order
      in.trajectory = Trajectory::load(cfg.trajectory, in.models->lss.rigid.lower, in.models->lss.rigid.upper);
    timer.mark("trajectory");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coman_daemon: %s\n", e.what());
    std::exit(2);
  }
  check_setpoint(args.setpoint, *in.models);
  return in;
}

// The sim HAL's backend: the plant of sim.plant with its imperfections and the command
// line's experiments, reset to the run's initial state.
std::unique_ptr<hal::Backend> sim_backend(const DaemonConfig& cfg, const Args& args, const Inputs& in) {
  const SimExperiment& x = args.sim;
  sim::PlantOptions po;
  po.io_period = 1.0 / cfg.rate_hz;
  if (x.noise_seed >= 0) {
    po.sensors.noise = true;
    po.sensors.seed = static_cast<std::uint64_t>(x.noise_seed);
  }
  // The plant differs from the controller's model by its imperfections (docs/sim.md);
  // --plant-model-error adds its systematic mass and CoM errors to them.
  po.imperfections = load_imperfections(cfg.imperfections, x.imperfections_seed);
  if (x.mass_error != 0.0 || x.com_error != 0.0) {
    po.imperfections.mass_bias = x.mass_error;
    po.imperfections.com_bias = x.com_error;
  }
  auto plant = sim::make_plant(cfg.plant.name(), in.models, po);
  sim::InitialState s0;
  s0.phase = cfg.initial_phase;
  // Walking from the command line: the simulated robot starts at rest in the
  // trajectory's first posture (the robot itself would be brought there in hold).
  if (cfg.initial_mode == Mode::Walk && !in.trajectory.empty()) s0.q = in.trajectory.at(args.walk_start).ref.q;
  s0.q += x.initial_offset;
  plant->reset(s0);
  for (const auto& p : x.pushes) plant->add_push(p);
  return std::make_unique<hal::SimBackend>(std::move(plant));
}

// The backend of `hal`; robot_bridge is set with the robot HAL (its datagrams and commands
// go through the I/O thread).  Exits 2 when it cannot be built.
std::unique_ptr<hal::Backend> build_backend(const DaemonConfig& cfg, const Args& args, const Inputs& in,
                                            LcmRobotBridge*& robot_bridge) {
  std::unique_ptr<hal::Backend> backend;
  robot_bridge = nullptr;
  const bool robot = cfg.hal == HalKind::Robot;
  try {
    if (robot) {
      auto rb = std::make_unique<LcmRobotBridge>(cfg);
      robot_bridge = rb.get();
      backend = std::move(rb);
    } else {
      backend = sim_backend(cfg, args, in);
    }
    if (robot && args.sim.any())
      usage_error("--push, --sensor-noise, --initial-offset, --plant-model-error and --imperfections need the sim HAL");
    if (cfg.hal == HalKind::Idle) backend = std::make_unique<hal::IdleBackend>(std::move(backend));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coman_daemon: HAL '%s': %s\n", cfg.hal.name(), e.what());
    std::exit(2);
  }
  return backend;
}

// Commands only from where they belong: this run's id (--run-id or a random one), and the
// key's HMAC when lcm.auth_key_file is set (exits 2 when the key cannot be read or is short).
Origin make_origin(const DaemonConfig& cfg) {
  Origin origin;
  origin.run_id = cfg.run_id;
  if (origin.run_id == 0) {
    std::random_device rd;   // 53 bits: exact in a double (Python's JSON, the monitor)
    while (origin.run_id == 0)
      origin.run_id = static_cast<std::int64_t>(((static_cast<std::uint64_t>(rd()) << 32) | rd()) & ((1ULL << 53) - 1));
  }
  if (!cfg.auth_key_file.empty()) {
    std::ifstream kf(cfg.auth_key_file, std::ios::binary);
    if (!kf) usage_error("lcm.auth_key_file: cannot read '" + cfg.auth_key_file + "'");
    origin.key.assign(std::istreambuf_iterator<char>(kf), std::istreambuf_iterator<char>());
    if (origin.key.size() < 16)
      usage_error("lcm.auth_key_file: '" + cfg.auth_key_file + "' holds " + std::to_string(origin.key.size()) +
                  " bytes, expected a key of at least 16");
  }
  return origin;
}

// Paced: every thread but the loop's (the I/O thread, the log writer) starts on
// realtime.io_cpu, inheriting this thread's affinity; the loop thread moves itself to
// realtime.cpu (setup_thread).  Unpaced runs keep both cores for both.
void pin_helper_threads(const DaemonConfig& cfg, bool paced) {
  if (paced && cfg.io_cpu >= 0 && cfg.io_cpu < static_cast<int>(std::thread::hardware_concurrency())) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cfg.io_cpu, &set);
    pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  }
}

// Memory locking (process-wide, now) and the PM QoS latency request (held by `latency`
// until the daemon exits); the loop thread's scheduling is set up in run_realtime.
bool set_up_realtime(const DaemonConfig& cfg, bool paced, CpuLatencyRequest& latency, std::string& lock_why) {
  const bool locked = lock_memory(lock_why);
  std::string latency_why;
  if (paced && cfg.max_cpu_latency_us >= 0 && !latency.hold(cfg.max_cpu_latency_us, latency_why))
    std::fprintf(stderr, "coman_daemon: warning: realtime.max_cpu_latency_us: %s (idle cores may wake late)\n",
                 latency_why.c_str());
  return locked;
}

struct LoopRun {
  RunResult result;
  bool refused = false;   // --require-rt and the real-time set-up failed
};

// The loop thread: real-time set-up (paced runs), the initial mode, then run_loop until
// SIGINT/SIGTERM, --duration or the end of a walk.
LoopRun run_realtime(ControlLoop& loop, Queues& queues, DaemonConfig& cfg, hal::Hal& hal, bool paced, bool locked,
                     const std::string& lock_why, const Trajectory& trajectory, double walk_start) {
  LoopRun out;
  std::thread rt([&] {
    if (paced) {
      const RtSetup r = setup_thread(cfg.rt_priority, cfg.rt_cpu);
      std::string problems = r.problems + (locked ? "" : lock_why + "\n");
      if (!r.complete() || !locked) {
        if (cfg.require_rt) {
          std::fprintf(stderr, "coman_daemon: --require-rt: real-time set-up failed:\n%s", problems.c_str());
          out.refused = true;
          return;
        }
        std::fprintf(stderr,
                     "coman_daemon: warning: running without full real-time set-up (timing will "
                     "jitter):\n%s", problems.c_str());
      }
    }
    // --walk-start: the walk's clock starts S s before the first tick (the trajectory is
    // entered S s in, the plant already in that posture).
    loop.set_mode_local(cfg.initial_mode, cfg.initial_mode == Mode::Walk ? -std::llround(1e6 * walk_start) : 0);
    if (cfg.initial_mode == Mode::Walk && cfg.duration <= 0.0) cfg.duration = trajectory.duration() + 1.0;
    const bool robot = cfg.hal == HalKind::Robot;
    const Pacing pacing = !robot ? Pacing::Own : cfg.lockstep ? Pacing::Lockstep
                                             : cfg.pacing == RobotPacing::Frames ? Pacing::Frames : Pacing::Own;
    out.result = run_loop(loop, queues, cfg, paced, g_stop, pacing == Pacing::Own ? nullptr : &hal, pacing);
  });
  rt.join();
  return out;
}

// The run summary on stderr: what was controlled, and how complete its record is
// (docs/daemon.md).
void print_summary(const DaemonConfig& cfg, const RunResult& rr, const ControlLoop& loop, hal::Hal& hal,
                   const Queues& queues, const IoThread& io, bool paced) {
  if (loop.fatal_error()) {
    std::fprintf(stderr, "coman_daemon: run ended at t = %.3f s: %s (faults 0x%x)\n",
                 static_cast<double>(rr.ticks) / cfg.rate_hz, loop.fatal_error(),
                 static_cast<unsigned>(loop.faults()));
  }
  if (const char* why = hal.fallen()) {
    // The simulated robot's truth, for the experiment runner (coman experiment keeps it
    // beside what `coman analyze` finds in the log).
    hal::Backend* b = &hal.backend();
    if (auto* idle = dynamic_cast<hal::IdleBackend*>(b)) b = &idle->inner();
    const auto* s = dynamic_cast<hal::SimBackend*>(b);
    std::fprintf(stderr, "coman_daemon: the simulated robot fell at t = %.4f s: %s\n",
                 s ? s->plant().truth().fall_time : std::nan(""), why);
  }
  const LogCounts lc = io.log_counts();
  const std::string log_summary =
      cfg.log_path.empty()
          ? std::string("no log")
          : "log " + cfg.log_path + ": " + std::to_string(lc.events) + " events, " + std::to_string(lc.bytes) +
                " bytes written, " + std::to_string(lc.dropped) + " events dropped (log ring full), " +
                std::to_string(lc.unwritten) + " not written (cap or write failure)";
  std::fprintf(stderr,
               "coman_daemon: stopped after %lld ticks (%s HAL, %s), %lld deadline misses, "
               "%lld messages rejected, %lld records dropped, %lld published (%lld refused by the transport); %s; "
               "%lld phase switches (largest voltage jump %.3f V, %lld switching-condition "
               "violations; %lld on the FT sensors, %lld forced at the window's end; lift-offs: %lld on the FT "
               "sensors, %lld forced)\n",
               static_cast<long long>(rr.ticks), hal.name(), paced ? "paced" : "unpaced",
               static_cast<long long>(rr.misses), static_cast<long long>(queues.rejected.load()),
               static_cast<long long>(queues.dropped_records.load()),
               static_cast<long long>(io.published()), static_cast<long long>(io.publish_failures()),
               log_summary.c_str(),
               static_cast<long long>(loop.switch_count()), loop.max_switch_jump(),
               static_cast<long long>(loop.switch_violations()),
               static_cast<long long>(loop.ft_switches()), static_cast<long long>(loop.forced_switches()),
               static_cast<long long>(loop.ft_liftoffs()), static_cast<long long>(loop.forced_liftoffs()));
  // Paced on its own clock: how late each tick started after its deadline (whole us, rounded
  // down as cyclictest counts them; bench/run_daemon_timing reads this line) and the loop
  // thread's CPU time (realtime.wakeup_spin_us spends it spinning).
  if (rr.wakeup.count() > 0)
    std::fprintf(stderr,
                 "coman_daemon: wake-up latency (tick start - deadline) over %lld ticks: p50 %.0f us, "
                 "p99 %.0f us, p99.9 %.0f us, max %.0f us; wakeup_spin_us %d; loop thread CPU %.3f s\n",
                 static_cast<long long>(rr.wakeup.count()), rr.wakeup.quantile_floor(0.5),
                 rr.wakeup.quantile_floor(0.99), rr.wakeup.quantile_floor(0.999), std::floor(rr.wakeup.max()),
                 cfg.wakeup_spin_us, 1e-9 * static_cast<double>(rr.loop_cpu_ns));
  // The driver's own account (hal.hpp DriverFault, DriverCounters).
  const hal::DriverCounters dc = hal.driver_counters();
  if (hal.driver_faults() != 0 || dc.unmatched || dc.duplicates || dc.refused || dc.resent)
    std::fprintf(stderr,
                 "coman_daemon: HAL %s: state %s, driver faults: %s; %lld samples, %lld half samples "
                 "unmatched, %lld duplicates, %lld refused, %lld commands resent\n",
                 hal.name(), hal::hal_state_name(hal.state()),
                 hal.driver_faults() ? hal::driver_fault_names(hal.driver_faults()).c_str() : "none",
                 static_cast<long long>(dc.samples), static_cast<long long>(dc.unmatched),
                 static_cast<long long>(dc.duplicates), static_cast<long long>(dc.refused),
                 static_cast<long long>(dc.resent));
  // Which checks the rejected messages failed (cpp/daemon/inbound_reject.hpp).
  std::string by_reason;
  for (int i = 1; i < kRejectReasons; ++i)
    if (const long long n = queues.rejected_by[i].load())
      by_reason += std::string(" ") + reject_name(static_cast<Reject>(i)) + "=" + std::to_string(n);
  if (!by_reason.empty()) std::fprintf(stderr, "coman_daemon: rejected by reason:%s\n", by_reason.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  PhaseTimer timer;
  DaemonConfig cfg = load_config(argc, argv);
  const Args args = parse_args(argc, argv, cfg);
  if (args.help) {
    print_help();
    return 0;
  }
  try {
    validate(cfg);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coman_daemon: %s\n", e.what());
    return 2;
  }
  if (args.print_config) {
    std::fputs(to_yaml(cfg).c_str(), stdout);
    return 0;
  }
  timer.mark("config");
  const Inputs in = load_inputs(cfg, args, timer);

  // The HAL's lifecycle (hal.hpp): configured here, activated once the I/O thread runs,
  // deactivated after the loop has ramped to 0 V.
  LcmRobotBridge* robot_bridge = nullptr;
  hal::Hal hal(build_backend(cfg, args, in, robot_bridge), hal_limits(cfg), hal::Hal::Start::Manual);
  if (!hal.configure()) {
    std::fprintf(stderr, "coman_daemon: HAL '%s': configure failed: %s\n", hal.name(), hal.error_text());
    return 2;
  }

  const bool paced = daemon::paced(cfg);
  CpuLatencyRequest cpu_latency;   // held until the daemon exits
  std::string lock_why;
  const bool locked = set_up_realtime(cfg, paced, cpu_latency, lock_why);

  auto queues = std::make_unique<Queues>();
  ControlLoop loop(cfg, in.models, in.gains, hal, *queues);
  loop.set_balance_setpoint(args.setpoint);
  if (!in.trajectory.empty()) loop.set_trajectory(&in.trajectory);
  if (cfg.initial_mode == Mode::Walk && in.trajectory.empty())
    usage_error("--mode walk needs --trajectory FILE");
  IoThread io(cfg, in.models, *queues, robot_bridge);
  if (robot_bridge) robot_bridge->set_command_callback(&IoThread::wake_cb, &io);
  io.set_origin(make_origin(cfg));
  std::fprintf(stderr, "coman_daemon: run id %lld%s (operator, gains and reference messages must carry it)\n",
               static_cast<long long>(io.origin().run_id),
               io.origin().key.empty() ? "" : ", commands HMAC-SHA256 signed");
  pin_helper_threads(cfg, paced);
  try {
    io.start();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coman_daemon: %s\n", e.what());
    return 2;
  }
  if (!hal.activate()) {
    std::fprintf(stderr, "coman_daemon: HAL '%s': activate failed: %s\n", hal.name(), hal.error_text());
    io.stop_and_flush();
    return 1;
  }
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  timer.mark("setup");   // plant, HAL, loop, I/O thread
  const LoopRun run = run_realtime(loop, *queues, cfg, hal, paced, locked, lock_why, in.trajectory, args.walk_start);
  timer.mark("run");
  hal.deactivate();
  io.stop_and_flush();
  timer.mark("flush");
  if (run.refused) return 3;
  print_summary(cfg, run.result, loop, hal, *queues, io, paced);
  if (args.timing) std::fprintf(stderr, "coman_daemon: timing: %s\n", timer.line().c_str());
  return loop.fatal_error() ? 1 : 0;
}
