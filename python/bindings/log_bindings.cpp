// Fast reading of coman_daemon's LCM event logs into numpy arrays (coman analyze): the
// event-log framing parsed here, the messages decoded with the generated C++ types.
// Errors (not an LCM log, corrupt, undecodable) raise ValueError naming file and event; a
// log that ends in an incomplete event (its writer killed) is read up to it.
// A log in memory (a compressed one, decompressed by coman.logs) is read the same way.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "coman/controller_status_t.hpp"
#include "coman/force_torque_t.hpp"
#include "coman/joint_state_t.hpp"
#include "coman/voltage_command_t.hpp"
#include "coman/walk_state_t.hpp"

namespace py = pybind11;

namespace {

std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | p[3];
}

template <class T>
py::array_t<T> arr(const std::vector<T>& v, py::ssize_t cols = 0) {
  if (cols == 0) {
    py::array_t<T> a(static_cast<py::ssize_t>(v.size()));
    std::memcpy(a.mutable_data(), v.data(), v.size() * sizeof(T));
    return a;
  }
  py::array_t<T> a({static_cast<py::ssize_t>(v.size()) / cols, cols});
  std::memcpy(a.mutable_data(), v.data(), v.size() * sizeof(T));
  return a;
}

struct Cols {
  std::vector<std::int64_t> seq, utime;
  std::vector<double> d6a, d6b;
  std::vector<std::uint8_t> b6;
  std::vector<std::int8_t> i8a, i8b;
  std::vector<double> f[8];
  std::vector<std::uint8_t> flag;
};

template <class M>
void decode_or_throw(M& m, const unsigned char* data, std::uint32_t len, const std::string& path,
                     std::int64_t idx, const std::string& ch) {
  if (m.decode(data, 0, static_cast<int>(len)) != static_cast<int>(len))
    throw py::value_error(path + ": event " + std::to_string(idx) + " on " + ch + " is not a " +
                          M::getTypeName());
}

// A view of the log's bytes.
struct Bytes {
  const unsigned char* p;
  std::size_t n;
  std::size_t size() const { return n; }
  const unsigned char* data() const { return p; }
};

py::dict parse_log(const Bytes& buf, const std::string& path);

