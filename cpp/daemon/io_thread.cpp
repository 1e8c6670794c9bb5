#include "io_thread.hpp"

#include <cctype>
#include <chrono>
#include <cmath>
#include <cstring>
#include <lcm/lcm-cpp.hpp>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <cstdio>
#include <stdexcept>

#include "coman/controller_status_t.hpp"
#include "coman/force_torque_t.hpp"
#include "coman/gains_ack_t.hpp"
#include "coman/gains_update_t.hpp"
#include "coman/joint_reference_t.hpp"
#include "coman/joint_state_t.hpp"
#include "coman/operator_command_t.hpp"
#include "coman/voltage_command_t.hpp"
#include "coman/walk_state_t.hpp"

namespace coman::daemon {

// The loop's enums are the wire values (messages.hpp): keep them equal to the LCM constants.
static_assert(operator_command_t::CMD_HEARTBEAT == static_cast<int>(kCmdHeartbeat) && operator_command_t::CMD_SET_MODE == static_cast<int>(kCmdSetMode) &&
              operator_command_t::CMD_SET_SETPOINT == static_cast<int>(kCmdSetSetpoint) &&
              operator_command_t::CMD_SET_CONTROLLER == static_cast<int>(kCmdSetController) &&
              operator_command_t::CMD_ESTOP == static_cast<int>(kCmdEstop) && operator_command_t::CMD_RESET == static_cast<int>(kCmdReset));
static_assert(operator_command_t::MODE_IDLE == static_cast<int>(Mode::Idle) &&
              operator_command_t::MODE_HOLD == static_cast<int>(Mode::Hold) &&
              operator_command_t::MODE_BALANCE == static_cast<int>(Mode::Balance) &&
              operator_command_t::MODE_WALK == static_cast<int>(Mode::Walk) &&
              operator_command_t::MODE_SAFE == static_cast<int>(Mode::Safe) &&
              operator_command_t::MODE_ESTOP == static_cast<int>(Mode::Estop) &&
              operator_command_t::MODE_DAMP == static_cast<int>(Mode::Damp));
static_assert(controller_status_t::FAULT_SENSOR_NONFINITE == static_cast<int>(kFaultSensorNonFinite) &&
              controller_status_t::FAULT_SENSOR_STALE == static_cast<int>(kFaultSensorStale) &&
              controller_status_t::FAULT_JOINT_LIMIT == static_cast<int>(kFaultJointLimit) &&
              controller_status_t::FAULT_WATCHDOG == static_cast<int>(kFaultWatchdog) &&
              controller_status_t::FAULT_ESTOP == static_cast<int>(kFaultEstop) &&
              controller_status_t::FAULT_HAL_WRITE == static_cast<int>(kFaultHalWrite) &&
              controller_status_t::FAULT_CONTROLLER == static_cast<int>(kFaultController) &&
              controller_status_t::FAULT_FALL == static_cast<int>(kFaultFall) &&
              controller_status_t::FAULT_SWITCH_CONDITION == static_cast<int>(kFaultSwitchCondition) &&
              controller_status_t::FAULT_JOINT_BEYOND_LIMIT == static_cast<int>(kFaultJointBeyondLimit) &&
              controller_status_t::FAULT_SENSOR_JUMP == static_cast<int>(kFaultSensorJump) &&
              controller_status_t::FAULT_FT_RANGE == static_cast<int>(kFaultFtRange) &&
              controller_status_t::FAULT_PLANT == static_cast<int>(kFaultPlant) &&
              controller_status_t::FAULT_DRIVER == static_cast<int>(kFaultDriver));
static_assert(controller_status_t::HAL_ACTIVE == static_cast<int>(hal::HalState::Active) &&
              controller_status_t::HAL_ERROR == static_cast<int>(hal::HalState::Error) &&
              controller_status_t::DRIVER_JOINT_NAMES == static_cast<int>(hal::kDriverJointNames) &&
              controller_status_t::DRIVER_SEQ_BACKWARDS == static_cast<int>(hal::kDriverSeqBackwards) &&
              controller_status_t::DRIVER_ROBOT_SILENT == static_cast<int>(hal::kDriverRobotSilent) &&
              controller_status_t::DRIVER_LIFECYCLE == static_cast<int>(hal::kDriverLifecycle) &&
              controller_status_t::DRIVER_ERROR == static_cast<int>(hal::kDriverError) && hal::kDriverFaultBits == 5,
              "controller_status_t DRIVER_* must equal hal::DriverFault");
static_assert(controller_status_t::REJECT_TRUNCATED == static_cast<int>(Reject::kTruncated) &&
              controller_status_t::REJECT_BAD_LENGTH == static_cast<int>(Reject::kBadLength) &&
              controller_status_t::REJECT_INBOX_FULL == static_cast<int>(Reject::kInboxFull) &&
              controller_status_t::REJECT_WRONG_RUN == static_cast<int>(Reject::kWrongRun) &&
              controller_status_t::REJECT_BAD_MAC == static_cast<int>(Reject::kBadMac) &&
              static_cast<int>(Reject::kBadMac) + 1 == kRejectReasons,
              "controller_status_t REJECT_* must equal the Reject reasons");
static_assert(controller_status_t::LOG_OFF == static_cast<int>(LogState::Off) &&
              controller_status_t::LOG_WRITING == static_cast<int>(LogState::Writing) &&
              controller_status_t::LOG_CAPPED == static_cast<int>(LogState::Capped) &&
              controller_status_t::LOG_FAILED == static_cast<int>(LogState::Failed));

namespace {

// Inbound messages handled between two drains of the loop's records.
constexpr int kMaxInboundPerDrain = 256;

}  // namespace

IoThread::IoThread(const DaemonConfig& cfg, std::shared_ptr<const ComanModels> models, Queues& q,
                   LcmRobotBridge* robot)
    : cfg_(cfg), models_(std::move(models)), q_(q), robot_(robot) {
  // Joint limits in drive order: the LSS model's order is the drive order.
  setpoint_limits_.lower = models_->lss.rigid.lower;
  setpoint_limits_.upper = models_->lss.rigid.upper;
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);   // -1: the poll timeout alone paces
}

