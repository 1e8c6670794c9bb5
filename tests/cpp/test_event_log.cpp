// The daemon's event-log writer (cpp/daemon/event_log.hpp) and its ring: every event queued
// comes out of a standard LCM log intact and in order, across many wrap-arounds of a small
// ring; what the ring refuses and what the size cap stops is counted, and the counts are
// the file's.
#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "event_log.hpp"
#include "log_ring.hpp"

using namespace coman::daemon;
namespace fs = std::filesystem;

namespace {

fs::path temp_log(const std::string& name) {
  return fs::temp_directory_path() / ("coman_test_event_log_" + std::to_string(::getpid()) + "_" + name);
}

struct Event {
  std::int64_t utime;
  std::string channel;
  std::vector<unsigned char> data;
};

std::vector<Event> read_all(const fs::path& p) {
  lcm::LogFile f(p.string(), "r");
  EXPECT_TRUE(f.good());
  std::vector<Event> out;
  std::int64_t expect_num = 0;
  while (const lcm::LogEvent* e = f.readNextEvent()) {
    EXPECT_EQ(e->eventnum, expect_num++);
    const auto* d = static_cast<const unsigned char*>(e->data);
    out.push_back({e->timestamp, e->channel, std::vector<unsigned char>(d, d + e->datalen)});
  }
  return out;
}

}  // namespace

TEST(LogRing, RecordsSurviveWrapAroundAndAFullRingRefuses) {
  LogRing r(100);                 // rounded up to 128 bytes
  ASSERT_EQ(r.capacity(), 128u);
  std::vector<unsigned char> out;
  for (int round = 0; round < 200; ++round) {   // 200 x 50 bytes: wraps many times
    unsigned char rec[46];
    for (int i = 0; i < 46; ++i) rec[i] = static_cast<unsigned char>(round + i);
    ASSERT_TRUE(r.push(rec, 10, rec + 10, 30, rec + 40, 6));
    ASSERT_TRUE(r.pop(out));
    ASSERT_EQ(out.size(), 46u);
    for (int i = 0; i < 46; ++i) ASSERT_EQ(out[i], static_cast<unsigned char>(round + i));
  }
  EXPECT_FALSE(r.pop(out));
  const unsigned char x[60] = {};
  EXPECT_TRUE(r.push(x, 60, nullptr, 0, nullptr, 0));    // 64 of 128 bytes
  EXPECT_TRUE(r.push(x, 60, nullptr, 0, nullptr, 0));    // 128 of 128
  EXPECT_FALSE(r.push(x, 1, nullptr, 0, nullptr, 0));    // full: refused, not overwritten
  EXPECT_FALSE(r.push(x, 125, nullptr, 0, nullptr, 0));  // larger than the ring can ever take
  EXPECT_TRUE(r.pop(out));
  EXPECT_TRUE(r.push(x, 1, nullptr, 0, nullptr, 0));
}

TEST(EventLogWriter, EveryEventComesOutOfAStandardLogInOrder) {
  const fs::path p = temp_log("order.lcmlog");
  std::mt19937 rng(3);
  std::vector<Event> sent;
  {
    EventLogWriter w(p.string(), 1LL << 40, 8192);   // an 8 KiB ring: about 270 wrap-arounds
    w.open();
    const char* chans[] = {"COMAN_STATE", "COMAN_COMMAND", "X"};
    for (int k = 0; k < 3000; ++k) {
      Event e{1000 + k, chans[rng() % 3], std::vector<unsigned char>(rng() % 1500)};
      for (auto& b : e.data) b = static_cast<unsigned char>(rng());
      w.write(e.utime, e.channel, e.data.data(), e.data.size(), /*wait=*/true);
      sent.push_back(std::move(e));
    }
    w.close();
    const LogCounts c = w.counts();
    EXPECT_EQ(c.events, 3000);
    EXPECT_EQ(c.dropped, 0);
    EXPECT_EQ(c.unwritten, 0);
    EXPECT_EQ(c.state, LogState::Writing);
    EXPECT_EQ(c.bytes, static_cast<std::int64_t>(fs::file_size(p)));
  }
  const auto got = read_all(p);
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(got[i].utime, sent[i].utime) << i;
    ASSERT_EQ(got[i].channel, sent[i].channel) << i;
    ASSERT_EQ(got[i].data, sent[i].data) << i;
  }
  fs::remove(p);
}