py::dict read_log(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw py::value_error(path + ": no such log file");
  std::vector<unsigned char> buf((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_log(Bytes{buf.data(), buf.size()}, path);
}

py::dict read_log_bytes(const py::bytes& data, const std::string& name) {
  char* p = nullptr;
  Py_ssize_t n = 0;
  if (PyBytes_AsStringAndSize(data.ptr(), &p, &n) != 0) throw py::error_already_set();
  return parse_log(Bytes{reinterpret_cast<const unsigned char*>(p), static_cast<std::size_t>(n)}, name);
}

py::dict parse_log(const Bytes& buf, const std::string& path) {
  std::map<std::string, std::int64_t> counts;
  Cols st, vc, ws, ftc;
  std::vector<py::object> status;
  std::size_t off = 0;
  std::int64_t n = 0;
  coman::joint_state_t js;
  coman::voltage_command_t v;
  coman::walk_state_t w;
  std::vector<std::vector<unsigned char>> status_raw;
  // A log whose writer was killed (SIGKILL, power loss) ends in a partly written event: the
  // events before it are read and the tail reported (truncated_tail), not refused.
  std::int64_t tail_bytes = 0;
  while (off < buf.size()) {
    if (buf.size() - off < 28) {
      tail_bytes = static_cast<std::int64_t>(buf.size() - off);
      break;
    }
    const unsigned char* h = buf.data() + off;
    if (be32(h) != 0xEDA1DA01u)
      throw py::value_error(path + (n == 0 ? ": not an LCM event log (bad sync word)"
                                           : ": corrupt at event " + std::to_string(n) + " (bad sync word)"));
    const std::uint32_t clen = be32(h + 20), dlen = be32(h + 24);
    off += 28;
    if (buf.size() - off < std::size_t(clen) + dlen) {
      tail_bytes = static_cast<std::int64_t>(buf.size() - off + 28);
      break;
    }
    const std::string ch(reinterpret_cast<const char*>(buf.data() + off), clen);
    const unsigned char* data = buf.data() + off + clen;
    off += clen + dlen;
    ++counts[ch];
    if (ch == "COMAN_STATE") {
      decode_or_throw(js, data, dlen, path, n, ch);
      if (js.num_joints != 6) throw py::value_error(path + ": event " + std::to_string(n) + ": joint_state_t with " + std::to_string(js.num_joints) + " joints");
      st.seq.push_back(js.seq);
      st.utime.push_back(js.utime);
      st.d6a.insert(st.d6a.end(), js.q.begin(), js.q.end());
    } else if (ch == "COMAN_VOLTAGE") {
      decode_or_throw(v, data, dlen, path, n, ch);
      if (v.num_drives != 6) throw py::value_error(path + ": event " + std::to_string(n) + ": voltage_command_t with " + std::to_string(v.num_drives) + " drives");
      vc.seq.push_back(v.seq);
      vc.d6a.insert(vc.d6a.end(), v.volts.begin(), v.volts.end());
      for (int i = 0; i < 6; ++i) vc.b6.push_back(v.saturated[i] ? 1 : 0);
    } else if (ch == "COMAN_WALK") {
      decode_or_throw(w, data, dlen, path, n, ch);
      ws.seq.push_back(w.seq);
      ws.d6a.insert(ws.d6a.end(), w.q_d, w.q_d + 6);
      ws.i8a.push_back(w.phase);
      ws.i8b.push_back(w.mode);
      const double f[8] = {w.com_x_d, w.com_x, w.com_z, w.cop_x, w.support_sole_x, w.switching_margin, w.volts_jump, 0.0};
      for (int i = 0; i < 7; ++i) ws.f[i].push_back(f[i]);
      ws.flag.push_back(w.cop_valid ? 1 : 0);
    } else if (ch == "COMAN_FT") {
      coman::force_torque_t f;
      decode_or_throw(f, data, dlen, path, n, ch);
      ftc.seq.push_back(f.seq);
      ftc.d6a.insert(ftc.d6a.end(), f.left, f.left + 6);
      ftc.d6b.insert(ftc.d6b.end(), f.right, f.right + 6);
    } else if (ch == "COMAN_STATUS") {
      coman::controller_status_t s;
      decode_or_throw(s, data, dlen, path, n, ch);
      status_raw.emplace_back(data, data + dlen);
    }
    ++n;
  }
  py::dict out;
  py::dict c;
  for (const auto& [k, v2] : counts) c[py::str(k)] = v2;
  out["channels"] = c;
  out["events"] = n;
  out["truncated_tail_bytes"] = tail_bytes;   // > 0: the log ends in an incomplete event
  out["state_seq"] = arr(st.seq);
  out["state_utime"] = arr(st.utime);
  out["q"] = arr(st.d6a, 6);
  out["volt_seq"] = arr(vc.seq);
  out["volts"] = arr(vc.d6a, 6);
  out["saturated"] = arr(vc.b6, 6);
  out["walk_seq"] = arr(ws.seq);
  out["q_d"] = arr(ws.d6a, 6);
  out["phase"] = arr(ws.i8a);
  out["mode"] = arr(ws.i8b);
  const char* names[7] = {"com_x_d", "com_x", "com_z", "cop_x", "support_sole_x", "margin", "jump"};
  for (int i = 0; i < 7; ++i) out[names[i]] = arr(ws.f[i]);
  out["cop_valid"] = arr(ws.flag);
  out["ft_seq"] = arr(ftc.seq);
  out["ft_left"] = arr(ftc.d6a, 6);
  out["ft_right"] = arr(ftc.d6b, 6);
  py::list sl;
  for (const auto& r : status_raw) sl.append(py::bytes(reinterpret_cast<const char*>(r.data()), r.size()));
  out["status_raw"] = sl;
  return out;
}

}  // namespace

void bind_logs(py::module_& m) {
  m.def("read_daemon_log", &read_log, py::arg("path"),
        "coman_daemon's LCM event log as numpy arrays (COMAN_STATE, COMAN_VOLTAGE, COMAN_WALK, "
        "raw COMAN_STATUS); ValueError naming the file and event on a bad log");
  m.def("read_daemon_log_bytes", &read_log_bytes, py::arg("data"), py::arg("name"),
        "read_daemon_log on a log held in memory (bytes); errors name `name`");
}
