// The daemon's I/O thread: all LCM traffic and the event log.  It subscribes to the inbound
// channels only, checks and decodes inbound messages (rejecting malformed, wrong-fingerprint,
// wrong-length and non-finite ones, counted), hands valid ones to the loop through the
// inbox, and turns the loop's records into LCM messages.  The log is fed in-process: each
// outbound message is encoded once, published and queued for the log writer, and each
// inbound one is queued as received (event_log.hpp), so the log does not depend on what the
// bus loops back.  Never touched by the real-time thread.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "coman/core/coman_models.hpp"
#include "daemon_config.hpp"
#include "lcm_robot_bridge.hpp"
#include "inbound.hpp"
#include "event_log.hpp"
#include "messages.hpp"

namespace lcm {
class LCM;
class ReceiveBuffer;
}  // namespace lcm

namespace coman::daemon {

class IoThread {
 public:
  // robot: the robot HAL's bridge (non-null with the robot HAL): the I/O thread hands it the
  // robot channels' datagrams and publishes the commands it gives back.
  IoThread(const DaemonConfig& cfg, std::shared_ptr<const ComanModels> models, Queues& q,
           LcmRobotBridge* robot);
  ~IoThread();
  // Throws std::runtime_error when LCM or the log cannot be opened.
  void start();
  // Publishes (and logs) every queued record, then writes out and closes the log.
  void stop_and_flush();

  std::int64_t published() const { return published_.load(); }
  // Messages LCM's publish refused (its send failed): not on the bus, though not the loop's fault.
  std::int64_t publish_failures() const { return publish_failures_.load(); }
  // The log's counters (all zero, state Off, without a log).
  LogCounts log_counts() const { return log_ ? log_->counts() : LogCounts{}; }

  // Wakes the I/O thread to publish what the loop queued (a robot command) now instead of
  // at its next poll timeout.  Real-time safe: one non-blocking write to an eventfd.
  void wake();
  // The run id commands must carry and the optional HMAC key (before start()).
  void set_origin(Origin o) { origin_ = std::move(o); }
  const Origin& origin() const { return origin_; }
  static void wake_cb(void* self) { static_cast<IoThread*>(self)->wake(); }
  // One received datagram (LCM's callback; public so the tests can feed bytes without a bus).
  void on_message(const lcm::ReceiveBuffer* rbuf, const std::string& channel);

 private:
  void run();
  void pin_to_cpu();   // realtime.io_cpu, where the machine has more than one core
  // Publishes what the loop queued, one handler per record type; returns the messages sent.
  int drain();
  int drain_ticks();            // TickRecord: state, FT, command and walk channels
  int drain_status();           // StatusRecord: the status channel
  int drain_acks();             // AckRecord: gains acknowledgements
  int drain_robot_commands();   // the robot bridge's commands: the robot command channel
  void publish_ack(std::int64_t utime, std::int64_t request_seq, bool accepted,
                   const std::string& reason);
  void reject(Reject r) { q_.count_reject(r); }
  // Encodes m once into enc_, publishes it and queues the same bytes for the log.
  // closing: m reports that the log is capped (EventLogWriter::write).
  template <class M>
  void emit(const std::string& channel, const M& m, bool closing = false);

  DaemonConfig cfg_;
  std::shared_ptr<const ComanModels> models_;
  SetpointLimits setpoint_limits_;   // the URDF joint limits, drive order
  Queues& q_;
  LcmRobotBridge* robot_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<EventLogWriter> log_;
  // Unpaced runs (simulated time) wait for the log writer rather than drop events.
  bool log_waits_ = false;
  std::vector<unsigned char> enc_;   // encoding buffer, reused
  std::thread thread_;
  int wake_fd_ = -1;
  Origin origin_;
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> published_{0};
  std::atomic<std::int64_t> publish_failures_{0};
};

}  // namespace coman::daemon
