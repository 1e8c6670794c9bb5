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
    "  --print-config       print the effective configuration and exit\n";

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

}  // namespace

int main(int argc, char** argv) {
  std::string config_path = default_daemon_config_path();
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--config") == 0 && i + 1 < argc) config_path = argv[i + 1];
  DaemonConfig cfg;
  try {
    cfg = load_daemon_config(config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coman_daemon: %s\n", e.what());
    return 2;
  }
  bool print_config = false;
  Vec6 setpoint = Vec6::Zero();
  std::vector<sim::Push> pushes;     // sim HAL only: experiments
  long long noise_seed = -1;         // sim HAL only: seeded sensor noise
  double mass_error = 0.0, com_error = 0.0;   // sim HAL only: plant model != controller model
  Vec6 initial_offset = Vec6::Zero();         // sim HAL only: the trial's initial posture error
  double walk_start = 0.0;                    // s into the trajectory where the walk begins
  long long imperfections_seed = -1;          // sim HAL only: -1 = the file's or 1
  bool imperfections_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) usage_error(a + ": missing value");
      return argv[++i];
    };
    auto number = [&](const std::string& s) {
      char* end = nullptr;
      const double x = std::strtod(s.c_str(), &end);
      if (s.empty() || *end != '\0') usage_error(a + ": expected a number, got '" + s + "'");
      if (!std::isfinite(x)) usage_error(a + ": expected a finite number, got '" + s + "'");
      return x;
    };
    if (a == "--help" || a == "-h") {
      std::fputs(kHelp, stdout);
      std::fputs("plants (--plant, sim.plant):\n", stdout);
      for (const sim::PlantInfo& p : sim::kPlants) std::printf("  %-9s %s\n", p.name, p.description);
      return 0;
    } else if (a == "--config") {
      ++i;
    } else if (a == "--hal") {
      cfg.hal = val();
    } else if (a == "--plant") {
      cfg.plant = val();
    } else if (a == "--realtime") {
      const std::string v = val();
      if (v != "on" && v != "off") usage_error("--realtime: expected on or off, got '" + v + "'");
      cfg.realtime = v == "on";
    } else if (a == "--rate") {
      cfg.rate_hz = number(val());
    } else if (a == "--controller") {
      cfg.controller = val();
    } else if (a == "--gains") {
      cfg.gains = val();
    } else if (a == "--feedforward") {
      cfg.feedforward = val();
    } else if (a == "--mode") {
      cfg.initial_mode = val();
    } else if (a == "--setpoint") {
      std::stringstream ss(val());
      std::string item;
      int n = 0;
      while (std::getline(ss, item, ',')) {
        if (n >= 6) usage_error("--setpoint: expected 6 comma-separated angles");
        char* end = nullptr;
        const double x = std::strtod(item.c_str(), &end);
        if (item.empty() || *end != '\0' || !std::isfinite(x))
          usage_error("--setpoint: " + std::string(kDriveNames[n]) + ": expected a finite angle in rad, got '" +
                      item + "'");
        setpoint[n++] = x;
      }
      if (n != 6) usage_error("--setpoint: expected 6 comma-separated angles (LA LK LH RH RK RA)");
    } else if (a == "--duration") {
      cfg.duration = number(val());
    } else if (a == "--push") {
      // MAG,START,DURATION[,DIR_X,DIR_Z]: N, s, s; world direction (default +x, a rear push)
      std::stringstream ss(val());
      std::vector<double> f;
      for (std::string item; std::getline(ss, item, ',');) f.push_back(number(item));
      if (f.size() != 3 && f.size() != 5) usage_error("--push: expected MAG,START,DURATION[,DIR_X,DIR_Z]");
      sim::Push p;
      p.magnitude = f[0];
      p.start = f[1];
      p.duration = f[2];
      if (f.size() == 5) p.direction = Vec2(f[3], f[4]);
      pushes.push_back(p);
    } else if (a == "--sensor-noise") {
      const double seed = number(val());
      if (!(seed >= 0.0 && seed <= 9007199254740992.0 && seed == std::floor(seed)))
        usage_error("--sensor-noise: expected an integer seed >= 0");
      noise_seed = static_cast<long long>(seed);
    } else if (a == "--initial-offset") {
      std::stringstream ss(val());
      int n = 0;
      for (std::string item; std::getline(ss, item, ',');) {
        if (n >= 6) usage_error("--initial-offset: expected 6 comma-separated angles (LA LK LH RH RK RA)");
        const double x = number(item);
        if (!(std::abs(x) <= 0.05)) usage_error("--initial-offset: each angle must be within [-0.05, 0.05] rad");
        initial_offset[n++] = x;
      }
      if (n != 6) usage_error("--initial-offset: expected 6 comma-separated angles (LA LK LH RH RK RA)");
    } else if (a == "--walk-start") {
      walk_start = number(val());
      if (!(walk_start >= 0.0 && walk_start <= 1.0)) usage_error("--walk-start: expected seconds in [0, 1]");
    } else if (a == "--plant-model-error") {
      std::stringstream ss(val());
      std::vector<double> f;
      for (std::string item; std::getline(ss, item, ',');) f.push_back(number(item));
      if (f.size() != 2) usage_error("--plant-model-error: expected MASS_FRACTION,COM_OFFSET_M");
      if (!(std::abs(f[0]) <= 0.5)) usage_error("--plant-model-error: mass fraction must be within [-0.5, 0.5]");
      if (!(std::abs(f[1]) <= 0.05)) usage_error("--plant-model-error: CoM offset must be within [-0.05, 0.05] m");
      mass_error = f[0];
      com_error = f[1];
    } else if (a == "--imperfections") {
      cfg.imperfections = val();
      imperfections_given = true;
    } else if (a == "--imperfections-seed") {
      const double seed = number(val());
      if (!(seed >= 0.0 && seed <= 9007199254740992.0 && seed == std::floor(seed)))
        usage_error("--imperfections-seed: expected an integer seed >= 0");
      imperfections_seed = static_cast<long long>(seed);
    } else if (a == "--trajectory") {
      cfg.trajectory = val();
    } else if (a == "--switch-on") {
      cfg.switch_on = val();
    } else if (a == "--cop-feedback") {
      cfg.cop_feedback = val();
    } else if (a == "--bumpless") {
      const std::string v = val();
      if (v != "on" && v != "off") usage_error("--bumpless: expected on or off, got '" + v + "'");
      cfg.bumpless_transfer = v == "on";
    } else if (a == "--no-cop-feedback") {
      cfg.cop_feedback = "off";
    } else if (a == "--log") {
      cfg.log_path = val();
    } else if (a == "--log-max-bytes") {
      cfg.log_max_bytes = number(val());
    } else if (a == "--lcm-url") {
      cfg.lcm_url = val();
    } else if (a == "--run-id") {
      const double id = number(val());
      if (!(id >= 1 && id <= 9.007199254740992e15 && id == std::floor(id)))
        usage_error("--run-id: expected a whole number from 1 to 2^53");
      cfg.run_id = static_cast<std::int64_t>(id);
    } else if (a == "--auth-key-file") {
      cfg.auth_key_file = val();
    } else if (a == "--lockstep") {
      cfg.lockstep = true;
    } else if (a == "--require-rt") {
      cfg.require_rt = true;
    } else if (a == "--print-config") {
      print_config = true;
    } else {
      usage_error("unknown option '" + a + "'");
    }
  }
  try {
    validate(cfg);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coman_daemon: %s\n", e.what());
    return 2;
  }
  if (print_config) {
    std::fputs(to_yaml(cfg).c_str(), stdout);
    return 0;
  }

  std::shared_ptr<const ComanModels> models;
  GainSet gains;
  Trajectory trajectory;
  try {
    models = load_coman_models(cfg.robot_config);
    gains = load_gains(cfg.gains);
    const std::string out_of_bounds = check_gain_bounds(gains, cfg);
    if (!out_of_bounds.empty()) throw std::runtime_error(cfg.gains + ": " + out_of_bounds);
    if (!cfg.trajectory.empty())
      trajectory = Trajectory::load(cfg.trajectory, models->lss.rigid.lower, models->lss.rigid.upper);   // drive order
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coman_daemon: %s\n", e.what());
    return 2;
  }
  check_setpoint(setpoint, *models);

  // The HAL.
  std::unique_ptr<hal::Backend> backend;
  LcmRobotBridge* robot_bridge = nullptr;   // the robot HAL: its datagrams and commands go through the I/O thread
  const bool robot = cfg.hal == HalKind::Robot;
  try {
    if (robot) {
      auto rb = std::make_unique<LcmRobotBridge>(cfg);
      robot_bridge = rb.get();
      backend = std::move(rb);
    } else {
      sim::PlantOptions po;
      po.io_period = 1.0 / cfg.rate_hz;
      if (noise_seed >= 0) {
        po.sensors.noise = true;
        po.sensors.seed = static_cast<std::uint64_t>(noise_seed);
      }
      // The plant differs from the controller's model by its imperfections (docs/sim.md);
      // --plant-model-error adds its systematic mass and CoM errors to them.
      po.imperfections = load_imperfections(cfg.imperfections, imperfections_seed);
      if (mass_error != 0.0 || com_error != 0.0) {
        po.imperfections.mass_bias = mass_error;
        po.imperfections.com_bias = com_error;
      }
      auto plant = sim::make_plant(cfg.plant.name(), models, po);
      sim::InitialState s0;
      s0.phase = cfg.initial_phase;
      // Walking from the command line: the simulated robot starts at rest in the
      // trajectory's first posture (the robot itself would be brought there in hold).
      if (cfg.initial_mode == Mode::Walk && !trajectory.empty()) s0.q = trajectory.at(walk_start).ref.q;
      s0.q += initial_offset;
      plant->reset(s0);
      for (const auto& p : pushes) plant->add_push(p);
      backend = std::make_unique<hal::SimBackend>(std::move(plant));
    }
    if (robot && (!pushes.empty() || noise_seed >= 0 || mass_error != 0.0 || com_error != 0.0 ||
                  initial_offset != Vec6::Zero() || imperfections_given || imperfections_seed >= 0))
      usage_error("--push, --sensor-noise, --initial-offset, --plant-model-error and --imperfections need the sim HAL");
    if (cfg.hal == HalKind::Idle) backend = std::make_unique<hal::IdleBackend>(std::move(backend));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coman_daemon: HAL '%s': %s\n", cfg.hal.name(), e.what());
    return 2;
  }
  // The HAL's lifecycle (hal.hpp): configured here, activated once the I/O thread runs,
  // deactivated after the loop has ramped to 0 V.
  hal::Hal hal(std::move(backend), hal_limits(cfg), hal::Hal::Start::Manual);
  if (!hal.configure()) {
    std::fprintf(stderr, "coman_daemon: HAL '%s': configure failed: %s\n", hal.name(), hal.error_text());
    return 2;
  }

  // Real time: memory locking now, scheduling on the loop thread.
  const bool paced = daemon::paced(cfg);
  std::string why;
  const bool locked = lock_memory(why);
  CpuLatencyRequest cpu_latency;   // held until the daemon exits
  std::string latency_why;
  if (paced && cfg.max_cpu_latency_us >= 0 && !cpu_latency.hold(cfg.max_cpu_latency_us, latency_why))
    std::fprintf(stderr, "coman_daemon: warning: realtime.max_cpu_latency_us: %s (idle cores may wake late)\n",
                 latency_why.c_str());

  auto queues = std::make_unique<Queues>();
  ControlLoop loop(cfg, models, gains, hal, *queues);
  loop.set_balance_setpoint(setpoint);
  if (!trajectory.empty()) loop.set_trajectory(&trajectory);
  if (cfg.initial_mode == Mode::Walk && trajectory.empty())
    usage_error("--mode walk needs --trajectory FILE");
  IoThread io(cfg, models, *queues, robot_bridge);
  if (robot_bridge) robot_bridge->set_command_callback(&IoThread::wake_cb, &io);
  // Commands only from where they belong: this run's id, and the key's HMAC when configured.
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
  io.set_origin(origin);
  std::fprintf(stderr, "coman_daemon: run id %lld%s (operator, gains and reference messages must carry it)\n",
               static_cast<long long>(origin.run_id), origin.key.empty() ? "" : ", commands HMAC-SHA256 signed");
  // Paced: every thread but the loop's (the I/O thread, the log writer) starts on
  // realtime.io_cpu, inheriting this thread's affinity; the loop thread moves itself to
  // realtime.cpu (setup_thread).  Unpaced runs keep both cores for both.
  if (paced && cfg.io_cpu >= 0 && cfg.io_cpu < static_cast<int>(std::thread::hardware_concurrency())) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cfg.io_cpu, &set);
    pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  }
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

  std::atomic<int> rt_status{0};   // 0 ok, 3 refused
  RunResult rr;
  std::thread rt([&] {
    if (paced) {
      const RtSetup r = setup_thread(cfg.rt_priority, cfg.rt_cpu);
      std::string problems = r.problems + (locked ? "" : why + "\n");
      if (!r.complete() || !locked) {
        if (cfg.require_rt) {
          std::fprintf(stderr, "coman_daemon: --require-rt: real-time set-up failed:\n%s", problems.c_str());
          rt_status = 3;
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
    const Pacing pacing = !robot ? Pacing::Own : cfg.lockstep ? Pacing::Lockstep
                                             : cfg.pacing == RobotPacing::Frames ? Pacing::Frames : Pacing::Own;
    rr = run_loop(loop, *queues, cfg, paced, g_stop, pacing == Pacing::Own ? nullptr : &hal, pacing);
  });
  rt.join();
  hal.deactivate();
  io.stop_and_flush();
  if (rt_status == 3) return 3;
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
  // The run summary: what was controlled, and how complete its record is (docs/daemon.md).
  const LogCounts lc = io.log_counts();
  const std::string log_summary =
      cfg.log_path.empty()
          ? std::string("no log")
          : "log " + cfg.log_path + ": " + std::to_string(lc.events) + " events, " + std::to_string(lc.bytes) +
                " bytes written, " + std::to_string(lc.dropped) + " events dropped (log ring full), " +
                std::to_string(lc.unwritten) + " not written (cap or write failure)";
  std::fprintf(stderr,
               "coman_daemon: stopped after %lld ticks (%s HAL, %s), %lld deadline misses, "
               "%lld messages rejected, %lld records dropped, %lld published; %s; "
               "%lld phase switches (largest voltage jump %.3f V, %lld switching-condition "
               "violations)\n",
               static_cast<long long>(rr.ticks), hal.name(), paced ? "paced" : "unpaced",
               static_cast<long long>(rr.misses), static_cast<long long>(queues->rejected.load()),
               static_cast<long long>(queues->dropped_records.load()),
               static_cast<long long>(io.published()), log_summary.c_str(),
               static_cast<long long>(loop.switch_count()), loop.max_switch_jump(),
               static_cast<long long>(loop.switch_violations()));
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
    if (const long long n = queues->rejected_by[i].load())
      by_reason += std::string(" ") + reject_name(static_cast<Reject>(i)) + "=" + std::to_string(n);
  if (!by_reason.empty()) std::fprintf(stderr, "coman_daemon: rejected by reason:%s\n", by_reason.c_str());
  return loop.fatal_error() ? 1 : 0;
}
