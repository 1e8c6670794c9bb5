#include "coman/core/cop.hpp"

#include "coman/core/planar_dynamics.hpp"

namespace coman {

namespace {
// F: the sensor's force in the world (rotate(pitch, (w_x, w_z)), pitch the foot's).
void foot(const Wrench& w, const Vec2& S, const Vec2& F, double min_fz, double& x, double& fz,
          bool& loaded) {
  fz = F[1];
  loaded = std::isfinite(fz) && fz > min_fz;
  if (loaded) x = S[0] - (w[4] + S[1] * F[0]) / F[1];
}
}  // namespace

CopEstimate estimate_cop(const FlexibleJointModel& fm, PlanarData& d, const SensorFrame& s,
                         const VecN& q, double min_fz) {
  CopEstimate c;
  const PlanarModel& m = fm.rigid;
  const int lf = fm.left_ft_frame;
  const int rf = fm.right_ft_frame >= 0 ? fm.right_ft_frame : lf;   // DS: feet together
  if (lf < 0) return c;
  forward_kinematics(m, d, q);   // once for both sensor frames
  // Each sensor's position and its force in the world, the rotations with the pass's cos and
  // sin of the foot's pitch (rotate(0, .) for a frame on the base: cos 1, sin 0).
  auto pose = [&](int frame, const Wrench& w, Vec2& pos, Vec2& F) {
    const PlanarFrame& f = m.frames[frame];
    const Vec2 wf(w[0], w[2]);
    pos = f.body < 0 ? Vec2(m.base_origin_world + f.pos) : Vec2(d.origin[f.body] + rotate_body(d, f.body, f.pos));
    F = f.body < 0 ? rotate(0.0, wf) : rotate_body(d, f.body, wf);
  };
  Vec2 Sl, Sr, Fl, Fr;
  pose(lf, s.ft_left, Sl, Fl);
  pose(rf, s.ft_right, Sr, Fr);
  foot(s.ft_left, Sl, Fl, min_fz, c.left_x, c.fz_left, c.left_loaded);
  foot(s.ft_right, Sr, Fr, min_fz, c.right_x, c.fz_right, c.right_loaded);
  double num = 0.0, den = 0.0;
  if (c.left_loaded) {
    num += c.left_x * c.fz_left;
    den += c.fz_left;
  }
  if (c.right_loaded) {
    num += c.right_x * c.fz_right;
    den += c.fz_right;
  }
  c.valid = den > 0.0;
  if (c.valid) c.x = num / den;
  return c;
}

}  // namespace coman