TEST(EventLogWriter, WhatTheRingCannotTakeIsCountedNotLost) {
  const fs::path p = temp_log("drops.lcmlog");
  const std::vector<unsigned char> big(900, 7), huge(5000, 9);
  std::int64_t n = 0;
  {
    EventLogWriter w(p.string(), 1LL << 40, 1024);
    w.open();
    w.write(1, "H", huge.data(), huge.size(), /*wait=*/true);   // can never fit: dropped at once
    EXPECT_EQ(w.counts().dropped, 1);
    // Without waiting, a 1 KiB ring holds one 900-byte event: most of a burst is refused.
    for (; n < 5000; ++n) w.write(2 + n, "B", big.data(), big.size(), /*wait=*/false);
    w.close();
    const LogCounts c = w.counts();
    EXPECT_GT(c.dropped, 1);
    EXPECT_EQ(c.events + c.dropped, n + 1);     // every event accounted for
    EXPECT_EQ(c.bytes, static_cast<std::int64_t>(fs::file_size(p)));
    EXPECT_EQ(static_cast<std::int64_t>(read_all(p).size()), c.events);
  }
  fs::remove(p);
}

TEST(EventLogWriter, TheSizeCapStopsAtAWholeEventAndCountsTheRest) {
  const fs::path p = temp_log("cap.lcmlog");
  const std::vector<unsigned char> d(100, 1), status(200, 2);
  {
    EventLogWriter w(p.string(), 65536, 1 << 16);
    w.open();
    testing::internal::CaptureStderr();
    for (int k = 0; k < 1000; ++k) w.write(k, "X", d.data(), d.size(), /*wait=*/true);
    // The status that reports the cap closes the log (in the reserve); one only.
    while (w.counts().state != LogState::Capped) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    w.write(2000, "S", status.data(), status.size(), true, /*closing=*/true);
    w.write(2001, "S", status.data(), status.size(), true, /*closing=*/true);
    w.write(2002, "X", d.data(), d.size(), true);
    w.close();
    const std::string err = testing::internal::GetCapturedStderr();
    const LogCounts c = w.counts();
    // 28 bytes of LCM framing + 1 of channel + 100 of data: 476 events fit in 65536 bytes
    // less the 4096 reserved for the closing event (229 bytes).
    EXPECT_EQ(c.events, 476 + 1);
    EXPECT_EQ(c.bytes, 476 * 129 + 229);
    EXPECT_LE(c.bytes, 65536);
    EXPECT_EQ(c.unwritten, 1000 - 476 + 2);
    EXPECT_EQ(c.dropped, 0);
    EXPECT_EQ(c.state, LogState::Capped);
    EXPECT_EQ(static_cast<std::int64_t>(fs::file_size(p)), c.bytes);
    const auto got = read_all(p);
    ASSERT_EQ(got.size(), 477u);
    EXPECT_EQ(got.back().channel, "S");
    EXPECT_EQ(got.back().utime, 2000);
    // One message naming the file and the cap.
    EXPECT_NE(err.find(p.string()), std::string::npos) << err;
    EXPECT_NE(err.find("log.max_bytes = 65536"), std::string::npos) << err;
    EXPECT_EQ(err.find("log.max_bytes"), err.rfind("log.max_bytes")) << err;
  }
  fs::remove(p);
}

TEST(EventLogWriter, AnUnwritablePathNamesTheKey) {
  EventLogWriter w("/nonexistent-dir/x.lcmlog", 1LL << 30, 4096);
  try {
    w.open();
    FAIL() << "opened an unwritable log";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("log.path: cannot write LCM log '/nonexistent-dir/x.lcmlog'"),
              std::string::npos) << e.what();
  }
  EXPECT_EQ(w.counts().state, LogState::Off);
}
