// Fuzz driver for the daemon's inbound decoders (cpp/daemon/inbound.cpp): pushes mutated
// messages of the five inbound types (tests/cpp/inbound_fuzz.hpp, the fuzzer of
// test_inbound_fuzz) through the decoders and prints, per type and in total: messages,
// crashes, exceptions that escaped, accepted-bad (accepted although the reference parser
// refuses them), refused-valid, and the refusals by reason.  docs/performance.md quotes it.
//
//   build/python/bench/fuzz_inbound [--messages N] [--seed S] [--batch B]
//
// N messages in total (default 1e6), split evenly over the types; each batch of B messages
// (default 20000) runs in a forked child, so a crash is counted (a batch killed by a signal)
// instead of ending the run.  Exit status 1 when anything but zero is found in crashes,
// escaped exceptions, accepted-bad or refused-valid.
//
// Also the cost of the checks: the decoder beside the generated lcm-gen decode alone on the
// same valid messages, in the same run (a ratio; both on the I/O thread, never the loop's).
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "coman/core/coman_models.hpp"
#include "inbound_fuzz.hpp"

using namespace coman;
using coman::daemon::kRejectReasons;

namespace {

struct Tally {
  std::int64_t messages = 0, accepted = 0, refused = 0, escaped = 0, accepted_bad = 0, refused_valid = 0,
               wrong_values = 0;
  std::array<std::int64_t, kRejectReasons> by_reason{};
  void add(const Tally& o) {
    messages += o.messages;
    accepted += o.accepted;
    refused += o.refused;
    escaped += o.escaped;
    accepted_bad += o.accepted_bad;
    refused_valid += o.refused_valid;
    wrong_values += o.wrong_values;
    for (int i = 0; i < kRejectReasons; ++i) by_reason[static_cast<std::size_t>(i)] += o.by_reason[static_cast<std::size_t>(i)];
  }
};

Tally run_batch(fuzz::MsgType t, std::int64_t n, std::uint64_t seed, const daemon::SetpointLimits& lim) {
  fuzz::Fuzzer fz(seed, lim);
  Tally k;
  for (std::int64_t i = 0; i < n; ++i) {
    fuzz::Bytes b = fz.seed(t);
    fz.mutate(t, b, fz.pick(t));
    ++k.messages;
    try {
      const fuzz::Outcome o = fuzz::judge(t, b, lim);
      if (o.verdict.ok()) {
        ++k.accepted;
        if (!o.valid) ++k.accepted_bad;
      } else {
        ++k.refused;
        ++k.by_reason[static_cast<std::size_t>(o.verdict.reason)];
        if (o.valid) ++k.refused_valid;
      }
      if (!o.same_values) ++k.wrong_values;
    } catch (...) {
      ++k.escaped;
    }
  }
  return k;
}

// One batch in a child process; false when the child did not come back with its tally.
bool forked_batch(fuzz::MsgType t, std::int64_t n, std::uint64_t seed, const daemon::SetpointLimits& lim, Tally& out) {
  int fd[2];
  if (pipe(fd) != 0) {
    std::perror("fuzz_inbound: pipe");
    std::exit(2);
  }
  const pid_t pid = fork();
  if (pid < 0) {
    std::perror("fuzz_inbound: fork");
    std::exit(2);
  }
  if (pid == 0) {
    close(fd[0]);
    const Tally k = run_batch(t, n, seed, lim);
    const ssize_t w = write(fd[1], &k, sizeof k);
    _exit(w == static_cast<ssize_t>(sizeof k) ? 0 : 3);
  }
  close(fd[1]);
  Tally k;
  std::size_t got = 0;
  while (got < sizeof k) {
    const ssize_t r = read(fd[0], reinterpret_cast<char*>(&k) + got, sizeof k - got);
    if (r <= 0) break;
    got += static_cast<std::size_t>(r);
  }
  close(fd[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (got != sizeof k || !WIFEXITED(status) || WEXITSTATUS(status) != 0) return false;
  out = k;
  return true;
}

// Seconds per message of f over the messages, best of 5 passes.
template <class F>
double per_message(const std::vector<fuzz::Bytes>& msgs, F f) {
  double best = 1e300;
  for (int rep = 0; rep < 5; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& b : msgs) f(b);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best = std::min(best, s / static_cast<double>(msgs.size()));
  }
  return best;
}

template <class M>
double raw_decode(const fuzz::Bytes& b) {
  M m;
  return static_cast<double>(m.decode(b.data(), 0, static_cast<int>(b.size())));
}

void usage() {
  std::fprintf(stderr, "usage: fuzz_inbound [--messages N] [--seed S] [--batch B]\n");
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  std::int64_t total = 1000000, batch = 20000;
  std::uint64_t seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) usage();
    char* end = nullptr;
    const long long v = std::strtoll(argv[++i], &end, 10);
    if (*end != '\0' || v <= 0) {
      std::fprintf(stderr, "fuzz_inbound: %s: expected a positive integer, got '%s'\n", a.c_str(), argv[i]);
      return 2;
    }
    if (a == "--messages") total = v;
    else if (a == "--seed") seed = static_cast<std::uint64_t>(v);
    else if (a == "--batch") batch = v;
    else usage();
  }
  const auto models = load_coman_models(std::string(COMAN_SOURCE_DIR) + "/config/coman.yaml");
  daemon::SetpointLimits lim;
  lim.lower = models->lss.rigid.lower;   // drive order
  lim.upper = models->lss.rigid.upper;

