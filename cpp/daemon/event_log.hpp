// The daemon's LCM event log (docs/daemon.md, "LCM and logging"): the I/O thread hands
// every event (what it publishes, encoded once, and what it receives) to a dedicated writer
// thread through a bounded lock-free ring, so a slow or stalled disk never holds up
// publishing or the control loop.  What cannot be queued or written is counted, never
// silently lost.  The file is written with LCM's own event-log writer (lcm_eventlog_*), so
// lcm-logplayer, lcm.EventLog and coman's reader read it.
//
// Size cap: once the next event would take the file past max_bytes less a small reserve,
// logging stops for the rest of the run (one message on stderr naming the file and the
// cap); control goes on and the events not written are counted.  The reserve takes one
// last event marked `closing` (the daemon's next status, which says CAPPED), so that a
// capped log says so itself instead of passing for a short run.  A write error (disk full)
// stops logging the same way, without the closing event.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "log_ring.hpp"

struct _lcm_eventlog_t;

namespace coman::daemon {

// Values are controller_status_t LOG_*.
enum class LogState : std::int8_t { Off = 0, Writing = 1, Capped = 2, Failed = 3 };

struct LogCounts {
  LogState state = LogState::Off;
  std::int64_t events = 0;      // written to the file
  std::int64_t bytes = 0;       // file size: LCM's 28-byte event header + channel + data each
  std::int64_t dropped = 0;     // refused by the full ring (the writer fell behind)
  std::int64_t unwritten = 0;   // not written after the cap or a write error
};

class EventLogWriter {
 public:
  // ring_bytes: the ring between the I/O thread and the writer (allocated here, once).
  EventLogWriter(std::string path, std::int64_t max_bytes, std::size_t ring_bytes);
  ~EventLogWriter();
  EventLogWriter(const EventLogWriter&) = delete;
  EventLogWriter& operator=(const EventLogWriter&) = delete;

  // Creates the file and starts the writer thread; throws std::runtime_error naming log.path.
  void open();
  // Producer side, one thread only.  wait = true: when the ring is full, wait for room
  // (unpaced runs, whose simulated time does not run away) instead of dropping the event.
  // closing: the event reports the cap (a status encoded after counts() said Capped): it may
  // be the capped log's last one (see above).
  void write(std::int64_t utime, const std::string& channel, const void* data, std::size_t n, bool wait,
             bool closing = false);
  // Writes what is queued, stops the thread, flushes and closes the file (idempotent).
  void close();

  LogCounts counts() const;
  const std::string& path() const { return path_; }
  std::int64_t max_bytes() const { return max_bytes_; }
  // Bytes kept below max_bytes for the closing event.
  static constexpr std::int64_t kClosingReserve = 4096;

 private:
  void run();
  void write_record(const std::vector<unsigned char>& rec);
  void stop_logging(LogState why, const std::string& message);

  std::string path_;
  std::int64_t max_bytes_;
  LogRing ring_;
  _lcm_eventlog_t* file_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::int8_t> state_{static_cast<std::int8_t>(LogState::Off)};
  std::atomic<std::int64_t> events_{0}, bytes_{0}, dropped_{0}, unwritten_{0};
  bool closing_queued_ = false;    // producer's: the closing event is in the ring
  bool closing_written_ = false;   // writer's
};

}  // namespace coman::daemon