IoThread::~IoThread() {
  if (thread_.joinable()) stop_and_flush();
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

namespace {
// The ring between the I/O thread and the log writer.  A run in hold logs 866 bytes a tick
// (`coman_daemon --lcm-url memq:// --duration 10 --mode hold --log F` prints the bytes), so
// at 1 kHz 16 MiB rides out a disk stalled for about 19 s before an event is dropped (and
// counted); it is allocated once, at start.
constexpr std::size_t kLogRingBytes = 16u << 20;

std::int64_t wall_utime() {   // the clock LCM stamps received messages with
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch()).count();
}
}  // namespace

void IoThread::start() {
  lcm_ = std::make_unique<lcm::LCM>(cfg_.lcm_url);
  if (!lcm_->good()) throw std::runtime_error("lcm.url: cannot open LCM with '" + cfg_.lcm_url + "'");
  if (!cfg_.log_path.empty()) {
    log_ = std::make_unique<EventLogWriter>(cfg_.log_path, static_cast<std::int64_t>(cfg_.log_max_bytes),
                                            kLogRingBytes);
    log_->open();
    // Paced as main.cpp decides (robot HAL, not in lockstep, or --realtime on): never wait for
    // the disk.  Unpaced, simulated time waits for the I/O thread anyway: wait for the writer too.
    log_waits_ = !paced(cfg_);
  }
  // Only the inbound channels: the log is written from the daemon's own records, and the
  // daemon's ~4 kHz of outbound traffic would only be decoded for nothing (docs/daemon.md).
  const Channels& c = cfg_.channels;
  std::string pattern;
  for (const std::string* ch : {&c.op, &c.reference, &c.gains, &c.robot_sensors, &c.robot_ft}) {
    if (!pattern.empty()) pattern += "|";
    for (char x : *ch) {   // a literal channel name inside the regex
      if (!std::isalnum(static_cast<unsigned char>(x)) && x != '_') pattern += '\\';
      pattern += x;
    }
  }
  pattern = "(" + pattern + ")";   // LCM anchors the whole pattern
  lcm_->subscribeFunction(pattern, +[](const lcm::ReceiveBuffer* rb, const std::string& ch, IoThread* self) {
    self->on_message(rb, ch);
  }, this);
  thread_ = std::thread([this] { run(); });
}

