#include "event_log.hpp"

#include <lcm/eventlog.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace coman::daemon {

namespace {

// One record in the ring: this header, the channel name, the message bytes.
struct RecordHeader {
  std::int64_t utime;
  std::uint32_t channel_len;
  std::uint32_t closing;   // 1: may be written into the reserve once the log is capped
};

// LCM's event framing: sync word, event number, timestamp, channel and data lengths.
constexpr std::int64_t kEventHeaderBytes = 4 + 8 + 8 + 4 + 4;
// stdio buffer of the file: fewer, larger writes.
constexpr std::size_t kFileBuffer = 1 << 20;
// Flush at least this often while events arrive, so a crash loses little of the log.
constexpr auto kFlushEvery = std::chrono::milliseconds(200);

}  // namespace

EventLogWriter::EventLogWriter(std::string path, std::int64_t max_bytes, std::size_t ring_bytes)
    : path_(std::move(path)), max_bytes_(max_bytes), ring_(ring_bytes) {}

EventLogWriter::~EventLogWriter() { close(); }

void EventLogWriter::open() {
  file_ = lcm_eventlog_create(path_.c_str(), "w");
  if (!file_) throw std::runtime_error("log.path: cannot write LCM log '" + path_ + "': " + std::strerror(errno));
  std::setvbuf(file_->f, nullptr, _IOFBF, kFileBuffer);
  state_.store(static_cast<std::int8_t>(LogState::Writing), std::memory_order_release);
  thread_ = std::thread([this] { run(); });
}

void EventLogWriter::write(std::int64_t utime, const std::string& channel, const void* data, std::size_t n,
                           bool wait, bool closing) {
  const auto state = static_cast<LogState>(state_.load(std::memory_order_acquire));
  if (state != LogState::Writing) {
    // Capped or failed: nothing more is written, except the capped log's closing event.
    if (!(state == LogState::Capped && closing && !closing_queued_)) {
      unwritten_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    closing_queued_ = true;
  }
  const RecordHeader h{utime, static_cast<std::uint32_t>(channel.size()), closing ? 1u : 0u};
  while (!ring_.push(&h, sizeof h, channel.data(), channel.size(), data, n)) {
    if (!wait || sizeof h + channel.size() + n > ring_.max_record()) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
}

void EventLogWriter::stop_logging(LogState why, const std::string& message) {
  state_.store(static_cast<std::int8_t>(why), std::memory_order_release);
  std::fprintf(stderr, "coman_daemon: %s\n", message.c_str());
}

void EventLogWriter::write_record(const std::vector<unsigned char>& rec) {
  RecordHeader h;
  std::memcpy(&h, rec.data(), sizeof h);
  const std::size_t data_len = rec.size() - sizeof h - h.channel_len;
  const std::int64_t size = kEventHeaderBytes + h.channel_len + static_cast<std::int64_t>(data_len);
  const std::int64_t bytes = bytes_.load(std::memory_order_relaxed);
  const auto state = static_cast<LogState>(state_.load(std::memory_order_relaxed));
  // After the cap only one closing event, into the reserve; nothing after a write error.
  const bool closing_event = state == LogState::Capped && h.closing && !closing_written_ &&
                             bytes + size <= max_bytes_;
  if (state != LogState::Writing && !closing_event) {
    unwritten_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (closing_event) closing_written_ = true;
  if (state == LogState::Writing && bytes + size > max_bytes_ - kClosingReserve) {
    stop_logging(LogState::Capped,
                 "log '" + path_ + "' reached log.max_bytes = " + std::to_string(max_bytes_) +
                     " bytes (--log-max-bytes): logging stopped, control continues; the events not "
                     "written are counted (log_events_unwritten in controller_status_t and the run summary)");
    unwritten_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  lcm_eventlog_event_t ev;
  ev.eventnum = 0;   // lcm_eventlog_write_event numbers the events itself
  ev.timestamp = h.utime;
  ev.channellen = static_cast<std::int32_t>(h.channel_len);
  ev.datalen = static_cast<std::int32_t>(data_len);
  ev.channel = reinterpret_cast<char*>(const_cast<unsigned char*>(rec.data() + sizeof h));
  ev.data = const_cast<unsigned char*>(rec.data() + sizeof h + h.channel_len);
  if (lcm_eventlog_write_event(file_, &ev) != 0) {
    stop_logging(LogState::Failed, "log '" + path_ + "': write failed (" + std::strerror(errno) +
                                       "): logging stopped, control continues");
    unwritten_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  events_.fetch_add(1, std::memory_order_relaxed);
  bytes_.store(bytes + size, std::memory_order_relaxed);
}

void EventLogWriter::run() {
  std::vector<unsigned char> rec;
  rec.reserve(64 * 1024);
  auto last_flush = std::chrono::steady_clock::now();
  for (;;) {
    // stop_ is read before the ring so that, once it is seen, the ring holds everything
    // the producer will ever queue.
    const bool stopping = stop_.load(std::memory_order_acquire);
    bool any = false;
    while (ring_.pop(rec)) {
      write_record(rec);
      any = true;
    }
    if (stopping) break;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_flush > kFlushEvery) {
      std::fflush(file_->f);
      last_flush = now;
    }
    if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void EventLogWriter::close() {
  if (!file_) return;
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  if (std::fflush(file_->f) != 0 && state_.load() == static_cast<std::int8_t>(LogState::Writing))
    stop_logging(LogState::Failed, "log '" + path_ + "': final write failed (" + std::strerror(errno) + ")");
  lcm_eventlog_destroy(file_);
  file_ = nullptr;
}

LogCounts EventLogWriter::counts() const {
  LogCounts c;
  c.state = static_cast<LogState>(state_.load(std::memory_order_acquire));
  c.events = events_.load(std::memory_order_relaxed);
  c.bytes = bytes_.load(std::memory_order_relaxed);
  c.dropped = dropped_.load(std::memory_order_relaxed);
  c.unwritten = unwritten_.load(std::memory_order_relaxed);
  return c;
}

}  // namespace coman::daemon