  const std::int64_t per_type = total / 5;
  Tally all;
  std::int64_t crashes = 0, batches = 0;
  std::printf("%-20s %9s %9s %9s %7s %7s %12s %13s  refusals by reason\n", "type", "messages", "accepted", "refused",
              "crashes", "escaped", "accepted-bad", "refused-valid");
  for (fuzz::MsgType t : fuzz::kAllTypes) {
    Tally k;
    std::int64_t type_crashes = 0;
    for (std::int64_t done = 0; done < per_type; done += batch) {
      const std::int64_t n = std::min(batch, per_type - done);
      Tally b;
      const std::uint64_t s = seed * 1000003u + static_cast<std::uint64_t>(t) * 7919u + static_cast<std::uint64_t>(batches++);
      if (forked_batch(t, n, s, lim, b)) k.add(b);
      else {
        ++type_crashes;
        k.messages += n;
      }
    }
    std::string reasons;
    for (int i = 1; i < kRejectReasons; ++i)
      if (k.by_reason[static_cast<std::size_t>(i)] > 0)
        reasons += std::string(reasons.empty() ? "" : ", ") + daemon::reject_name(static_cast<daemon::Reject>(i)) + " " +
                   std::to_string(k.by_reason[static_cast<std::size_t>(i)]);
    std::printf("%-20s %9lld %9lld %9lld %7lld %7lld %12lld %13lld  %s\n", fuzz::type_name(t),
                static_cast<long long>(k.messages), static_cast<long long>(k.accepted), static_cast<long long>(k.refused),
                static_cast<long long>(type_crashes), static_cast<long long>(k.escaped),
                static_cast<long long>(k.accepted_bad), static_cast<long long>(k.refused_valid), reasons.c_str());
    all.add(k);
    crashes += type_crashes;
  }
  std::string reasons;
  for (int i = 1; i < kRejectReasons; ++i)
    if (all.by_reason[static_cast<std::size_t>(i)] > 0)
      reasons += std::string(reasons.empty() ? "" : ", ") + daemon::reject_name(static_cast<daemon::Reject>(i)) + " " +
                 std::to_string(all.by_reason[static_cast<std::size_t>(i)]);
  std::printf("%-20s %9lld %9lld %9lld %7lld %7lld %12lld %13lld  %s\n", "total", static_cast<long long>(all.messages),
              static_cast<long long>(all.accepted), static_cast<long long>(all.refused), static_cast<long long>(crashes),
              static_cast<long long>(all.escaped), static_cast<long long>(all.accepted_bad),
              static_cast<long long>(all.refused_valid), reasons.c_str());
  if (all.wrong_values > 0)
    std::printf("accepted with other values than the bytes hold: %lld\n", static_cast<long long>(all.wrong_values));

  // The checks' cost: checked decode / generated decode alone, valid messages, same run.
  fuzz::Fuzzer fz(seed, lim);
  std::printf("\ncost of the checks on valid messages (best of 5 passes over 20000, same run):\n");
  std::printf("%-20s %14s %14s %7s\n", "type", "checked ns/msg", "lcm-gen ns/msg", "ratio");
  double sink = 0.0;
  for (fuzz::MsgType t : fuzz::kAllTypes) {
    std::vector<fuzz::Bytes> msgs;
    for (int i = 0; i < 20000; ++i) msgs.push_back(fz.seed(t));
    const double checked = per_message(msgs, [&](const fuzz::Bytes& b) {
      daemon::InboundMsg in;
      SensorFrame f;
      std::int64_t s = 0;
      daemon::Verdict v;
      switch (t) {
        case fuzz::MsgType::Operator: v = daemon::decode_operator(b.data(), b.size(), lim, in); break;
        case fuzz::MsgType::Reference: v = daemon::decode_reference(b.data(), b.size(), lim, in); break;
        case fuzz::MsgType::Gains: v = daemon::decode_gains(b.data(), b.size(), in); break;
        case fuzz::MsgType::JointState: v = daemon::decode_joint_state(b.data(), b.size(), f); break;
        case fuzz::MsgType::ForceTorque: v = daemon::decode_force_torque(b.data(), b.size(), f, s); break;
      }
      sink += v.ok() ? in.setpoint[0] + f.q[0] + static_cast<double>(s) : 1.0;
    });
    const double raw = per_message(msgs, [&](const fuzz::Bytes& b) {
      switch (t) {
        case fuzz::MsgType::Operator: sink += raw_decode<operator_command_t>(b); break;
        case fuzz::MsgType::Reference: sink += raw_decode<joint_reference_t>(b); break;
        case fuzz::MsgType::Gains: sink += raw_decode<gains_update_t>(b); break;
        case fuzz::MsgType::JointState: sink += raw_decode<joint_state_t>(b); break;
        case fuzz::MsgType::ForceTorque: sink += raw_decode<force_torque_t>(b); break;
      }
    });
    std::printf("%-20s %14.0f %14.0f %7.2f\n", fuzz::type_name(t), checked * 1e9, raw * 1e9, checked / raw);
  }
  if (sink == 42.0) std::printf(" \n");   // keeps the timed work observable

  const bool clean = crashes == 0 && all.escaped == 0 && all.accepted_bad == 0 && all.refused_valid == 0 && all.wrong_values == 0;
  std::printf("\n%s\n", clean ? "clean: no crash, no escaped exception, nothing bad accepted, nothing valid refused"
                              : "FOUND PROBLEMS (see the table)");
  return clean ? 0 : 1;
}