template <class M>
void IoThread::emit(const std::string& channel, const M& m, bool closing) {
  const int n = m.getEncodedSize();
  if (enc_.size() < static_cast<std::size_t>(n)) enc_.resize(static_cast<std::size_t>(n));
  m.encode(enc_.data(), 0, n);
  if (lcm_->publish(channel, enc_.data(), static_cast<unsigned int>(n)) == 0)
    published_.fetch_add(1, std::memory_order_relaxed);
  else
    publish_failures_.fetch_add(1, std::memory_order_relaxed);   // the transport refused it
  if (log_) log_->write(wall_utime(), channel, enc_.data(), static_cast<std::size_t>(n), log_waits_, closing);
}

void IoThread::on_message(const lcm::ReceiveBuffer* rb, const std::string& ch) {
  // Inbound: logged as received, whatever the checks below make of it.
  if (log_) log_->write(rb->recv_utime, ch, rb->data, rb->data_size, log_waits_);
  // Decoding and every check live in inbound.cpp (pure functions, never throwing); here
  // only the routing, the reject counts and the gains acknowledgement.
  const Channels& c = cfg_.channels;
  const void* data = rb->data;
  const std::size_t size = rb->data_size;
  InboundMsg in;
  if (ch == c.op || ch == c.reference) {
    // Commands only from this run (and, with a key, only signed: with_origin).
    const Verdict v = with_origin(ch == c.op ? decode_operator(data, size, setpoint_limits_, in)
                                             : decode_reference(data, size, setpoint_limits_, in), data, size, origin_);
    if (!v.ok()) return reject(v.reason);
    if (!q_.inbox.push(in)) reject(Reject::kInboxFull);
  } else if (ch == c.gains) {
    const Verdict v = with_origin(decode_gains(data, size, in), data, size, origin_);
    if (!v.ok()) {
      reject(v.reason);
      // A refused request is answered, unless it was not this run's (its sender may be
      // talking to another daemon on the same bus).
      if (v.decoded && v.reason != Reject::kWrongRun && v.reason != Reject::kBadMac)
        publish_ack(in.utime, in.seq, false, v.why);
      return;
    }
    if (!q_.inbox.push(in)) publish_ack(in.utime, in.seq, false, "daemon inbox full, try again");
  } else if (robot_ && robot_->handles(ch)) {
    // The robot protocol is the bridge's (decoding, seq, names, calibration); non-finite
    // values are caught by the Hal wrapper's frame checks.
    const Verdict v = robot_->on_message(ch, data, size);
    if (!v.ok()) return reject(v.reason);
  }
}

void IoThread::publish_ack(std::int64_t utime, std::int64_t request_seq, bool accepted,
                           const std::string& reason) {
  gains_ack_t m;
  m.utime = utime;
  m.request_seq = request_seq;
  m.accepted = accepted;
  m.reason = reason;
  emit(cfg_.channels.gains_ack, m);
}

