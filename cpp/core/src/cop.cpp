#include "coman/core/cop.hpp"

#include "coman/core/planar_dynamics.hpp"

namespace coman {

namespace {
void foot(const Wrench& w, const Vec2& S, double pitch, double min_fz, double& x, double& fz,
          bool& loaded) {
  const Vec2 F = rotate(pitch, Vec2(w[0], w[2]));   // foot frame -> world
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
  auto pose = [&](int frame, Vec2& pos, double& pitch) {
    const PlanarFrame& f = m.frames[frame];
    pos = f.body < 0 ? Vec2(m.base_origin_world + f.pos) : Vec2(d.origin[f.body] + rotate(d.phi[f.body], f.pos));
    pitch = f.body < 0 ? 0.0 : d.phi[f.body];
  };
  Vec2 Sl, Sr;
  double pl, pr;
  pose(lf, Sl, pl);
  pose(rf, Sr, pr);
  foot(s.ft_left, Sl, pl, min_fz, c.left_x, c.fz_left, c.left_loaded);
  foot(s.ft_right, Sr, pr, min_fz, c.right_x, c.fz_right, c.right_loaded);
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
