// The daemon's I/O thread: all LCM traffic and the event log.  It subscribes to every
// channel (so the log holds every channel on the bus, the daemon's own included), checks
// and decodes inbound messages (rejecting malformed, wrong-fingerprint, wrong-length and
// non-finite ones, counted), hands valid ones to the loop through the inbox, and turns
// the loop's records into LCM messages.  Never touched by the real-time thread.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "coman/core/coman_models.hpp"
#include "coman/hal/robot_backend.hpp"
#include "daemon_config.hpp"
#include "inbound.hpp"
#include "messages.hpp"

namespace lcm {
class LCM;
class LogFile;
class ReceiveBuffer;
}  // namespace lcm

namespace coman::daemon {

class IoThread {
 public:
  // robot_sensors / robot_commands: non-null with the robot HAL.
  IoThread(const DaemonConfig& cfg, std::shared_ptr<const ComanModels> models, Queues& q,
           hal::SensorMailbox* robot_sensors, hal::CommandQueue* robot_commands);
  ~IoThread();
  // Throws std::runtime_error when LCM or the log cannot be opened.
  void start();
  // Drains every queued record, waits for the bus to go quiet, closes the log.
  void stop_and_flush();

  std::int64_t published() const { return published_.load(); }
  std::int64_t logged() const { return logged_.load(); }

  // One received datagram (LCM's callback; public so the tests can feed bytes without a bus).
  void on_message(const lcm::ReceiveBuffer* rbuf, const std::string& channel);

 private:
  void run();
  int drain();
  void publish_ack(std::int64_t utime, std::int64_t request_seq, bool accepted,
                   const std::string& reason);
  void reject(Reject r) { q_.count_reject(r); }

  DaemonConfig cfg_;
  std::shared_ptr<const ComanModels> models_;
  SetpointLimits setpoint_limits_;   // the URDF joint limits, drive order
  Queues& q_;
  hal::SensorMailbox* robot_sensors_;
  hal::CommandQueue* robot_commands_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<lcm::LogFile> log_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> published_{0}, logged_{0};
  std::int64_t log_events_ = 0;
  SensorFrame robot_frame_;
  bool robot_have_state_ = false;
  std::int64_t robot_ft_seq_ = -1;
};

}  // namespace coman::daemon