namespace {

// The outbound messages' per-drive vectors, sized once and refilled for each record.
joint_state_t joint_state_buffer() {
  joint_state_t js;
  js.num_joints = 6;
  js.joint_name.assign(kDriveNames, kDriveNames + kNumDrives);
  js.q.resize(6);
  js.qdot.resize(6);
  js.theta.resize(6);
  js.theta_dot.resize(6);
  js.tau.resize(6);
  return js;
}

voltage_command_t voltage_command_buffer() {
  voltage_command_t vc;
  vc.num_drives = 6;
  vc.volts.resize(6);
  vc.saturated.resize(6);
  vc.slew_limited.resize(6);
  return vc;
}

void fill_joint_state(const TickRecord& t, joint_state_t& js) {
  js.utime = t.utime;
  js.seq = t.seq;
  for (int i = 0; i < 6; ++i) {
    js.q[i] = t.frame.q[i];
    js.qdot[i] = t.frame.qdot[i];
    js.theta[i] = t.frame.theta[i];
    js.theta_dot[i] = t.frame.theta_dot[i];
    js.tau[i] = t.frame.tau[i];
  }
}

force_torque_t force_torque_of(const TickRecord& t) {
  force_torque_t ft;
  ft.utime = t.utime;
  ft.seq = t.seq;
  for (int i = 0; i < 6; ++i) {
    ft.left[i] = t.frame.ft_left[i];
    ft.right[i] = t.frame.ft_right[i];
  }
  return ft;
}

void fill_voltage_command(const TickRecord& t, voltage_command_t& vc) {
  vc.utime = t.utime;
  vc.seq = t.seq;
  vc.sensor_seq = t.frame.seq;
  for (int i = 0; i < 6; ++i) {
    vc.volts[i] = t.volts[i];
    vc.saturated[i] = (t.saturated >> i) & 1u;
    vc.slew_limited[i] = (t.slew_limited >> i) & 1u;
  }
  vc.mode = t.mode;
}

walk_state_t walk_state_of(const TickRecord& t) {
  walk_state_t ws;
  ws.utime = t.utime;
  ws.seq = t.seq;
  ws.phase = t.phase;
  ws.mode = t.mode;
  for (int i = 0; i < 6; ++i) {
    ws.q_d[i] = t.q_d[i];
    ws.qd_d[i] = t.qd_d[i];
  }
  ws.com_x_d = t.com_x_d;
  ws.com_x = t.com_x;
  ws.com_z = t.com_z;
  ws.cop_x = t.cop_x;
  ws.cop_valid = t.cop_valid;
  ws.support_sole_x = t.support_sole_x;
  ws.switching_margin = t.margin;
  ws.volts_jump = t.jump;
  return ws;
}

// The loop's status record with the I/O side's counters (rejects by reason, the record's
// and the log's completeness as of this message: the loop does not see the log).
controller_status_t status_of(const StatusRecord& s, std::int64_t run_id, const Queues& q, const LogCounts& lc) {
  controller_status_t m;
  m.utime = s.utime;
  m.seq = s.seq;
  m.run_id = run_id;
  m.phase = s.phase;
  m.controller = s.controller;
  m.mode = s.mode;
  m.tracking = s.tracking;
  m.cop_x = s.cop_x;
  m.cop_valid = s.cop_valid;
  m.switching_margin = s.switching_margin;
  m.switch_count = s.switch_count;
  m.last_switch_voltage_jump = s.last_switch_voltage_jump;
  m.period_p50_us = s.period_p50_us;
  m.period_p99_us = s.period_p99_us;
  m.period_max_us = s.period_max_us;
  m.jitter_p99_us = s.jitter_p99_us;
  m.compute_p50_us = s.compute_p50_us;
  m.compute_p99_us = s.compute_p99_us;
  m.compute_max_us = s.compute_max_us;
  m.deadline_misses = s.deadline_misses;
  m.ticks = s.ticks;
  m.fault_flags = s.fault_flags;
  m.rejected_messages = s.rejected_messages;
  m.num_reject_reasons = static_cast<std::int8_t>(kRejectReasons);   // index 0 (none) stays 0
  m.rejected_by.resize(kRejectReasons);
  for (int i = 0; i < kRejectReasons; ++i) m.rejected_by[i] = q.rejected_by[i].load(std::memory_order_relaxed);
  m.sensor_gaps = s.sensor_gaps;
  m.saturated_mask = static_cast<int8_t>(s.saturated_mask);
  m.hal_state = static_cast<int8_t>(s.hal_state);
  m.driver_faults = static_cast<std::int32_t>(s.driver_faults);
  m.dropped_records = q.dropped_records.load(std::memory_order_relaxed);
  m.log_state = static_cast<int8_t>(lc.state);
  m.log_events = lc.events;
  m.log_bytes = lc.bytes;
  m.log_events_dropped = lc.dropped;
  m.log_events_unwritten = lc.unwritten;
  return m;
}

// A robot command on the robot's channel: the voltages and the frame they answer (the
// per-drive flags and the mode of the same command are published on the command channel).
voltage_command_t robot_command_of(const hal::RobotCommand& rc) {
  voltage_command_t m;
  m.utime = std::chrono::duration_cast<std::chrono::microseconds>(
                std::chrono::steady_clock::now().time_since_epoch()).count();
  m.seq = rc.seq;
  m.sensor_seq = rc.sensor_seq;
  m.num_drives = 6;
  m.volts.assign(rc.volts.data(), rc.volts.data() + 6);
  m.saturated.assign(6, false);
  m.slew_limited.assign(6, false);
  m.mode = 0;
  return m;
}

}  // namespace

// Each tick record: the state, FT, command and walk channels.
int IoThread::drain_ticks() {
  int n = 0;
  const Channels& c = cfg_.channels;
  TickRecord t;
  joint_state_t js = joint_state_buffer();
  voltage_command_t vc = voltage_command_buffer();
  while (q_.ticks.pop(t)) {
    fill_joint_state(t, js);
    emit(c.state, js);
    emit(c.ft, force_torque_of(t));
    fill_voltage_command(t, vc);
    emit(c.command, vc);
    emit(c.walk, walk_state_of(t));
    n += 4;
  }
  return n;
}

int IoThread::drain_status() {
  int n = 0;
  StatusRecord s;
  while (q_.status.pop(s)) {
    const LogCounts lc = log_counts();
    emit(cfg_.channels.status, status_of(s, origin_.run_id, q_, lc), lc.state == LogState::Capped);   // a capped log ends with this status
    ++n;
  }
  return n;
}

int IoThread::drain_acks() {
  int n = 0;
  AckRecord a;
  while (q_.acks.pop(a)) {
    publish_ack(a.utime, a.request_seq, a.accepted, a.reason);
    ++n;
  }
  return n;
}

int IoThread::drain_robot_commands() {
  int n = 0;
  hal::RobotCommand rc;
  while (robot_ && robot_->pop_command(rc)) {
    emit(cfg_.channels.robot_command, robot_command_of(rc));
    ++n;
  }
  return n;
}

int IoThread::drain() { return drain_ticks() + drain_status() + drain_acks() + drain_robot_commands(); }

void IoThread::wake() {
  // The loop's thread, after queueing a robot command: one 8-byte write, never blocking.
  const std::uint64_t one = 1;
  if (wake_fd_ >= 0) {
    const ssize_t n = ::write(wake_fd_, &one, sizeof one);
    (void)n;   // EAGAIN: the counter is already non-zero, the I/O thread is being woken
  }
}

void IoThread::pin_to_cpu() {
  const int cpu = cfg_.io_cpu;
  const int ncpu = static_cast<int>(std::thread::hardware_concurrency());
  if (cpu < 0 || ncpu < 2 || cpu >= ncpu) return;   // one core: nothing to keep apart
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  const int e = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  if (e != 0) std::fprintf(stderr, "coman_daemon: I/O thread affinity to CPU %d: %s\n", cpu, std::strerror(e));
}

void IoThread::run() {
  pin_to_cpu();
  // Event-driven: sleep until a datagram arrives or the loop has queued a robot command
  // (wake()), at most 1 ms (the sim HAL's records are drained at least that often).
  pollfd fds[2] = {{lcm_->getFileno(), POLLIN, 0}, {wake_fd_, POLLIN, 0}};
  const bool pollable = fds[0].fd >= 0;
  while (!stop_.load(std::memory_order_acquire)) {
    bool inbound = false;
    if (pollable) {
      fds[0].revents = fds[1].revents = 0;
      const int r = ::poll(fds, wake_fd_ >= 0 ? 2 : 1, 1);
      inbound = r > 0 && (fds[0].revents & POLLIN);
      if (r > 0 && (fds[1].revents & POLLIN)) {
        std::uint64_t n = 0;
        const ssize_t k = ::read(wake_fd_, &n, sizeof n);
        (void)k;
      }
    } else {
      inbound = lcm_->handleTimeout(1) > 0;
    }
    // Handle what is pending, but a bounded number, so that a flood of inbound messages
    // cannot keep the loop's records from being published (and the tick queue from filling).
    if (inbound)
      for (int k = 0; k < kMaxInboundPerDrain && lcm_->handleTimeout(0) > 0; ++k) {
      }
    drain();
  }
}

void IoThread::stop_and_flush() {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  // The loop has stopped: publish and log everything it queued, waiting for the log
  // writer if need be (nothing is real-time any more), then write out the log.
  log_waits_ = true;
  while (drain() > 0) {
  }
  if (log_) log_->close();
}

}  // namespace coman::daemon
